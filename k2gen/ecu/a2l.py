"""The A2L of each controller: a2ltool's strict check and the address update from the ELF.

The update must change nothing but the addresses.
"""

from __future__ import annotations

import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from k2gen.errors import K2GenError
from k2gen.native.build import require_tool

_ADDRESS_LINE = re.compile(r"^\s*(VALUE 0x[0-9A-Fa-f]+ |ECU_ADDRESS 0x[0-9A-Fa-f]+$|"
                           r"DATA (FLASH|RAM) INTERN 0x[0-9A-Fa-f]+ )")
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


def update_from_elf(a2l: Path, elf: Path, out: Path, nm: str = "nm") -> UpdateResult:
    """Fill the addresses from ``elf`` (every object must be found) and diff the result.

    a2ltool fills the CHARACTERISTICs and MEASUREMENTs; the MEMORY_SEGMENT, which names no
    symbol a2ltool follows, gets the address of the calibration object it spans (``nm``).
    """
    subprocess.run([a2ltool(), str(a2l), "--elffile", str(elf), "--update", "ADDRESSES",
                    "--update-mode", "STRICT", "--output", str(out)], check=True,
                   capture_output=True, text=True)
    out.write_text(fill_segment(out.read_text(), symbol_addresses(elf, nm)))
    return diff_update(a2l.read_text(), out.read_text())


_SEGMENT = re.compile(r"(/begin MEMORY_SEGMENT (\w+) [^\n]*\n\s*DATA (?:FLASH|RAM) INTERN )"
                      r"0x[0-9A-Fa-f]+")
_CHARACTERISTIC = re.compile(r"/begin CHARACTERISTIC ([\w.]+) [^\n]*\n\s*VALUE (0x[0-9A-Fa-f]+)")


def symbol_addresses(elf: Path, nm: str = "nm") -> dict[str, int]:
    """Address of every symbol of ``elf`` that has one (``nm``)."""
    out = subprocess.run([require_tool(nm, "binutils"), str(elf)], check=True,
                         capture_output=True, text=True).stdout
    return {parts[2]: int(parts[0], 16) for parts in (line.split() for line in out.splitlines())
            if len(parts) == 3}


def fill_segment(text: str, addresses: dict[str, int]) -> str:
    """The A2L with each MEMORY_SEGMENT at the address of the symbol it is named after."""
    def fill(m: re.Match[str]) -> str:
        if m.group(2) not in addresses:
            raise K2GenError("MEMORY_SEGMENT", "named after a symbol of the ELF", m.group(2))
        return f"{m.group(1)}0x{addresses[m.group(2)]:X}"
    return _SEGMENT.sub(fill, text)


def characteristic_addresses(text: str) -> dict[str, int]:
    """CHARACTERISTIC name (``object.field``) -> its address in an updated A2L."""
    return {name: int(addr, 16) for name, addr in _CHARACTERISTIC.findall(text)}


def segment(text: str) -> tuple[str, int, int]:
    """(name, address, size) of the A2L's one MEMORY_SEGMENT."""
    m = re.search(r"/begin MEMORY_SEGMENT (\w+) [^\n]*\n\s*DATA (?:FLASH|RAM) INTERN "
                  r"(0x[0-9A-Fa-f]+) (0x[0-9A-Fa-f]+)", text)
    if m is None:
        raise K2GenError("A2L", "one MEMORY_SEGMENT", None)
    return m.group(1), int(m.group(2), 16), int(m.group(3), 16)


def address_findings(text: str, symbol: str, base: int, offsets: dict[str, int],
                     size: int) -> list[str]:
    """What is wrong with an updated A2L's calibration addresses (empty: all fine).

    Every CHARACTERISTIC must be ``symbol.<field>`` at ``base`` + the field's offset, inside
    the object (``size`` bytes), and the MEMORY_SEGMENT must span exactly that object.
    """
    found = []
    chars = characteristic_addresses(text)
    if sorted(chars) != sorted(f"{symbol}.{f}" for f in offsets):
        found.append(f"CHARACTERISTICs {sorted(chars)} are not the fields of {symbol}")
    for field, offset in offsets.items():
        addr = chars.get(f"{symbol}.{field}")
        if addr is None:
            continue
        if addr != base + offset or not base <= addr < base + size:
            found.append(f"{symbol}.{field} at 0x{addr:X}, the field is at "
                         f"0x{base + offset:X} (0x{base:X} + {offset})")
    seg = segment(text)
    if seg != (symbol, base, size):
        found.append(f"MEMORY_SEGMENT {seg[0]} at 0x{seg[1]:X}, 0x{seg[2]:X} bytes; the object "
                     f"{symbol} is at 0x{base:X}, 0x{size:X} bytes")
    return found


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
