"""k2_cmpc against OSQP's generated code and DAQP, instructions per step (issues 5, 15, 28).

For each prediction horizon a k2_cmpc is generated (Hc = 2), run in closed loop, and the QP
of every sample recorded. OSQP's own code generator (embedded mode 2: matrices updated every
sample, warm-started) and DAQP's C sources then solve that same sequence; callgrind counts
the instructions of every call (one dump per call): of a k2_cmpc step (estimator and QP
construction included) and of one OSQP or DAQP solve (the QP given). DAQP runs twice: cold
(``daqp_quadprog``: its workspace set up, used and freed every solve) and as a controller
would run it (one workspace, updated every sample and warm-started from the working set of
the previous one). A step built on the warm DAQP is counted as it would be built: k2_cmpc's
own front end and condensing (its step with the solver's H^-1, start and steps taken out,
:class:`FrontEndOnlyLaw`) plus the warm solve. OSQP runs at the loosest tolerance that keeps
its first move within 0.01 mA of DAQP's; DAQP and k2_cmpc's dual active set are exact.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tarfile
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from k2gen.actuator.model import SINGLE_MODEL
from k2gen.actuator.plant import Plant
from k2gen.codegen.write import controller_files, write_tree
from k2gen.controllers import cmpc, qp_stage
from k2gen.controllers.law import Prepared
from k2gen.errors import K2GenError
from k2gen.native.build import BUILD_DIR, COMMON_FLAGS, compiler
from k2gen.native.shipped import shipped_path
from k2gen.sil.loop import run_closed_loop
from k2gen.sil.scenarios import step_sequence
from k2gen.studies.bench import BENCH_STEPS, _bench_args
from k2gen.studies.bench_costs import total_instructions
from k2gen.studies.qp_validation import (
    EXACT_TOLERANCE_MA,
    Stepper,
    g_sparsity,
    solve_daqp,
    unpack,
)
from k2gen.symbolic import dual_active_set as das
from k2gen.symbolic.qp import Horizons
from k2gen.symbolic.qp_scaling import inequality_form

HP_VALUES = (5, 10, 20, 50)
#: OSQP's tolerances tried, loosest first
OSQP_EPS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
OUT = BUILD_DIR / "qp_bench"


def horizons(hp: int) -> Horizons:
    """The horizons of the bench variant."""
    return Horizons(hp, 2, lagged_outputs=True)


def qp_sequence(hp: int, every: int = 1) -> list[tuple[np.ndarray, float, float]]:
    """QP instances of a closed-loop run of the Hp variant, every ``every``-th sample.

    The run is the 25/50/75/0 % step sequence (4000 samples): the default records every
    one, so that a warm start starts from the previous sample's.
    """
    stepper = Stepper(spec=cmpc.make_spec(horizons=horizons(hp)), horizons=horizons(hp))
    run_closed_loop(stepper, Plant(SINGLE_MODEL), step_sequence())
    return stepper.instances[::every]


def _c_array(name: str, ctype: str, rows: list[np.ndarray]) -> str:
    body = ",\n".join("{" + ", ".join(repr(float(v)) for v in r) + "}" for r in rows)
    return f"static const {ctype} {name}[SEQ_N][{len(rows[0])}] = {{\n{body}\n}};\n"


def p_pattern(hp: int, seq) -> list[tuple[int, int]]:
    """Entries of triu(H) that are nonzero in some instance, in CSC order (OSQP's P)."""
    h = horizons(hp)
    used = np.zeros((h.n, h.n), dtype=bool)
    for qp, _, _ in seq:
        used |= np.triu(unpack(qp, h)[0]) != 0.0
    return [(i, j) for j in range(h.n) for i in range(j + 1) if used[i, j]]


def write_sequence_header(folder: Path, hp: int, seq, matrix_float: str) -> None:
    """The sequence as C arrays: OSQP's CSC values and DAQP's dense row-major data.

    ``matrix_float`` is the C type of OSQP's matrix values (``OSQPFloat`` where OSQP's
    headers are included, ``double`` for DAQP).
    """
    h = horizons(hp)
    sp = g_sparsity(h)
    n = h.n
    upper = p_pattern(hp, seq)
    px, ax, q, u, hd, ad = [], [], [], [], [], []
    for qp, _, _ in seq:
        H, g, G, hv = unpack(qp, h)
        px.append(np.array([H[i, j] for i, j in upper]))
        ax.append(qp[n * n + n:n * n + n + sp.nnz()])
        q.append(g)
        u.append(hv)
        hd.append(H.ravel())
        ad.append(G.ravel())  # row-major
    text = (f"#define SEQ_N {len(seq)}\n#define SEQ_NV {n}\n#define SEQ_M {len(u[0])}\n"
            f"#define SEQ_NP {len(px[0])}\n#define SEQ_NA {len(ax[0])}\n"
            + _c_array("seq_px", matrix_float, px) + _c_array("seq_ax", matrix_float, ax)
            + _c_array("seq_q", "double", q) + _c_array("seq_u", "double", u)
            + _c_array("seq_hd", "double", hd) + _c_array("seq_ad", "double", ad))
    (folder / "qp_sequence.h").write_text(text)


def _osqp_problem(hp: int, seq, eps: float):
    import osqp
    from scipy import sparse

    h = horizons(hp)
    sp = g_sparsity(h)
    H, g, G, hv = unpack(seq[0][0], h)
    colind, row = sp.colind(), sp.row()
    A = sparse.csc_matrix((seq[0][0][h.n * h.n + h.n:h.n * h.n + h.n + sp.nnz()], row, colind),
                          shape=(sp.size1(), sp.size2()))
    pattern = p_pattern(hp, seq)
    rows_p, cols_p = zip(*pattern, strict=True)
    P = sparse.csc_matrix((np.array([H[i, j] for i, j in pattern]), (rows_p, cols_p)),
                          shape=(h.n, h.n))
    prob = osqp.OSQP()
    prob.setup(P, g, A,
               np.full(len(hv), -np.inf), hv, eps_abs=eps, eps_rel=eps, verbose=False,
               polishing=False, warm_starting=True)
    return prob


def exact_first_moves(hp: int, seq) -> np.ndarray:
    """DAQP's first move of every instance, mA."""
    h = horizons(hp)
    return np.array([solve_daqp(*unpack(qp, h))[0] * scale for qp, _, scale in seq])


def osqp_tolerance(hp: int, seq, exact: np.ndarray) -> tuple[float, float]:
    """Loosest eps (decades) at which OSQP's first move stays within the tolerance.

    Returns the eps and OSQP's largest first-move error there, mA; when no eps down to
    1e-10 reaches it, 1e-10 and its error (the bench's table says so).
    """
    h = horizons(hp)
    pattern = p_pattern(hp, seq)
    worst = np.inf
    for eps in OSQP_EPS:
        prob = _osqp_problem(hp, seq, eps)
        worst = 0.0
        sp = g_sparsity(h)
        for (qp, _, scale), x_exact in zip(seq, exact, strict=True):
            H, g, _, hv = unpack(qp, h)
            prob.update(Px=np.array([H[i, j] for i, j in pattern]),
                        Ax=qp[h.n * h.n + h.n:h.n * h.n + h.n + sp.nnz()], q=g, u=hv)
            # an inaccurate solve at a loose eps is what this search measures, not an error
            result = prob.solve(raise_error=False)
            worst = max(worst, abs(result.x[0] * scale - x_exact))
        if worst <= EXACT_TOLERANCE_MA:
            return eps, worst
    return OSQP_EPS[-1], worst


def per_call_instructions(binary: Path, function: str, args: list[str]) -> np.ndarray:
    """Instructions of every call of ``function`` in one run (callgrind, a dump per call)."""
    if shutil.which("valgrind") is None:
        raise K2GenError("valgrind", "installed (Debian package valgrind)", None)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "cg.out"
        subprocess.run(["valgrind", "--tool=callgrind", f"--toggle-collect={function}",
                        f"--dump-after={function}", "--dump-instr=no",
                        f"--callgrind-out-file={out}", str(binary), *args],
                       check=True, capture_output=True, text=True)
        dumps = sorted(Path(tmp).glob("cg.out.*"), key=lambda f: int(f.suffix[1:]))
        counts = [total_instructions(f.read_text()) for f in dumps]
    # the last dump is the run's end, after the last call (nothing counted)
    return np.asarray(counts[:-1] if counts and counts[-1] == 0 else counts, dtype=float)


@dataclass(frozen=True)
class Spread:
    """Instructions per call: mean, median, 99th percentile, largest."""

    mean: float
    median: float
    p99: float
    max: float

    @classmethod
    def of(cls, counts: np.ndarray) -> Spread:
        """The spread of ``counts``."""
        return cls(float(np.mean(counts)), float(np.median(counts)),
                   float(np.quantile(counts, 0.99)), float(np.max(counts)))

    def shifted(self, by: float) -> Spread:
        """Every figure plus ``by`` (a constant cost on every call)."""
        return Spread(self.mean + by, self.median + by, self.p99 + by, self.max + by)

    def cells(self) -> str:
        """``mean / median / p99 / max`` for a table."""
        return " / ".join(f"{v:.0f}" for v in (self.mean, self.median, self.p99, self.max))


def osqp_instructions(hp: int, seq, eps: float) -> Spread:
    """Instructions per solve of OSQP's generated code on the sequence."""
    folder = OUT / f"hp{hp}" / "osqp"
    _osqp_problem(hp, seq, eps).codegen(str(folder), prefix="bq_", parameters="matrices",
                                         force_rewrite=True)
    write_sequence_header(folder, hp, seq, "OSQPFloat")
    sources = [*sorted((folder / "src").glob("*.c")), folder / "bq_workspace.c",
               shipped_path("c_harness/qp_bench/osqp_driver.c")]
    exe = folder / "osqp_bench"
    subprocess.run([compiler(), *COMMON_FLAGS, "-g", f"-I{folder}", f"-I{folder / 'inc/public'}",
                    f"-I{folder / 'inc/private'}", *map(str, sources), "-o", str(exe), "-lm"],
                   check=True, capture_output=True, text=True)
    return Spread.of(per_call_instructions(exe, "bench_osqp_solve", []))


def daqp_sources() -> Path:
    """DAQP's C sources, from its source distribution (downloaded once, never committed)."""
    target = OUT / "daqp"
    if not (target / "csrc").is_dir():
        with tempfile.TemporaryDirectory() as tmp:
            # the source of daqp alone: its build requirements may come as wheels (with
            # ":all:" pip compiled Cython from source, minutes on 2 cores)
            subprocess.run([sys.executable, "-m", "pip", "download", "--no-deps",
                            "--no-binary", "daqp", "-q", "-d", tmp, "daqp"], check=True,
                           capture_output=True, text=True)
            archive = next(Path(tmp).glob("daqp-*.tar.gz"))
            with tarfile.open(archive) as tar:
                root = tar.getnames()[0].split("/")[0]
                tar.extractall(tmp, filter="data")
            target.mkdir(parents=True, exist_ok=True)
            subprocess.run(["cp", "-r", str(Path(tmp) / root / "csrc"), str(target)], check=True)
    return target / "csrc"


def _daqp_binary(hp: int, seq, driver: str) -> Path:
    folder = OUT / f"hp{hp}" / "daqp"
    folder.mkdir(parents=True, exist_ok=True)
    write_sequence_header(folder, hp, seq, "double")
    src = daqp_sources()
    exe = folder / Path(driver).stem
    subprocess.run([compiler(), *COMMON_FLAGS, "-g", f"-I{folder}", f"-I{src / 'include'}",
                    *map(str, sorted((src / "src").glob("*.c"))),
                    str(shipped_path(f"c_harness/qp_bench/{driver}")), "-o", str(exe), "-lm"],
                   check=True, capture_output=True, text=True)
    return exe


def daqp_instructions(hp: int, seq) -> Spread:
    """Instructions per cold solve of DAQP's C code on the sequence (``daqp_quadprog``)."""
    exe = _daqp_binary(hp, seq, "daqp_driver.c")
    return Spread.of(per_call_instructions(exe, "bench_daqp_solve", []))


@dataclass(frozen=True)
class WarmDaqp:
    """DAQP warm-started in one workspace: instructions per solve, iterations, first moves."""

    instructions: Spread
    mean_iterations: float
    first_moves: np.ndarray


def daqp_warm(hp: int, seq) -> WarmDaqp:
    """DAQP as a controller runs it on the sequence: one workspace, warm-started."""
    exe = _daqp_binary(hp, seq, "daqp_warm_driver.c")
    counts = per_call_instructions(exe, "bench_daqp_warm_solve", [])
    lines = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    rows = [line.split() for line in lines.splitlines()]
    if any(int(r[2]) < 1 for r in rows):
        raise RuntimeError(f"warm DAQP failed on Hp = {hp}")
    scale = np.array([sc for _, _, sc in seq])
    return WarmDaqp(Spread.of(counts), float(np.mean([int(r[1]) for r in rows])),
                    np.array([float(r[0]) for r in rows]) * scale)


@dataclass(frozen=True)
class FrontEndOnlyLaw(cmpc.QpLaw):
    """k2_cmpc's law without its solver: the QP built and handed on, no H^-1, start or step.

    What a step built on DAQP computes before the solve (the front end and the condensing,
    the QP in the packed form DAQP reads) and after it (the move from the solution, here
    the zero iterate): the bench adds the warm DAQP solve to its count.
    """

    n_iter: int = 0

    def prepare(self, fe, c, x_law) -> Prepared:
        """The QP, packed with a zero H^-1 (stores only), and a zero iterate."""
        qp = qp_stage.front_end_qp(fe, c, self.horizons, self.limits)
        G, h = inequality_form(qp.A, qp.lower, qp.upper, *self.horizons.inequality_rows())
        n = self.horizons.n
        to_finish = ca.vertcat(qp.col_scale, qp.lower[0], qp.upper[0])
        return Prepared(list(ca.vertsplit(to_finish)), ca.SX.zeros(das.Layout(n).size),
                        data=das.pack(qp.H, qp.g, G, h, ca.SX.zeros(n, n)), data_name="qp",
                        pattern=G)


def _step_binary(spec, hp: int, extra: tuple[str, ...] = ()) -> Path:
    folder = OUT / f"hp{hp}" / "generated"
    prefix = spec.prefix
    write_tree(folder, {f"{prefix}/{k}": v for k, v in controller_files(spec).items()})
    exe = OUT / f"hp{hp}" / f"bench_{prefix}{'_all' if extra else ''}"
    subprocess.run([compiler(), *COMMON_FLAGS, "-g", f"-I{folder / prefix}",
                    f"-DBENCH_PREFIX={prefix}", f'-DBENCH_HEADER="{prefix}.h"', *extra,
                    *map(str, sorted((folder / prefix).glob("*.c"))),
                    str(shipped_path("c_harness/bench_main.c")), "-o", str(exe), "-lm"],
                   check=True, capture_output=True, text=True)
    return exe


def _step_counts(spec, hp: int, extra: tuple[str, ...] = ()) -> np.ndarray:
    exe = _step_binary(spec, hp, extra)
    return per_call_instructions(exe, f"{spec.prefix}_step", _bench_args("gen", BENCH_STEPS))


def front_end_instructions(hp: int) -> float:
    """Mean instructions of a step without the solver (:class:`FrontEndOnlyLaw`)."""
    from k2gen.controllers.assemble import assemble
    from k2gen.controllers.front_end import FrontEnd

    front = FrontEnd.create(None, qp_stage.ESTIMATOR.key, None)
    spec = assemble(front, FrontEndOnlyLaw(front.limits, horizons(hp)), "k2_cmpc_front")
    return float(np.mean(_step_counts(spec, hp)))


@dataclass(frozen=True)
class CmpcCost:
    """A k2_cmpc step: instructions per step in the bench's closed loop, the bound, code."""

    steps: Spread
    bound: float
    code_bytes: int


def cmpc_instructions(hp: int, real: str) -> CmpcCost:
    """k2_cmpc's whole step: per step in closed loop, the bound, the code bytes.

    The bound is the largest step compiled with ``<PREFIX>_ALL_ITERATIONS`` (every dual step
    run, to the same result).
    """
    prefix = "k2_cmpc" if real == "double" else "k2_cmpc_f32"
    spec = cmpc.make_spec(prefix=prefix, real=real, horizons=horizons(hp))
    counts = _step_counts(spec, hp)
    bound = float(np.max(_step_counts(spec, hp, (f"-D{prefix.upper()}_ALL_ITERATIONS",))))
    folder = OUT / f"hp{hp}" / "generated"
    obj = folder / prefix / f"{prefix}.o"
    subprocess.run([compiler(), *COMMON_FLAGS, "-c", str(folder / prefix / f"{prefix}.c"), "-o",
                    str(obj)], check=True, capture_output=True)
    size = subprocess.run(["size", str(obj)], check=True, capture_output=True, text=True)
    text_bytes = int(size.stdout.splitlines()[1].split()[0])
    return CmpcCost(Spread.of(counts), bound, text_bytes)


@dataclass(frozen=True)
class QpBenchRow:
    """One horizon: k2_cmpc (double, float), the QP solvers and the DAQP-based step.

    The errors are the largest first-move differences from DAQP's exact solution on the
    sequence, mA; ``front_end`` is the mean step without the solver
    (:func:`front_end_instructions`), ``daqp_step`` it plus the warm DAQP solve.
    """

    hp: int
    n_qps: int
    cmpc: CmpcCost
    cmpc_f32: CmpcCost
    cmpc_error_ma: float
    osqp: Spread
    osqp_eps: float
    osqp_error_ma: float
    daqp_cold: Spread
    daqp_warm: Spread
    daqp_warm_iterations: float
    daqp_warm_error_ma: float
    front_end: float

    @property
    def daqp_step(self) -> Spread:
        """A step built on the warm DAQP: k2_cmpc's front end and condensing, the solve."""
        return self.daqp_warm.shifted(self.front_end)

    @property
    def beats_warm_daqp(self) -> bool:
        """Issue 28's target: mean at most the DAQP step's mean, bound at most its p99."""
        return (self.cmpc.steps.mean <= self.daqp_step.mean
                and self.cmpc.bound <= self.daqp_step.p99)


def run_qp_bench(hps: tuple[int, ...] = HP_VALUES, every: int = 1) -> list[QpBenchRow]:
    """Measure every horizon on every ``every``-th QP of its closed-loop run."""
    rows = []
    for hp in hps:
        seq = qp_sequence(hp, every)
        exact = exact_first_moves(hp, seq)
        cmpc_error = float(np.max(np.abs(np.array([gen for _, gen, _ in seq]) - exact)))
        eps, osqp_error = osqp_tolerance(hp, seq, exact)
        warm = daqp_warm(hp, seq)
        rows.append(QpBenchRow(
            hp, len(seq), cmpc_instructions(hp, "double"), cmpc_instructions(hp, "float"),
            cmpc_error, osqp_instructions(hp, seq, eps), eps, osqp_error,
            daqp_instructions(hp, seq), warm.instructions, warm.mean_iterations,
            float(np.max(np.abs(warm.first_moves - exact))), front_end_instructions(hp)))
    return rows


#: the solver k2_cmpc had before issue 15, measured by this bench at commit e278269
#: (``git checkout e278269 && make qp-bench``): 12 Mehrotra interior-point iterations,
#: warm-started; x86 instructions per whole step and first-move error to DAQP at Hp = 20
LOST = (
    ("12 interior-point iterations, warm-started (e278269)", "37,853", "38,221", "9.6e-05"),
)


def qp_bench_markdown(rows: list[QpBenchRow]) -> str:
    """The bench page: one row per horizon and solver, ratios measured in the same run."""
    from k2gen.controllers.qp_stage import N_ITERATIONS

    lines = [
        "# Bench: k2_cmpc against OSQP's generated code and DAQP",
        "",
        "Written by `make qp-bench` (valgrind callgrind, one count per call, x86-64, "
        f"`{' '.join(COMMON_FLAGS)}`). For each Hp a k2_cmpc (Hc = 2) is generated and run "
        f"in closed loop (the 25/50/75/0 % step sequence, {rows[0].n_qps} samples); the QP "
        "of every sample is recorded and solved by",
        "",
        "- DAQP's C sources cold (`daqp_quadprog`: every solve sets up and frees its "
        "workspace, factorizes and starts from an empty working set);",
        "- DAQP warm, as a controller runs it (`c_harness/qp_bench/daqp_warm_driver.c`: one "
        "workspace set up before the first sample, then every sample `daqp_update_ldp` of H, "
        "A, f and the bounds and `daqp_solve` from the previous sample's working set);",
        "- OSQP's code generation (embedded mode 2, matrices updated and warm-started every "
        "sample) at the loosest eps (decades) that keeps every first move within "
        f"{EXACT_TOLERANCE_MA:g} mA of DAQP's.",
        "",
        "A step built on the warm DAQP is counted as one would build it: k2_cmpc's own step "
        "without its solver (the calibration contract, guards, valve bank, estimator, the "
        "condensed QP packed for the solver, the move; no H⁻¹, no dual start, no step: "
        "`FrontEndOnlyLaw` in `k2gen/studies/qp_bench.py`), its mean added to every warm "
        "solve (that part has no branch on the data). k2_cmpc counts its whole step; its "
        f"dual active set ends as soon as the QP is solved, after at most {N_ITERATIONS} "
        "steps (the first only finds the row to add), so its count varies: *bound* is the "
        "step compiled with "
        "`K2_CMPC_ALL_ITERATIONS` (every step run, the same result), its worst case.",
        "",
        "Figures are instructions per call: mean / median / 99th percentile / largest.",
        "",
        "| Hp | solver | instructions | first-move error to DAQP mA |",
        "|---|---|---|---|",
    ]
    for r in rows:
        osqp_note = ("" if r.osqp_error_ma <= EXACT_TOLERANCE_MA
                     else ", the tightest tried: not within the tolerance")
        lines += [
            f"| {r.hp} | k2_cmpc, whole step | {r.cmpc.steps.cells()} (bound "
            f"{r.cmpc.bound:.0f}) | {r.cmpc_error_ma:.2g} |",
            f"| {r.hp} | k2_cmpc_f32, whole step | {r.cmpc_f32.steps.cells()} (bound "
            f"{r.cmpc_f32.bound:.0f}) | – |",
            f"| {r.hp} | step on warm DAQP (front end {r.front_end:.0f} + solve) "
            f"| {r.daqp_step.cells()} | 0 |",
            f"| {r.hp} | DAQP warm, solve alone ({r.daqp_warm_iterations:.2f} iterations) "
            f"| {r.daqp_warm.cells()} | {r.daqp_warm_error_ma:.2g} |",
            f"| {r.hp} | DAQP cold (`daqp_quadprog`), solve alone | {r.daqp_cold.cells()} "
            "| 0 |",
            f"| {r.hp} | OSQP warm (eps {r.osqp_eps:g}"
            f"{osqp_note}"
            f"), solve alone | {r.osqp.cells()} | {r.osqp_error_ma:.2g} |",
        ]
    lines += ["", "## k2_cmpc against the step on warm DAQP, same run", "",
              "| Hp | k2_cmpc mean / DAQP step mean | k2_cmpc bound / DAQP step p99 "
              "| k2_cmpc bound / DAQP step mean | target (mean ≤ mean, bound ≤ p99) "
              "| k2_cmpc code bytes |",
              "|---|---|---|---|---|---|"]
    for r in rows:
        d = r.daqp_step
        lines.append(f"| {r.hp} | {r.cmpc.steps.mean / d.mean:.2f} | {r.cmpc.bound / d.p99:.2f} "
                     f"| {r.cmpc.bound / d.mean:.2f} "
                     f"| {'met' if r.beats_warm_daqp else 'MISSED'} | {r.cmpc.code_bytes} |")
    lines += [
        "",
        "## What lost (Hp = 20, x86 instructions per whole step)",
        "",
        "| solver | k2_cmpc | k2_cmpc_f32 | first-move error to DAQP mA |",
        "|---|---|---|---|",
        *[f"| {name} | {a} | {b} | {e} |" for name, a, b, e in LOST],
        "",
        "The interior-point method needs the whole Newton system (all rows, both sides) "
        "every iteration and a dozen iterations for the accuracy; the dual active set "
        "touches one row per step and is exact once its steps are done. Row scaling "
        "(unit-norm rows), which the interior-point method needed, is gone with it. "
        "Before issue 28 the step ran 7 dual steps every sample (12,711 instructions at "
        "Hp = 20, the same every sample): too few on the hydraulic envelope (docs/cmpc.md), "
        "and no cheaper on average. A warm start of the dual active set from the previous "
        "sample's active set lost too: its preparation (about 2,700 instructions) cost more "
        "than the steps it saved, and the steps that set the bound come at transient onsets, "
        "from a new active set.",
        "",
        "Reproduce: `make qp-bench` (downloads DAQP's source distribution once into build/, "
        "nothing of it is committed).",
        "",
    ]
    return "\n".join(lines)
