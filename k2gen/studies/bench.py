"""Instructions per step under callgrind: generated controllers against a hand-written baseline."""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from k2gen.actuator.model import SINGLE_MODEL
from k2gen.controllers import CONTROLLERS, get_spec
from k2gen.errors import K2GenError
from k2gen.native.build import (
    BASELINE_SOURCE,
    BUILD_DIR,
    COMMON_FLAGS,
    GENERATED_DIR,
    REPO_ROOT,
    WARNING_FLAGS,
    baseline_defines,
    baseline_of,
    compiler,
    has_baseline,
)

HARNESS_DIR = REPO_ROOT / "c_harness"
BENCH_STEPS = 4000  #: four 1 s holds: 25, 50, 75, 0 % P_max
RATIO_TARGET = 1.2  #: generated / hand-written, instructions per step (issue 16)


@dataclass(frozen=True)
class BenchRow:
    """Instructions per call of a generated step and of a hand-written baseline, same run.

    ``baseline_of`` names the controller whose hand-written law the baseline is: the
    controller itself where one exists (the 1.5x target applies), else k2_ampc.
    """

    prefix: str
    generated: float
    baseline: float
    baseline_of: str

    @property
    def same_law(self) -> bool:
        """Whether the baseline implements this very controller."""
        return self.baseline_of == self.prefix

    @property
    def ratio(self) -> float:
        """Generated over baseline."""
        return self.generated / self.baseline


def build_bench(prefix: str, build_dir: Path = BUILD_DIR, generated_dir: Path = GENERATED_DIR
                ) -> Path:
    """Compile the bench driver with the generated step (and the baseline), at -O2."""
    folder = generated_dir / prefix
    out = build_dir / "bench" / f"bench_{prefix}"
    out.parent.mkdir(parents=True, exist_ok=True)
    defines = [f"-DBENCH_PREFIX={prefix}", f'-DBENCH_HEADER="{prefix}.h"']
    sources = [*sorted(folder.glob("*.c")), HARNESS_DIR / "bench_main.c"]
    if has_baseline(prefix):
        defines += ["-DBENCH_WITH_BASELINE", *baseline_defines(prefix)]
        sources.append(BASELINE_SOURCE)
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


def per_step(prefix: str, mode: str, n_steps: int, binary: Path | None = None) -> float:
    """Instructions per call of the generated (``gen``) or hand-written (``base``) step."""
    reg = SINGLE_MODEL.regions[0]
    plant = [repr(reg.pole), repr(reg.gain_bar_per_ma), repr(reg.u_dz_ma),
             repr(SINGLE_MODEL.limits.p_max_bar)]
    function = f"{prefix}_step" if mode == "gen" else f"{prefix}_baseline_step"
    return callgrind_instructions(binary or build_bench(prefix), function,
                                  [str(n_steps), mode, *plant]) / n_steps


def measure(prefix: str, n_steps: int = BENCH_STEPS) -> BenchRow:
    """Instructions per step of ``<prefix>_step`` and of its (or k2_ampc's) baseline."""
    base_of = baseline_of(prefix, get_spec(prefix).real)
    return BenchRow(prefix, per_step(prefix, "gen", n_steps),
                    per_step(base_of, "base", n_steps), base_of)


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
        "Controllers without a hand-written twin (the other estimators) are set against the "
        "hand-written k2_ampc of their precision: the ratio then shows what the estimator "
        "costs beyond the normalized gradient, and the target does not apply.",
        "",
        "| controller | generated instr/step | baseline | baseline instr/step | ratio | target |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r.same_law:
            target = f"<= {RATIO_TARGET} ({'met' if r.ratio <= RATIO_TARGET else 'MISSED'})"
        else:
            target = "n/a (other law)"
        lines.append(f"| {r.prefix} | {r.generated:.1f} | hand-written {r.baseline_of} "
                     f"| {r.baseline:.1f} | {r.ratio:.2f} | {target} |")
    lines += ["", "Reproduce: `make bench` (writes this file).", ""]
    return "\n".join(lines)


def run_bench(out_file: Path, prefixes: tuple[str, ...] | None = None) -> str:
    """Measure every controller (default: all generated), write ``out_file``, return the text."""
    from k2gen.studies.batch_bench import batch_bench_markdown

    text = bench_markdown([measure(p) for p in (prefixes or sorted(CONTROLLERS))])
    if prefixes is None:
        text += "\n" + batch_bench_markdown()
    out_file.parent.mkdir(parents=True, exist_ok=True)
    out_file.write_text(text, encoding="utf-8")
    return text
