"""The A2L of each controller: a2ltool's strict check and the address update from the ELF.

The update must change nothing but the addresses.
"""

from __future__ import annotations

import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from k2gen.native.build import require_tool

_ADDRESS_LINE = re.compile(r"^\s*(VALUE 0x[0-9A-Fa-f]+ |ECU_ADDRESS 0x[0-9A-Fa-f]+$)")
_ADDRESS = re.compile(r"0x[0-9A-Fa-f]+")
_TOOL_BANNER = re.compile(r"^/\* a2ltool [^*]*\*/\n")


def a2ltool() -> str:
    """The a2ltool executable: the one installed beside this Python, else on PATH."""
    venv_tool = Path(sys.executable).parent / "a2ltool"
    if venv_tool.is_file():
        return str(venv_tool)
    return require_tool("a2ltool", "the PyPI package a2ltool: pip install a2ltool")


def strict_check(a2l: Path) -> tuple[bool, str]:
    """``a2ltool --strict --check``: passed, and what it said."""
    res = subprocess.run([a2ltool(), "--strict", "--check", str(a2l)], capture_output=True,
                         text=True)
    said = (res.stdout + res.stderr).strip()
    return res.returncode == 0 and "No problems found" in said, said


@dataclass(frozen=True)
class UpdateResult:
    """What the address update changed."""

    addresses_filled: int
    addresses_left_zero: int
    other_changes: list[str]


def update_from_elf(a2l: Path, elf: Path, out: Path) -> UpdateResult:
    """Fill the addresses from ``elf`` (every object must be found) and diff the result."""
    subprocess.run([a2ltool(), str(a2l), "--elffile", str(elf), "--update", "ADDRESSES",
                    "--update-mode", "STRICT", "--output", str(out)], check=True,
                   capture_output=True, text=True)
    return diff_update(a2l.read_text(), out.read_text())


def diff_update(before_text: str, after_text: str) -> UpdateResult:
    """Line by line: which lines only had their address filled, and what else changed.

    a2ltool's own banner comment at the top of its output is not a change.
    """
    before = before_text.rstrip("\n").split("\n")
    after = _TOOL_BANNER.sub("", after_text).rstrip("\n").split("\n")
    filled = zero = 0
    other = []
    if len(before) != len(after):
        other.append(f"line count {len(before)} -> {len(after)}")
    for old, new in zip(before, after, strict=False):
        if old == new:
            if _ADDRESS_LINE.match(old) and _ADDRESS.search(old).group(0) == "0x0":
                zero += 1
            continue
        if _ADDRESS_LINE.match(old) and _ADDRESS.sub("ADDR", old) == _ADDRESS.sub("ADDR", new):
            filled += 1
        else:
            other.append(f"{old.strip()!r} -> {new.strip()!r}")
    return UpdateResult(filled, zero, other)
