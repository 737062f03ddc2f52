"""Instructions per step under callgrind: generated controllers against a hand-written baseline."""

from __future__ import annotations

import subprocess
from dataclasses import dataclass
from pathlib import Path

from k2gen.actuator.model import SINGLE_MODEL
from k2gen.budgets import BASELINE_RATIO, MMPC_OVER_CMPC
from k2gen.controllers import catalogue, get_spec
from k2gen.native.build import (
    BUILD_DIR,
    COMMON_FLAGS,
    GENERATED_DIR,
    WARNING_FLAGS,
    baseline_defines,
    baseline_of,
    baseline_source,
    compiler,
    has_baseline,
)
from k2gen.native.shipped import shipped_path
from k2gen.studies.bench_costs import cost_split, run_callgrind, total_instructions

BENCH_STEPS = 4000  #: four 1 s holds: 25, 50, 75, 0 % P_max


@dataclass(frozen=True)
class BenchRow:
    """Instructions per call of a generated step and of a hand-written baseline, same run.

    ``baseline_of`` names the controller whose hand-written law the baseline is: the
    controller itself where one exists (the target applies), else k2_ampc. ``costs`` is
    the generated step's split by kind of C, largest first (:mod:`.bench_costs`).
    """

    prefix: str
    generated: float
    baseline: float
    baseline_of: str
    costs: tuple[tuple[str, float], ...] = ()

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
    sources = [*sorted(folder.glob("*.c")), shipped_path("c_harness/bench_main.c")]
    if has_baseline(prefix):
        defines += ["-DBENCH_WITH_BASELINE", *baseline_defines(prefix)]
        sources.append(baseline_source())
    cmd = [compiler(), *COMMON_FLAGS, *WARNING_FLAGS, "-g", f"-I{folder}", *defines,
           *map(str, sources), "-o", str(out), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return out


def callgrind_instructions(binary: Path, function: str, args: list[str]) -> int:
    """Instructions executed inside ``function`` (callees included) in one run."""
    return total_instructions(run_callgrind(binary, function, args))


def _bench_args(mode: str, n_steps: int) -> list[str]:
    reg = SINGLE_MODEL.regions[0]
    return [str(n_steps), mode, repr(reg.pole), repr(reg.gain_bar_per_ma), repr(reg.u_dz_ma),
            repr(SINGLE_MODEL.limits.p_max_bar)]


def per_step(prefix: str, mode: str, n_steps: int, binary: Path | None = None) -> float:
    """Instructions per call of the generated (``gen``) or hand-written (``base``) step."""
    function = f"{prefix}_step" if mode == "gen" else f"{prefix}_baseline_step"
    return callgrind_instructions(binary or build_bench(prefix), function,
                                  _bench_args(mode, n_steps)) / n_steps


def measure(prefix: str, n_steps: int = BENCH_STEPS, with_costs: bool = False) -> BenchRow:
    """Instructions per step of ``<prefix>_step`` and of its (or k2_ampc's) baseline.

    ``with_costs`` also splits the generated step by kind of C, from the same run.
    """
    base_of = baseline_of(prefix, get_spec(prefix).real)
    binary = build_bench(prefix)
    out = run_callgrind(binary, f"{prefix}_step", _bench_args("gen", n_steps),
                        per_line=with_costs)
    costs = cost_split(out, GENERATED_DIR / prefix / f"{prefix}.c", prefix, n_steps) \
        if with_costs else []
    # a controller's own twin is linked into the binary just built
    base_binary = binary if base_of == prefix else None
    return BenchRow(prefix, total_instructions(out) / n_steps,
                    per_step(base_of, "base", n_steps, base_binary), base_of, tuple(costs))


def _costs_cell(row: BenchRow) -> str:
    return "; ".join(f"{kind} {instr:.0f}" for kind, instr in row.costs[:3])


def bench_markdown(rows: list[BenchRow]) -> str:
    """The bench file: table, target, where the instructions go, how to reproduce."""
    flags = " ".join(COMMON_FLAGS)
    lines = [
        "# Bench: instructions per controller step",
        "",
        f"Measured by `make bench` (valgrind callgrind, `--toggle-collect=<prefix>_step`), "
        f"{BENCH_STEPS} closed-loop steps on the single model with noise, built `{flags}`. "
        "Generated and hand-written baseline (`c_harness/k2_ampc_baseline.c`: the same law, "
        "guards and calibration check, written as an ECU engineer would, with inline clamps "
        "and branches that skip work: no learning inside the dead band, no prediction step "
        "beyond the delay in use) are linked into one binary and measured in the same run; "
        "instruction counts do not depend on machine load. The baseline has one variant per "
        "estimator (`-DK2B_EST_UG`, `_KF`, `_FF`), each checked against its generated twin "
        "to 1e-9 of U_max (`tests/equivalence/test_cross_check.py`). Target: generated / "
        f"baseline <= {BASELINE_RATIO} for every adaptive MPC.",
        "",
        "The other architectures are set against the hand-written k2_ampc of their precision: "
        "the ratio then shows what their law costs beyond k2_ampc's, and the target does not "
        "apply.",
        "",
        "The last column splits the generated step by kind of C statement (callgrind's "
        "per-line counts over the generated file, `k2gen.studies.bench_costs`; the compiler "
        "moves instructions between neighbouring lines, so the split is approximate, the "
        "total exact): the three biggest, instructions per step.",
        "",
        "| controller | generated instr/step | baseline | baseline instr/step | ratio | target "
        "| three biggest costs left |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r.same_law:
            met = "met" if r.ratio <= BASELINE_RATIO else "MISSED"
            target = f"<= {BASELINE_RATIO} ({met})"
        else:
            target = "n/a (other law)"
        lines.append(f"| {r.prefix} | {r.generated:.1f} | hand-written {r.baseline_of} "
                     f"| {r.baseline:.1f} | {r.ratio:.2f} | {target} | {_costs_cell(r)} |")
    lines += [*_switch_cost_lines(rows), "", "Reproduce: `make bench` (writes this file).", ""]
    return "\n".join(lines)


#: the multi-MPC and the constrained MPC whose QP it shares, per precision
SWITCH_PAIRS = (("k2_mmpc", "k2_cmpc"), ("k2_mmpc_f32", "k2_cmpc_f32"))


def switch_cost(rows: list[BenchRow]) -> list[tuple[str, str, float]]:
    """k2_mmpc's step over k2_cmpc's, per precision both were measured in (same run)."""
    by_prefix = {r.prefix: r.generated for r in rows}
    return [(mm, cm, by_prefix[mm] / by_prefix[cm]) for mm, cm in SWITCH_PAIRS
            if mm in by_prefix and cm in by_prefix]


def _switch_cost_lines(rows: list[BenchRow]) -> list[str]:
    pairs = switch_cost(rows)
    if not pairs:
        return []
    cells = "; ".join(f"{mm} / {cm} {ratio:.3f} "
                      f"({'met' if ratio <= MMPC_OVER_CMPC else 'MISSED'})"
                      for mm, cm, ratio in pairs)
    return ["", "The thesis's switch and the ten controllers' slew bounds on top of k2_cmpc's "
            f"QP, k2_mmpc's step over k2_cmpc's (target <= {MMPC_OVER_CMPC}): {cells}."]


def run_bench(out_file: Path, prefixes: tuple[str, ...] | None = None) -> str:
    """Measure every controller (default: all generated), write ``out_file``, return the text."""
    from k2gen.studies.batch_bench import batch_bench_markdown

    text = bench_markdown([measure(p, with_costs=True)
                           for p in (prefixes or catalogue.prefixes())])
    if prefixes is None:
        text += "\n" + batch_bench_markdown()
    out_file.parent.mkdir(parents=True, exist_ok=True)
    out_file.write_text(text, encoding="utf-8")
    return text
