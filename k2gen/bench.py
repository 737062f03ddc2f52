"""Instructions per step under callgrind: generated controllers against a hand-written baseline."""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from k2gen.build import BUILD_DIR, COMMON_FLAGS, GENERATED_DIR, REPO_ROOT, WARNING_FLAGS, compiler
from k2gen.controllers import get_spec
from k2gen.errors import K2GenError
from k2gen.model import SINGLE_MODEL

HARNESS_DIR = REPO_ROOT / "c_harness"
BENCH_STEPS = 4000  #: four 1 s holds: 25, 50, 75, 0 % P_max
RATIO_TARGET = 1.5  #: generated / hand-written, instructions per step (issue 2)

#: controller prefix -> hand-written baseline source in c_harness/
BASELINES = {"k2_ampc": "k2_ampc_baseline.c", "k2_ampc_f32": "k2_ampc_baseline.c"}


@dataclass(frozen=True)
class BenchRow:
    """Instructions per call of the generated step and of the baseline, same binary, same run."""

    prefix: str
    generated: float
    baseline: float

    @property
    def ratio(self) -> float:
        """Generated over baseline."""
        return self.generated / self.baseline


def build_bench(prefix: str, build_dir: Path = BUILD_DIR) -> Path:
    """Compile the bench driver with the generated controller and its baseline, at -O2."""
    spec = get_spec(prefix)
    folder = GENERATED_DIR / prefix
    out = build_dir / "bench" / f"bench_{prefix}"
    out.parent.mkdir(parents=True, exist_ok=True)
    defines = [f"-DBENCH_PREFIX={prefix}", f'-DBENCH_HEADER="{prefix}.h"',
               f"-DK2B_PREFIX={prefix}", f"-DK2B_PREFIX_UPPER={prefix.upper()}",
               f'-DK2B_HEADER="{prefix}.h"']
    if spec.real == "float":
        defines.append("-DK2B_F32")
    sources = [*sorted(folder.glob("*.c")), HARNESS_DIR / BASELINES[prefix],
               HARNESS_DIR / "bench_main.c"]
    cmd = [compiler(), *COMMON_FLAGS, *WARNING_FLAGS, "-g", f"-I{folder}", *defines,
           *map(str, sources), "-o", str(out), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return out


def callgrind_instructions(binary: Path, function: str, args: list[str]) -> int:
    """Instructions executed inside ``function`` (callees included) in one run."""
    if shutil.which("valgrind") is None:
        raise K2GenError("valgrind", "installed (Debian package valgrind)", None)
    with tempfile.TemporaryDirectory() as tmp:
        out_file = Path(tmp) / "callgrind.out"
        subprocess.run(["valgrind", "--tool=callgrind", f"--toggle-collect={function}",
                        f"--callgrind-out-file={out_file}", str(binary), *args],
                       check=True, capture_output=True, text=True)
        text = out_file.read_text()
    match = re.search(r"^summary:\s+(\d+)", text, re.MULTILINE) or \
        re.search(r"^totals:\s+(\d+)", text, re.MULTILINE)
    if match is None:
        raise K2GenError("callgrind output", "a summary line", str(out_file))
    return int(match.group(1))


def measure(prefix: str, n_steps: int = BENCH_STEPS) -> BenchRow:
    """Instructions per step of ``<prefix>_step`` and ``<prefix>_baseline_step``."""
    binary = build_bench(prefix)
    reg = SINGLE_MODEL.regions[0]
    plant = [repr(reg.pole), repr(reg.gain_bar_per_ma), repr(reg.u_dz_ma),
             repr(SINGLE_MODEL.limits.p_max_bar)]
    gen = callgrind_instructions(binary, f"{prefix}_step", [str(n_steps), "gen", *plant])
    base = callgrind_instructions(binary, f"{prefix}_baseline_step",
                                  [str(n_steps), "base", *plant])
    return BenchRow(prefix, gen / n_steps, base / n_steps)


def bench_markdown(rows: list[BenchRow]) -> str:
    """The bench file: table, target, how to reproduce."""
    flags = " ".join(COMMON_FLAGS)
    lines = [
        "# Bench: instructions per controller step",
        "",
        f"Measured by `make bench` (valgrind callgrind, `--toggle-collect=<prefix>_step`), "
        f"{BENCH_STEPS} closed-loop steps on the single model with noise, built `{flags}`. "
        "Generated and hand-written baseline (`c_harness/k2_ampc_baseline.c`: the same law "
        "and guards) are linked into one binary and measured in the same run; instruction "
        "counts do not depend on machine load. Target: generated / baseline "
        f"<= {RATIO_TARGET}.",
        "",
        "| controller | generated instr/step | baseline instr/step | ratio | target |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        verdict = "met" if r.ratio <= RATIO_TARGET else "MISSED"
        lines.append(f"| {r.prefix} | {r.generated:.1f} | {r.baseline:.1f} | {r.ratio:.2f} "
                     f"| <= {RATIO_TARGET} ({verdict}) |")
    lines += ["", "Reproduce: `make bench` (writes this file).", ""]
    return "\n".join(lines)


def run_bench(out_file: Path, prefixes: tuple[str, ...] = ("k2_ampc", "k2_ampc_f32")) -> str:
    """Measure every controller, write ``out_file``, return its text."""
    text = bench_markdown([measure(p) for p in prefixes])
    out_file.parent.mkdir(parents=True, exist_ok=True)
    out_file.write_text(text, encoding="utf-8")
    return text
