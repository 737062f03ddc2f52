"""k2_cmpc against OSQP's generated code and DAQP, instructions per step, one run (issues 5, 15).

For each prediction horizon a k2_cmpc is generated (Hc = 2), run in closed loop, and the QP
of every sample recorded. OSQP's own code generator (embedded mode 2: matrices updated every
sample, warm-started) and DAQP's C sources then solve that same sequence; callgrind counts
the instructions of one k2_cmpc step (estimator and QP construction included) and of one
OSQP or DAQP solve (the QP given). OSQP runs at the loosest tolerance that keeps its first
move within 0.1 % of U_max of DAQP's; DAQP and k2_cmpc's dual active set are exact.
"""

from __future__ import annotations

import subprocess
import sys
import tarfile
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from k2gen.actuator.model import SINGLE_MODEL
from k2gen.actuator.plant import Plant
from k2gen.codegen.write import controller_files, write_tree
from k2gen.controllers import cmpc
from k2gen.native.build import BUILD_DIR, COMMON_FLAGS, compiler
from k2gen.native.shipped import shipped_path
from k2gen.sil.loop import run_closed_loop
from k2gen.sil.scenarios import step_sequence
from k2gen.studies.bench import (
    BENCH_STEPS,
    build_bench,
    callgrind_instructions,
    per_step,
)
from k2gen.studies.qp_validation import (
    FIRST_MOVE_TOLERANCE_MA,
    Stepper,
    g_sparsity,
    solve_exact,
    unpack,
)
from k2gen.symbolic.qp import Horizons

HP_VALUES = (5, 10, 20, 50)
OUT = BUILD_DIR / "qp_bench"


def horizons(hp: int) -> Horizons:
    """The horizons of the bench variant."""
    return Horizons(hp, 2, lagged_outputs=True)


def qp_sequence(hp: int, every: int = 4) -> list[tuple[np.ndarray, float, float]]:
    """QP instances of a closed-loop run of the Hp variant, every ``every``-th sample.

    The run is the 25/50/75/0 % step sequence (4000 samples): the default records 1000.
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
    return np.array([solve_exact(*unpack(qp, h))[0][0] * scale for qp, _, scale in seq])


def osqp_tolerance(hp: int, seq, exact: np.ndarray) -> tuple[float, float]:
    """Loosest eps (decades) at which OSQP's first move stays within the tolerance.

    Returns the eps and OSQP's largest first-move error there, mA.
    """
    h = horizons(hp)
    pattern = p_pattern(hp, seq)
    for eps in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7):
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
        if worst <= FIRST_MOVE_TOLERANCE_MA:
            return eps, worst
    raise RuntimeError("OSQP does not reach the tolerance at eps 1e-7")


def osqp_instructions(hp: int, seq, eps: float) -> float:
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
    return callgrind_instructions(exe, "bench_osqp_solve", []) / len(seq)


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


def daqp_instructions(hp: int, seq) -> float:
    """Instructions per solve of DAQP's C code on the sequence."""
    folder = OUT / f"hp{hp}" / "daqp"
    folder.mkdir(parents=True, exist_ok=True)
    write_sequence_header(folder, hp, seq, "double")
    src = daqp_sources()
    exe = folder / "daqp_bench"
    driver = shipped_path("c_harness/qp_bench/daqp_driver.c")
    subprocess.run([compiler(), *COMMON_FLAGS, "-g", f"-I{folder}", f"-I{src / 'include'}",
                    *map(str, sorted((src / "src").glob("*.c"))), str(driver),
                    "-o", str(exe), "-lm"], check=True, capture_output=True, text=True)
    return callgrind_instructions(exe, "bench_daqp_solve", []) / len(seq)


def cmpc_instructions(hp: int, real: str) -> tuple[float, int]:
    """Instructions per k2_cmpc step (whole controller) and the object's code bytes."""
    prefix = "k2_cmpc" if real == "double" else "k2_cmpc_f32"
    folder = OUT / f"hp{hp}" / "generated"
    spec = cmpc.make_spec(prefix=prefix, real=real, horizons=horizons(hp))
    write_tree(folder, {f"{prefix}/{k}": v for k, v in controller_files(spec).items()})
    binary = build_bench(prefix, OUT / f"hp{hp}", folder)
    obj = folder / prefix / f"{prefix}.o"
    subprocess.run([compiler(), *COMMON_FLAGS, "-c", str(folder / prefix / f"{prefix}.c"), "-o",
                    str(obj)], check=True, capture_output=True)
    size = subprocess.run(["size", str(obj)], check=True, capture_output=True, text=True)
    text_bytes = int(size.stdout.splitlines()[1].split()[0])
    return per_step(prefix, "gen", BENCH_STEPS, binary), text_bytes


@dataclass(frozen=True)
class QpBenchRow:
    """One horizon: instructions of k2_cmpc (double, float) and of the QP solvers.

    ``cmpc_error_ma`` and ``osqp_error_ma`` are their largest first-move differences from
    DAQP's exact solution on the sequence.
    """

    hp: int
    cmpc: float
    cmpc_f32: float
    code_bytes: int
    cmpc_error_ma: float
    osqp: float
    osqp_eps: float
    osqp_error_ma: float
    daqp: float


def run_qp_bench(hps: tuple[int, ...] = HP_VALUES) -> list[QpBenchRow]:
    """Measure every horizon."""
    rows = []
    for hp in hps:
        seq = qp_sequence(hp)
        exact = exact_first_moves(hp, seq)
        cmpc_error = float(np.max(np.abs(np.array([gen for _, gen, _ in seq]) - exact)))
        eps, osqp_error = osqp_tolerance(hp, seq, exact)
        c64, code = cmpc_instructions(hp, "double")
        c32, _ = cmpc_instructions(hp, "float")
        rows.append(QpBenchRow(hp, c64, c32, code, cmpc_error,
                               osqp_instructions(hp, seq, eps), eps, osqp_error,
                               daqp_instructions(hp, seq)))
    return rows


#: the solver k2_cmpc had before issue 15, measured by this bench at commit e278269
#: (``git checkout e278269 && make qp-bench``): 12 Mehrotra interior-point iterations,
#: warm-started; x86 instructions per whole step and first-move error to DAQP at Hp = 20
LOST = (
    ("12 interior-point iterations, warm-started (e278269)", "37,853", "38,221", "9.6e-05"),
)


def qp_bench_markdown(rows: list[QpBenchRow]) -> str:
    """The bench page: one row per horizon, ratios measured in the same run."""
    from k2gen.controllers.qp_stage import N_ITERATIONS

    lines = [
        "# Bench: k2_cmpc against OSQP's generated code and DAQP",
        "",
        "Written by `make qp-bench` (valgrind callgrind, x86-64, "
        f"`{' '.join(COMMON_FLAGS)}`). For each Hp a k2_cmpc (Hc = 2) is generated and run "
        "in closed loop; every 4th of its QPs (1000) is recorded and solved by OSQP's code "
        "generation (embedded mode 2, matrices updated and warm-started every sample, the "
        "loosest eps that keeps the first move within 0.1 % of U_max) and by DAQP's C "
        "sources (exact), called cold as `daqp_quadprog`: every solve sets up and frees its "
        "workspace and starts from an empty working set, so DAQP's figure is its setup and a "
        "cold solve, not what a warm-started DAQP in a controller costs (not measured here "
        "yet). k2_cmpc counts a whole step (the calibration contract, guards, valve bank, "
        f"estimator, QP construction, {N_ITERATIONS} dual active-set steps, the move); OSQP "
        "counts its solve.",
        "",
        "| Hp | k2_cmpc instr/step | k2_cmpc_f32 instr/step | k2_cmpc code bytes "
        "| k2_cmpc first-move error mA | OSQP instr/solve (eps) | OSQP first-move error mA "
        "| DAQP instr/solve | OSQP / k2_cmpc | DAQP / k2_cmpc | target |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ratio, daqp_ratio = r.osqp / r.cmpc, r.daqp / r.cmpc
        met = ratio >= 10 and daqp_ratio >= 1
        target = (f"OSQP ≥ 10, DAQP ≥ 1 ({'met' if met else 'MISSED'})" if r.hp == 20 else "–")
        lines.append(f"| {r.hp} | {r.cmpc:.0f} | {r.cmpc_f32:.0f} | {r.code_bytes} "
                     f"| {r.cmpc_error_ma:.2g} | {r.osqp:.0f} ({r.osqp_eps:g}) "
                     f"| {r.osqp_error_ma:.2g} | {r.daqp:.0f} | {ratio:.2f} | {daqp_ratio:.2f} "
                     f"| {target} |")
    lines += [
        "",
        "The first-move errors are the largest over the recorded QPs, against DAQP.",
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
        "(unit-norm rows), which the interior-point method needed, is gone with it.",
        "",
        "Reproduce: `make qp-bench` (downloads DAQP's source distribution once into build/, "
        "nothing of it is committed).",
        "",
    ]
    return "\n".join(lines)
