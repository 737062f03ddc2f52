"""When k2_cmpc's dual steps run out (QP_INCOMPLETE): how often, and how far off the move is.

Two sources of QPs, each in float64 and float32:

- the unit test's random instances (:func:`random_instance`, far from any closed loop): the
  QP, the solver's start and its steps as CasADi functions; float64 is CasADi's own
  evaluation, float32 the same functions printed in single precision by k2gen's emitter and
  compiled (``float32_function``), so every operation rounds as the float32 twin's does;
- the campaign's closed loops on envelope plants (its C, :mod:`k2gen.campaign.c_runner`),
  which report only the status bits seen per run. A flagged run is run again, the same C
  plant and the same controller stepped from Python (:class:`k2gen.native.plant.CBatchPlant`,
  :class:`k2gen.native.batch.BatchController`); its commands must equal the chunk's traces
  bit for bit, and at every flagged sample the QP and the last iterate are read from the
  controller's state and the QP solved exactly (DAQP).

A first-move error is the move the solver sent (its last iterate's first move, put back onto
its active rows in float32, clamped into the first move's range and slew bound, rows 0 and
the first lower row) against DAQP's, in mA.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path

import casadi as ca
import cffi
import numpy as np

from k2gen.actuator.model import LIMITS
from k2gen.codegen.sx_c import function_c
from k2gen.controllers.front_end import CARRY_HEAD
from k2gen.controllers.qp_stage import (
    DEFAULT_HORIZONS,
    N_ITERATIONS,
    SOLVER_SETTINGS,
    sent_point,
)
from k2gen.native.build import BUILD_DIR, COMMON_FLAGS, compiler, strict_flags
from k2gen.studies.qp_validation import PREFIX, solve_daqp, steps_needed, unpack
from k2gen.symbolic import dual_active_set as das
from k2gen.symbolic.qp import Actuator, QpWeights, condensed_qp
from k2gen.symbolic.qp_scaling import inequality_form

#: issue 28's targets for a move that is not flagged, against DAQP's, mA
UNFLAGGED_TARGET_MA = {"double": 1e-6, "float": 0.05}
#: the bound on the steps before issue 28, measured beside today's: 7 steps, each finding
#: its row first, are 8 here (the first only finds the row)
OLD_N_ITERATIONS = 8


@cache
def random_qp_functions(real: str = "double") -> tuple[ca.Function, ca.Function, ca.Function]:
    """The QP of random parameters, its solver start, one solver step (``real``'s settings).

    ``qp(par, wt, lag, acting, drive) -> (H, g, G, h, first move's mA per scaled unit)``,
    ``start(...) -> (packed, it)``, ``step(packed, it) -> it``: the unit test's instances
    (:func:`random_instance`), far from any closed loop. :func:`finish_point` gives the
    point finish sends from the last ``it``.
    """
    h = DEFAULT_HORIZONS
    par, wt = ca.SX.sym("par", 7), ca.SX.sym("wt", 7)
    lag, acting, drive = ca.SX.sym("lag"), ca.SX.sym("acting"), ca.SX.sym("drive")
    qp = condensed_qp(*[par[i] for i in range(7)], QpWeights(*[wt[i] for i in range(7)]),
                      h, LIMITS, Actuator(lag, acting), drive_bar=drive, ref_decay=0.7)
    G, hv = inequality_form(qp.A, qp.lower, qp.upper, *h.inequality_rows())
    Hinv = das.inverse(qp.H)
    packed = das.pack(qp.H, qp.g, G, hv, Hinv)
    settings = SOLVER_SETTINGS[real]
    step = das.iteration_function("it", G, packed.shape[0], settings)
    it = das.start(qp.H, Hinv, qp.g, G, hv, G.shape[0] - 1, bounds=settings.polish)
    inputs = [par, wt, lag, acting, drive]
    return (ca.Function("qp", inputs, [qp.H, qp.g, G, hv, qp.col_scale[0] * LIMITS.u_max_ma]),
            ca.Function("start", inputs, [packed, it]), step)


def random_instance(rng: np.random.Generator) -> list:
    """Arguments of :func:`random_qp_functions`: states and weights far from a closed loop."""
    par = [rng.uniform(0.95, 0.999), rng.uniform(3e-4, 4e-3), rng.uniform(0, 35),
           rng.uniform(0, 1000), rng.uniform(-0.05, 0.05), rng.uniform(0, 42), 1000.0]
    weights = [rng.choice([1e6, 1e8, 1e10]), 0.0, 0.0, rng.choice([0.0, 1e3, 1e4, 1e6]),
               1e10, rng.uniform(0.0, 0.1), rng.uniform(5.0, 500.0)]
    return [par, weights, rng.uniform(0.0, 0.9), rng.uniform(0, 1000), rng.uniform(-3, 1)]


def float32_function(fn: ca.Function, name: str) -> Callable[..., list[np.ndarray]]:
    """``fn`` in float32: printed by k2gen's emitter in single precision, compiled, loaded.

    The callable takes ``fn``'s inputs (rounded to float32, dense) and returns its outputs
    as dense float32 arrays (column-major, as CasADi stores them).
    """
    if any(fn.size2_in(i) != 1 or not fn.sparsity_in(i).is_dense() for i in range(fn.n_in())):
        raise ValueError(f"{fn.name()}: every input must be a dense column (they are passed "
                         "flat)")
    code = ("#include <math.h>\n#include <stdbool.h>\n"
            + function_c(fn, f"{name}_f", "float", "float")
            + f"void {name}(const float *const *arg, float *const *res)\n"
              f"{{\n    {name}_f(arg, res);\n}}\n")
    lib_path = _compiled(code, name)
    ffi = cffi.FFI()
    ffi.cdef(f"void {name}(const float *const *arg, float *const *res);")
    lib = ffi.dlopen(str(lib_path))

    def call(*args) -> list[np.ndarray]:
        ins = [np.ascontiguousarray(np.asarray(a, dtype=np.float32).ravel()) for a in args]
        outs = [np.zeros(fn.nnz_out(i), dtype=np.float32) for i in range(fn.n_out())]
        arg = ffi.new("float *[]", [ffi.cast("float *", ffi.from_buffer(a)) for a in ins])
        res = ffi.new("float *[]", [ffi.cast("float *", ffi.from_buffer(o)) for o in outs])
        getattr(lib, name)(arg, res)
        return [np.asarray(ca.DM(fn.sparsity_out(i), o.astype(float)).full(), dtype=np.float32)
                .ravel(order="F") for i, o in enumerate(outs)]

    return call


def _compiled(code: str, name: str) -> Path:
    """The shared library of ``code``, compiled once per distinct source.

    Named after the source's hash, so that another function of the same name never loads
    an old library, and moved into place whole, so that concurrent runs do not race.
    """
    folder = BUILD_DIR / "qp_incomplete"
    folder.mkdir(parents=True, exist_ok=True)
    digest = hashlib.sha256(code.encode()).hexdigest()[:16]
    lib_path = folder / f"lib{name}_{digest}.so"
    if not lib_path.exists():
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            source, built = Path(tmp) / f"{name}.c", Path(tmp) / "lib.so"
            source.write_text(code)
            subprocess.run([compiler(), *COMMON_FLAGS, *strict_flags("float"), "-fPIC",
                            "-shared", str(source), "-o", str(built), "-lm"], check=True,
                           capture_output=True, text=True)
            os.replace(built, lib_path)
    return lib_path


def sent_move(it0: float, G: np.ndarray, hv: np.ndarray) -> float:
    """The first move finish sends: ``it0`` clamped into rows 0 and the first lower row."""
    low = len(DEFAULT_HORIZONS.inequality_rows()[0])
    return min(max(it0, hv[low] / G[low, 0]), hv[0] / G[0, 0])


@dataclass(frozen=True)
class IncompleteStats:
    """How the solver's steps end on random instances, first moves against DAQP's, mA."""

    real: str
    n_steps: int
    n: int
    incomplete: int
    worst_flagged_ma: float
    worst_unflagged_ma: float
    unflagged_over_target: int
    steps_needed_max: int
    #: passes of the point's polish, None for the C's
    passes: int | None = None


def _solved(f_qp: ca.Function, args: list) -> tuple[np.ndarray, float]:
    """DAQP's solution of the float64 QP of ``args``, and the first move's mA per unit."""
    H, g, G, hv, ma = (np.asarray(ca.densify(v)) for v in f_qp(*args))
    return solve_daqp(H, g.ravel(), G, hv.ravel()), float(ma.ravel()[0])


def random_instance_stats(n: int = 1500, seed: int = 2, n_steps: int = N_ITERATIONS,
                          real: str = "double", passes: int | None = None) -> IncompleteStats:
    """The solver in ``real`` with ``n_steps`` steps on ``n`` random instances.

    The reference is DAQP on the float64 QP of the same instance: a float32 error includes
    the rounding of the QP's construction, as in the float32 twin. ``passes``: the point's
    polish (:func:`finish_point`), the C's by default.
    """
    f_qp, f_start, f_step = random_qp_functions(real)
    f64_qp = random_qp_functions("double")[0]
    if real == "float":
        qp32, start32 = float32_function(f_qp, "rnd_qp"), float32_function(f_start, "rnd_start")
        step32 = float32_function(f_step, "rnd_step")
    rng = np.random.default_rng(seed)
    work = das.Layout(DEFAULT_HORIZONS.n).work_index
    flagged, unflagged, worst_need = [0.0], [0.0], 0
    for _ in range(n):
        args = random_instance(rng)
        exact, ma = _solved(f64_qp, args)
        if real == "float":
            _, _, G, hv, _ = qp32(*args)
            G = G.reshape(len(hv), -1, order="F")
            packed, it = start32(*args)
            for _ in range(n_steps):
                it = step32(packed, it)[0]
        else:
            _, _, G, hv, _ = (np.asarray(ca.densify(v)) for v in f_qp(*args))
            hv = hv.ravel()
            packed, it = (np.asarray(v).ravel() for v in f_start(*args))
            worst_need = max(worst_need, steps_needed(f_step, packed, it, DEFAULT_HORIZONS.n))
            for _ in range(n_steps):
                it = np.asarray(f_step(packed, it)).ravel()
        error = abs(sent_move(float(finish_point(real, passes)(it)[0]), G, hv) - exact[0]) * ma
        (flagged if it[work] else unflagged).append(error)
    target = UNFLAGGED_TARGET_MA[real]
    return IncompleteStats(real, n_steps, n, len(flagged) - 1, max(flagged), max(unflagged),
                           sum(1 for e in unflagged if e > target), worst_need, passes)


@dataclass(frozen=True)
class EnvelopeIncomplete:
    """Closed-loop runs on envelope plants (every plant at every level) with QP_INCOMPLETE.

    ``flagged_samples`` and ``worst_flagged_ma`` are None when the flagged runs were only
    counted, not run again.
    """

    envelope: str
    prefix: str
    n_iter: int
    plants: int
    runs: int
    runs_incomplete: int
    runs_solver_failed: int
    flagged_samples: int | None = None
    worst_flagged_ma: float | None = None


def with_steps(n_iter: int, real: str = "double"):
    """k2_cmpc (``real``) with at most ``n_iter`` dual steps, generated under build/."""
    from k2gen.codegen.write import controller_files, write_tree
    from k2gen.controllers.assemble import assemble
    from k2gen.controllers.cmpc import QpLaw
    from k2gen.controllers.front_end import FrontEnd
    from k2gen.controllers.qp_stage import ESTIMATOR
    from k2gen.sil.suite import Generated

    prefix = PREFIX + ("_f32" if real == "float" else "")
    front = FrontEnd.create(None, ESTIMATOR.key, None)
    spec = assemble(front, replace(QpLaw(front.limits, real=real), n_iter=n_iter), prefix, real)
    folder = BUILD_DIR / "cmpc_validation" / f"steps{n_iter}"
    write_tree(folder, {f"{prefix}/{k}": v for k, v in controller_files(spec).items()})
    return prefix, Generated(folder, {prefix: spec})


def flagged_move_errors(prefix: str, generated, samples: list, level_index: int,
                        n_iter: int) -> list[float]:
    """Run ``samples`` at one level again and return the error of every flagged move, mA.

    The C plant and the controller stepped from Python; the commands must be the chunk's.
    """
    from k2gen.campaign.c_runner import LEVELS, chunk_runs
    from k2gen.campaign.verdict import RUN_S
    from k2gen.controllers.qp_stage import INCOMPLETE_BIT
    from k2gen.native.batch import BatchController
    from k2gen.native.plant import CBatchPlant
    from k2gen.sil.scenarios import step

    level = LEVELS[level_index]
    _, _, u_chunk, _ = chunk_runs(prefix, samples, (level,), generated, traces=True)
    batch = BatchController(prefix, len(samples), generated.directory,
                            generated.specs.get(prefix))
    plant = CBatchPlant([(s.model, s.pert) for s in samples])
    sc = step(level, batch.spec.limits, hold_s=RUN_S)
    errors = []
    seen = np.zeros(len(samples), dtype=bool)
    for k, r in enumerate(sc.r_bar):
        u, status = batch.step(plant.measure(), np.full(len(samples), r))
        if not np.array_equal(u, u_chunk[0, :, k]):
            raise RuntimeError(f"{prefix}: the run again differs from the chunk at sample {k}")
        for i in np.flatnonzero(status >> INCOMPLETE_BIT.bit & 1):
            errors.append(_flagged_error(batch, int(i), n_iter))
            seen[i] = True
        plant.step(u)
    if not seen.all():
        raise RuntimeError(f"{prefix}: {int(np.sum(~seen))} runs flagged in the chunk are not "
                           "flagged when run again")
    return errors


def _flagged_error(batch, i: int, n_iter: int) -> float:
    """The error of instance ``i``'s move this sample: its QP and last iterate, mA."""
    qp, carry, iterates = batch.solver_work(i)
    it = iterates[n_iter % 2]  # every step ran: the buffer of the last iterate
    H, g, G, hv = unpack(qp)
    exact = solve_daqp(H, g, G, hv)
    x0 = float(finish_point(batch.spec.real)(it)[0])
    return abs(sent_move(x0, G, hv) - exact[0]) * carry[CARRY_HEAD] * LIMITS.u_max_ma


@cache
def finish_point(real: str, passes: int | None = None) -> Callable[[np.ndarray], np.ndarray]:
    """The point finish takes from a last iterate, in ``real`` as the C computes it.

    :func:`k2gen.controllers.qp_stage.sent_point`; ``passes`` of its polish instead of the
    C's (0: the steps' own point).
    """
    n = DEFAULT_HORIZONS.n
    it = ca.SX.sym("it", das.Layout(n, SOLVER_SETTINGS[real].polish).size)
    point = ca.Function("point", [it], [sent_point(it, n, real, passes)])
    if real == "float":
        point32 = float32_function(point, f"finish_point{'' if passes is None else passes}")
        return lambda it: point32(it)[0]
    return lambda it: np.asarray(point(it)).ravel()


def envelope_incomplete(envelope: str, n_plants: int = 10_000, seed: int = 1,
                        n_iter: int = N_ITERATIONS, chunk: int = 500, real: str = "double",
                        errors: bool = True) -> EnvelopeIncomplete:
    """How many of the campaign's closed loops set QP_INCOMPLETE (and SOLVER_FAILED).

    The campaign's C, plants and levels, k2_cmpc with at most ``n_iter`` dual steps. With
    ``errors``, every flagged run is run again and its flagged moves measured against DAQP.
    """
    from k2gen.actuator.envelope import sample_envelope
    from k2gen.campaign.c_runner import LEVELS, run_chunk
    from k2gen.controllers.qp_stage import INCOMPLETE_BIT, SOLVER_BIT

    prefix, generated = with_steps(n_iter, real)
    samples = sample_envelope(n_plants, seed, None, envelope)
    flagged: dict[int, list] = {j: [] for j in range(len(LEVELS))}
    bits = []
    for start in range(0, n_plants, chunk):
        part = samples[start:start + chunk]
        rows = run_chunk(prefix, part, generated=generated)
        for index, row in enumerate(rows):  # level-major: every sample at level 0, then 1...
            bits.append(row["status_bits"])
            if row["status_bits"] >> INCOMPLETE_BIT.bit & 1:
                flagged[index // len(part)].append(part[index % len(part)])
    moves = ([e for j, s in flagged.items() if s
              for e in flagged_move_errors(prefix, generated, s, j, n_iter)]
             if errors else None)
    return EnvelopeIncomplete(
        envelope, prefix, n_iter, n_plants, len(bits),
        sum(1 for b in bits if b >> INCOMPLETE_BIT.bit & 1),
        sum(1 for b in bits if b >> SOLVER_BIT.bit & 1),
        None if moves is None else len(moves),
        None if moves is None else max(moves, default=0.0))


def _random_row(r: IncompleteStats) -> str:
    label = "float64" if r.real == "double" else "float32"
    if r.passes == 0:
        label += ", the steps' own point (not sent)"
    elif r.passes is not None:
        label += f", {r.passes} polish pass{'es' if r.passes > 1 else ''} (not sent)"
    need = f"; the most any needs: {r.steps_needed_max}" if r.real == "double" else ""
    flagged = f"{r.worst_flagged_ma:.3g}" if r.incomplete else "–"
    return (f"| random instances, {label}, at most {r.n_steps} steps ({r.n}{need}) "
            f"| {r.incomplete} ({100 * r.incomplete / r.n:.1f} %) | {flagged} "
            f"| {r.worst_unflagged_ma:.3g} (target {UNFLAGGED_TARGET_MA[r.real]:g}): "
            f"{r.unflagged_over_target} over |")


def _envelope_row(e: EnvelopeIncomplete) -> str:
    if e.flagged_samples is None:
        flagged = "not run again"
    elif e.flagged_samples == 0:
        flagged = "–"
    else:
        flagged = f"{e.worst_flagged_ma:.3g} ({e.flagged_samples} flagged samples)"
    return (f"| envelope `{e.envelope}`, {e.prefix}, at most {e.n_iter} steps: {e.runs} runs "
            f"| {e.runs_incomplete} runs with QP_INCOMPLETE ({e.runs_solver_failed} with "
            f"SOLVER_FAILED) | {flagged} | not measured |")


def incomplete_section(n_random: int = 1500, n_plants: int = 10_000) -> list[str]:
    """docs/cmpc.md's section on QP_INCOMPLETE: the measurements and their table."""
    rnds = [random_instance_stats(n_random, n_steps=k, real=real, passes=passes)
            for k, real, passes in ((N_ITERATIONS, "double", None),
                                    (OLD_N_ITERATIONS, "double", None),
                                    (N_ITERATIONS, "float", None), (N_ITERATIONS, "float", 0),
                                    (N_ITERATIONS, "float", 1))]
    unpolished, one_pass = rnds[3], rnds[4]
    envs = [envelope_incomplete(e, n_plants, n_iter=k, real=real, errors=k == N_ITERATIONS)
            for e in ("standard", "hydraulics")
            for k, real in ((N_ITERATIONS, "double"), (OLD_N_ITERATIONS, "double"),
                            (N_ITERATIONS, "float"))]
    return [
        "## When the steps run out: QP_INCOMPLETE",
        "",
        "When the QP needs more steps than the solver has, status bit 9 (`QP_INCOMPLETE`) "
        "is set and the move sent is the last iterate's first move (the minimizer on fewer "
        "rows than the solution's) clamped into its current range [0, U_max] and its slew "
        "bound (`k2gen/controllers/qp_stage.py`: `applied_move`): feasible, never silently "
        "taken for the optimum. How often, and how far the move sent is from DAQP's exact "
        "one (`k2gen/studies/qp_incomplete.py`; the move before finish rounds one below "
        "0.5 mA to a closed valve, which it does to the exact move too), on",
        "",
        f"- {n_random} random instances of the unit test's generator (`random_instance`: "
        "states and weights far from any closed loop), against DAQP on the float64 QP: "
        "float64 is CasADi's evaluation; float32 the same QP, start and steps printed in "
        "single precision by k2gen's emitter and compiled, so its error includes the "
        "float32 rounding of the QP itself;",
        "- the campaign's closed loops (its C, `k2gen.campaign.c_runner`) on "
        f"{n_plants} plants of each envelope, each at the three levels. The C reports only "
        "the status bits of a run, so every flagged run of today's solver is run again (the "
        "same C plant and controller, stepped from Python; its commands equal the chunk's "
        "bit for bit, or the page is not written) and at each flagged sample the QP and the "
        "last iterate are read from the controller's state and the QP solved by DAQP:",
        "",
        "| QPs | incomplete | largest first-move error, flagged mA "
        "| largest first-move error, not flagged mA |",
        "|---|---|---|---|",
        *[_random_row(r) for r in rnds],
        *[_envelope_row(e) for e in envs],
        "",
        f"The solver before issue 28 (7 steps, each finding its row first: {OLD_N_ITERATIONS} "
        f"here) is measured beside today's {N_ITERATIONS} on the same plants: where its rows "
        "show runs, it sent those unsolved moves without a word (its flagged runs are "
        "counted, not run again). The float32 twin's flags are, as far as measured, its "
        "rounding: a row a few 1e-6 over its bound that no step removes (its tolerance is "
        "`SOLVER_SETTINGS` in `k2gen/controllers/qp_stage.py`).",
        "",
        "In float32 the point the steps reach is not the one sent. Each step moves the "
        "point by a step length times a direction, and in single precision those updates "
        "add up: on the random instances with the smallest pressure weight and no move "
        f"weight, the steps' own point is up to {unpolished.worst_unflagged_ma:.3g} mA of "
        f"the first move from DAQP's ({unpolished.unflagged_over_target} of {unpolished.n} "
        "over 0.05 mA, not flagged), while its active set is the solution's (checked "
        "when this was found: on every one of those the minimizer on the steps' active set, "
        "solved in float64, was within 2e-4 mA of DAQP's). The float32 solver therefore "
        "keeps each active row's bound in its state, and finish puts the point back onto "
        f"its active rows, {das.PASSES} times (`polished` in "
        "`k2gen/symbolic/dual_active_set.py`; one pass leaves up to "
        f"{one_pass.worst_unflagged_ma:.3g} mA, {one_pass.unflagged_over_target} over, in "
        "the rows above). The float32 row without a note is the move sent. float64 sends "
        "the steps' own point: its drift is the table's first row, and its C and goldens "
        "are unchanged by this.",
        "",
    ]
