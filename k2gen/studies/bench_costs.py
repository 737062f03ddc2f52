"""Where a generated step's instructions go: callgrind's per-line counts, by kind of C.

The bench (:mod:`k2gen.studies.bench`) counts the instructions of a whole step; this module
runs the same binary with per-line counts and sums them over the kinds of statement the
generated file is made of (:func:`k2gen.codegen.sx_c.statement_kind`), the calibration
check and the contract around the CasADi functions. The compiler moves instructions
between neighbouring lines when it schedules them, so the split is approximate; the total
is exact.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from k2gen.codegen.sx_c import statement_kind
from k2gen.errors import K2GenError

CALIBRATION_CHECK = "calibration range check (every sample)"
CONTRACT = "contract around the CasADi functions (pointer guards, argument tables, status)"
#: the C contract's own functions around the CasADi ones (templates/k2_ctrl.c.jinja)
CONTRACT_PARTS = {"read_calib": "calibration read into its slot (every sample)",
                  "state_ok": "state check for NaN, infinities and ranges (every sample)",
                  "in_use": CONTRACT, "before": CONTRACT, "after": CONTRACT, "run": CONTRACT,
                  "reset": CONTRACT}


def run_callgrind(binary: Path, function: str, args: list[str], per_line: bool = False) -> str:
    """The callgrind output file of one run of ``binary``, counting inside ``function``."""
    if shutil.which("valgrind") is None:
        raise K2GenError("valgrind", "installed (Debian package valgrind)", None)
    options = ["--dump-line=yes", "--dump-instr=no", "--compress-strings=no",
               "--compress-pos=no"] if per_line else []
    with tempfile.TemporaryDirectory() as tmp:
        out_file = Path(tmp) / "callgrind.out"
        subprocess.run(["valgrind", "--tool=callgrind", f"--toggle-collect={function}",
                        *options, f"--callgrind-out-file={out_file}", str(binary), *args],
                       check=True, capture_output=True, text=True)
        return out_file.read_text()


def total_instructions(callgrind_out: str) -> int:
    """The run's instruction count (the ``summary``/``totals`` line)."""
    match = re.search(r"^summary:\s+(\d+)", callgrind_out, re.MULTILINE) or \
        re.search(r"^totals:\s+(\d+)", callgrind_out, re.MULTILINE)
    if match is None:
        raise K2GenError("callgrind output", "a summary line", callgrind_out[-200:])
    return int(match.group(1))


def line_costs(callgrind_out: str) -> dict[tuple[str, int], int]:
    """Instructions per (source file name, line): own cost, inlined code at its own line.

    Reads the uncompressed format of :func:`run_callgrind` with ``per_line``: ``fl=``,
    ``fi=``/``fe=`` (inlined from another file) set the file, ``calls=`` is followed by the
    callee's inclusive cost, which is not this line's own.
    """
    costs: dict[tuple[str, int], int] = {}
    file = ""
    skip_next = False
    for line in callgrind_out.splitlines():
        if line.startswith(("fl=", "fi=", "fe=")):
            file = Path(line[3:]).name
        elif line.startswith("calls="):
            skip_next = True
        elif line[:1].isdigit():
            if skip_next:
                skip_next = False
                continue
            number, count = line.split()[:2]
            key = (file, int(number))
            costs[key] = costs.get(key, 0) + int(count)
    return costs


def _line_kinds(source: str, prefix: str) -> dict[int, str]:
    """Kind of each line of a generated ``<prefix>.c`` that belongs to the step."""
    kinds: dict[int, str] = {}
    region = None
    for number, line in enumerate(source.splitlines(), start=1):
        contract = re.match(rf"static [\w ]+\*?{prefix}_(\w+)\(", line)
        if re.match(rf"static \w+ {prefix}_calib_ok\(", line):
            region = CALIBRATION_CHECK
        elif contract and contract.group(1) in CONTRACT_PARTS:
            region = CONTRACT_PARTS[contract.group(1)]
        elif re.match(rf"static void {prefix}_casadi_f\d+\(", line):
            region = "casadi"
        elif line.startswith(f"void {prefix}_step("):
            region = CONTRACT
        elif line.startswith("void ") or line.startswith("const "):
            region = None
        if region == "casadi":
            kinds[number] = statement_kind(line)
        elif region is not None:
            kinds[number] = region
        if line == "}":
            region = None
    return kinds


def cost_split(callgrind_out: str, generated_c: Path, prefix: str, n_steps: int
               ) -> list[tuple[str, float]]:
    """Instructions per step by kind, largest first; what is not in the file is ``other``."""
    kinds = _line_kinds(generated_c.read_text(encoding="utf-8"), prefix)
    split: dict[str, float] = {}
    for (file, number), count in line_costs(callgrind_out).items():
        kind = kinds.get(number, "other") if file == generated_c.name else f"other ({file})"
        split[kind] = split.get(kind, 0.0) + count / n_steps
    return sorted(split.items(), key=lambda kv: -kv[1])
