"""k2_cmpc's fixed-iteration QP solver against OSQP and DAQP run to tight tolerance.

QP instances are recorded from closed-loop runs of the controller (the same prepare stage the
C runs), plus constructed edge cases (slew bound active, pressure ceiling active, ceiling
out of reach so that the slack is used). On each, the first move of the generated solver is
compared with the exact one; then the closed loop with the exact QP solution replaces the
iterations and its metrics are compared with the generated solver's.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache

import casadi as ca
import numpy as np

from k2gen.actuator.model import LIMITS, SINGLE_MODEL, THREE_REGION_MODEL, HammersteinModel
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.controllers import get_spec
from k2gen.controllers.front_end import CARRY_HEAD
from k2gen.controllers.qp_stage import (
    DEFAULT_HORIZONS,
    N_ITERATIONS,
    SOLVER_SETTINGS,
    law_fields,
    sample_qp,
)
from k2gen.controllers.spec import ControllerSpec
from k2gen.sil.metrics import StepMetrics, step_metrics
from k2gen.sil.scenarios import Scenario, ramp, stairs, step, step_sequence
from k2gen.symbolic import dual_active_set as das
from k2gen.symbolic.qp import Actuator, Horizons, QpWeights, condensed_qp
from k2gen.symbolic.qp_scaling import inequality_form
from k2gen.symbolic.valve_bank import Local

PREFIX = "k2_cmpc"
FIRST_MOVE_TOLERANCE_MA = 0.001 * LIMITS.u_max_ma
#: issue 15: the generated solver's first move against the exact QP (DAQP), every instance
EXACT_TOLERANCE_MA = 0.01


@cache
def g_sparsity(horizons: Horizons = DEFAULT_HORIZONS) -> ca.Sparsity:
    """Sparsity of the inequality matrix G, as packed by the prepare stage."""
    c = {f.name: ca.SX.sym(f.name) for f in law_fields()}
    loc = Local(*[ca.SX.sym(k) for k in ("pole", "gain", "u_dz")])
    qp = sample_qp(loc, *[ca.SX.sym(k) for k in ("lag", "bias", "p", "i", "u_prev", "r")],
                   c, horizons, LIMITS)
    G, _ = inequality_form(qp.A, qp.lower, qp.upper, *horizons.inequality_rows())
    return G.sparsity()


def unpack(qp_vec: np.ndarray, horizons: Horizons = DEFAULT_HORIZONS
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """H, g, G (dense), h of one recorded instance (scaled units)."""
    n = horizons.n
    sp = g_sparsity(horizons)
    H = qp_vec[:n * n].reshape(n, n, order="F")
    g = qp_vec[n * n:n * n + n]
    G = np.asarray(ca.DM(sp, qp_vec[n * n + n:n * n + n + sp.nnz()]).full())
    h = qp_vec[n * n + n + sp.nnz():n * n + n + sp.nnz() + sp.size1()]
    return H, g, G, h


def solve_daqp(H, g, G, h) -> np.ndarray:
    """The QP's exact solution by DAQP (``G x <= h``)."""
    import daqp

    x_daqp, _, flag, _ = daqp.solve(H, g, G, h, np.full(len(h), -1e30))
    if flag < 1:
        raise RuntimeError(f"DAQP exit flag {flag}")
    return np.asarray(x_daqp)


def solve_exact(H, g, G, h) -> tuple[np.ndarray, np.ndarray]:
    """The same QP by DAQP and by OSQP (eps 1e-10, polished)."""
    import osqp
    from scipy import sparse

    x_daqp = solve_daqp(H, g, G, h)
    # unit-norm rows (the same QP) let OSQP reach 1e-10 within its iteration limit
    norms = np.linalg.norm(G, axis=1)
    prob = osqp.OSQP()
    prob.setup(sparse.csc_matrix(np.triu(H)), g, sparse.csc_matrix(G / norms[:, None]),
               np.full(len(h), -np.inf), h / norms, eps_abs=1e-10, eps_rel=1e-10,
               max_iter=1_000_000, polishing=True, verbose=False)
    return x_daqp, prob.solve(raise_error=True).x


@dataclass
class Stepper:
    """The controller's stages evaluated in Python, with an optional exact QP solve."""

    exact: bool = False
    spec: ControllerSpec | None = None
    horizons: Horizons = DEFAULT_HORIZONS
    #: calibration values that differ from the defaults
    calibration: dict[str, float] = field(default_factory=dict)
    #: also count, per sample, the dual steps its QP needs (up to STEP_CAP)
    count_steps: bool = False

    def __post_init__(self) -> None:
        self.spec = self.spec or get_spec(PREFIX)
        cal = {**self.spec.default_calibration(), **self.calibration}
        #: the calibration input of init and of every stage
        self.calib = self.spec.calib_vector(cal)
        #: (qp, generated first move mA, mA per scaled unit of the first move)
        self.instances: list[tuple[np.ndarray, float, float]] = []
        #: per sample, the dual steps that changed the solver's state (count_steps)
        self.steps: list[int] = []
        self.reset()

    def reset(self) -> None:
        """Back to the initial state."""
        self.x = np.asarray(self.spec.init(self.calib)).ravel()

    def step(self, p_meas: float, p_ref: float) -> tuple[float, int]:
        """One sample; records (qp, generated first move mA, mA per scaled unit)."""
        st = self.spec.solver
        qp, carry, it = (np.asarray(v).ravel()
                         for v in st.prepare(self.x, self.calib, 1.0, p_meas, p_ref))
        if self.count_steps:
            self.steps.append(steps_needed(st.iterate, qp, it, self.horizons.n))
        for _ in range(st.n_iter):
            it = np.asarray(st.iterate(qp, it)).ravel()
        n = self.horizons.n
        scale0 = carry[CARRY_HEAD] * LIMITS.u_max_ma
        generated = it[0] * scale0
        if self.exact:
            x_exact = solve_daqp(*unpack(qp, self.horizons))
            it = it.copy()
            it[:n] = x_exact
        self.instances.append((qp, generated, scale0))
        x_next, u, status, _ = st.finish(self.x, carry, it, self.calib, 1.0)
        self.x = np.asarray(x_next).ravel()
        return float(u), int(status)


#: more steps than any QP has needed
STEP_CAP = 40


def steps_needed(iterate: ca.Function, qp: np.ndarray, start: np.ndarray, n: int) -> int:
    """How many dual active-set steps change the solution, from ``start`` (up to STEP_CAP)."""
    watched = das.Layout(n).progress()
    it = start
    for k in range(STEP_CAP):
        nxt = np.asarray(iterate(qp, it)).ravel()
        # a step without work leaves the point, so every later step is one too
        if np.array_equal(nxt[watched], it[watched]):
            return k
        it = nxt
    return STEP_CAP


#: the slowest valve of docs/requirements.md §7's envelope: the bank's lag and delay make the
#: lagged output rows matter
SLOW_VALVE = Perturbations(current_lag_s=0.005, delay_samples=3)


@dataclass(frozen=True)
class RecordedRun:
    """A closed-loop run whose QPs are recorded."""

    label: str
    model: HammersteinModel
    perturbations: Perturbations | None
    scenario: Scenario
    calibration: dict[str, float] = field(default_factory=dict)


RUNS = [
    RecordedRun("single model, 25/50/75 % steps", SINGLE_MODEL, None, step_sequence()),
    RecordedRun("three-region model, stairs", THREE_REGION_MODEL, None, stairs()),
    RecordedRun("single model, ramp, 0.05 bar noise", SINGLE_MODEL,
                Perturbations(noise_sigma_bar=0.05, seed=2), ramp()),
    RecordedRun("three-region model, steps, 0.05 bar noise", THREE_REGION_MODEL,
                Perturbations(noise_sigma_bar=0.05, seed=3), step_sequence()),
    RecordedRun("slow valve (5 ms lag, 3-sample delay), steps", SINGLE_MODEL, SLOW_VALVE,
                step_sequence()),
]

Instance = tuple[np.ndarray, float, float]


def recorded_runs(count_steps: bool = False) -> list[Stepper]:
    """The steppers of the closed-loop runs of k2_cmpc in RUNS, each run to its end."""
    from k2gen.sil.loop import run_closed_loop

    out = []
    for run in RUNS:
        stepper = Stepper(calibration=run.calibration, count_steps=count_steps)
        plant = Plant(run.model, run.perturbations) if run.perturbations else Plant(run.model)
        run_closed_loop(stepper, plant, run.scenario)
        out.append(stepper)
    return out


def recorded_instances(every: int = 10, runs: list[Stepper] | None = None) -> list[Instance]:
    """QP instances from the recorded runs (``runs``, or run now), every ``every``-th."""
    return [inst for stepper in (runs or recorded_runs()) for inst in stepper.instances[::every]]


def edge_instances() -> dict[str, Instance]:
    """Constructed cases: slew bound active, ceiling active, ceiling out of reach."""
    stepper = Stepper()
    cases = {}
    # a jump from rest to 75 %: the first move wants U_max, the slew bound allows 100 mA
    stepper.reset()
    stepper.step(0.0, 0.75 * LIMITS.p_max_bar)
    cases["slew bound active"] = stepper.instances[-1]
    # just below the ceiling with the valve open: the ceiling caps the move
    stepper.reset()
    names = [sig.name for sig in stepper.spec.state]
    stepper.x[names.index("p_prev")] = 10.9
    stepper.x[names.index("u_past_1")] = 300.0
    stepper.step(10.95, 10.5)
    cases["pressure ceiling active"] = stepper.instances[-1]
    # far above the ceiling: no move can reach it in time, the slack carries it
    stepper.reset()
    stepper.step(30.0, 10.0)
    cases["ceiling out of reach (slack used)"] = stepper.instances[-1]
    return cases


def first_move_errors(instances: list[Instance]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """|generated - DAQP| and |generated - OSQP| first moves in mA, and DAQP's slack."""
    err_daqp, err_osqp, slack = [], [], []
    for qp, generated_ma, ma_per_unit in instances:
        x_daqp, x_osqp = solve_exact(*unpack(qp))
        err_daqp.append(abs(generated_ma - x_daqp[0] * ma_per_unit))
        err_osqp.append(abs(generated_ma - x_osqp[0] * ma_per_unit))
        slack.append(x_daqp[-1])
    return np.asarray(err_daqp), np.asarray(err_osqp), np.asarray(slack)


@cache
def random_qp_functions(real: str = "double") -> tuple[ca.Function, ca.Function, ca.Function]:
    """The QP of random parameters, its solver start, one solver step (``real``'s settings).

    ``qp(par, wt, lag, acting, drive) -> (H, g, G, h, first move's mA per scaled unit)``,
    ``start(...) -> (packed, it)``, ``step(packed, it) -> it``: the unit test's instances
    (:func:`random_instance`), far from any closed loop.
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
    it = das.start(qp.H, Hinv, qp.g, G, hv, G.shape[0] - 1)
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


@dataclass(frozen=True)
class IncompleteStats:
    """How the solver's steps end on random instances, first moves against DAQP's, mA."""

    n: int
    incomplete: int
    worst_flagged_ma: float
    worst_unflagged_ma: float
    steps_needed_max: int


def random_instance_stats(n: int = 1500, seed: int = 2,
                          n_steps: int = N_ITERATIONS) -> IncompleteStats:
    """The solver (float64) with ``n_steps`` steps on ``n`` random instances."""
    import daqp

    f_qp, f_start, f_step = random_qp_functions()
    rng = np.random.default_rng(seed)
    work = das.Layout(DEFAULT_HORIZONS.n).work_index
    flagged, unflagged, worst_need = [0.0], [0.0], 0
    for _ in range(n):
        args = random_instance(rng)
        H, g, G, hv, ma = (np.asarray(ca.densify(v)) for v in f_qp(*args))
        exact, _, flag, _ = daqp.solve(H, g.ravel(), G, hv.ravel(), np.full(len(hv), -1e30))
        if flag < 1:
            raise RuntimeError(f"DAQP exit flag {flag}")
        packed, it = f_start(*args)
        it = np.asarray(it).ravel()
        worst_need = max(worst_need, steps_needed(f_step, np.asarray(packed).ravel(), it,
                                                  DEFAULT_HORIZONS.n))
        for _ in range(n_steps):
            it = np.asarray(f_step(packed, it)).ravel()
        # finish's clamp into the first move's range and slew: rows 0 and the first lower one
        low = len(DEFAULT_HORIZONS.inequality_rows()[0])
        sent = min(max(it[0], hv[low, 0] / G[low, 0]), hv[0, 0] / G[0, 0])
        error = abs(sent - exact[0]) * float(ma.ravel()[0])
        (flagged if it[work] else unflagged).append(error)
    return IncompleteStats(n, len(flagged) - 1, max(flagged), max(unflagged), worst_need)


@dataclass(frozen=True)
class EnvelopeIncomplete:
    """Closed-loop runs on envelope plants (every plant at every level) with QP_INCOMPLETE."""

    envelope: str
    prefix: str
    n_iter: int
    plants: int
    runs: int
    runs_incomplete: int
    runs_solver_failed: int


#: the bound on the steps before issue 28, measured beside today's: 7 steps, each finding
#: its row first, are 8 here (the first only finds the row)
OLD_N_ITERATIONS = 8


def _with_steps(n_iter: int, real: str = "double"):
    """k2_cmpc (``real``) with at most ``n_iter`` dual steps, generated under build/."""
    from dataclasses import replace

    from k2gen.codegen.write import controller_files, write_tree
    from k2gen.controllers.assemble import assemble
    from k2gen.controllers.cmpc import QpLaw
    from k2gen.controllers.front_end import FrontEnd
    from k2gen.controllers.qp_stage import ESTIMATOR
    from k2gen.native.build import BUILD_DIR
    from k2gen.sil.suite import Generated

    prefix = PREFIX + ("_f32" if real == "float" else "")
    front = FrontEnd.create(None, ESTIMATOR.key, None)
    spec = assemble(front, replace(QpLaw(front.limits, real=real), n_iter=n_iter), prefix, real)
    folder = BUILD_DIR / "cmpc_validation" / f"steps{n_iter}"
    write_tree(folder, {f"{prefix}/{k}": v for k, v in controller_files(spec).items()})
    return prefix, Generated(folder, {prefix: spec})


def envelope_incomplete(envelope: str, n_plants: int = 10_000, seed: int = 1,
                        n_iter: int = N_ITERATIONS, chunk: int = 500, real: str = "double"
                        ) -> EnvelopeIncomplete:
    """How many of the campaign's closed loops set QP_INCOMPLETE (and SOLVER_FAILED).

    The campaign's C, plants and levels, k2_cmpc with at most ``n_iter`` dual steps.
    """
    from k2gen.actuator.envelope import sample_envelope
    from k2gen.campaign.c_runner import run_chunk
    from k2gen.controllers.qp_stage import INCOMPLETE_BIT, SOLVER_BIT

    prefix, generated = _with_steps(n_iter, real)
    samples = sample_envelope(n_plants, seed, None, envelope)
    bits = [row["status_bits"] for i in range(0, n_plants, chunk)
            for row in run_chunk(prefix, samples[i:i + chunk], generated=generated)]
    return EnvelopeIncomplete(envelope, prefix, n_iter, n_plants, len(bits),
                              sum(1 for b in bits if b >> INCOMPLETE_BIT.bit & 1),
                              sum(1 for b in bits if b >> SOLVER_BIT.bit & 1))


def closed_loop_against_exact(level: float, model=SINGLE_MODEL) -> tuple[StepMetrics,
                                                                        StepMetrics]:
    """Step metrics of the closed loop with the generated solver and with the exact QP."""
    from k2gen.sil.loop import run_closed_loop

    sc = step(level)
    out = []
    for exact in (False, True):
        traj = run_closed_loop(Stepper(exact=exact), Plant(model), sc)
        out.append(step_metrics(traj.p_bar, sc.steps[0], sc.ts_s, LIMITS.p_max_bar))
    return out[0], out[1]


def validation_markdown() -> str:
    """Run the whole validation and return docs/cmpc.md."""
    runs = recorded_runs(count_steps=True)
    instances = recorded_instances(runs=runs)
    err_daqp, err_osqp, _ = first_move_errors(instances)
    edges = edge_instances()
    counts = np.asarray([k for stepper in runs for k in stepper.steps])
    hist = np.bincount(counts)
    rnds = [random_instance_stats(n_steps=k) for k in (N_ITERATIONS, OLD_N_ITERATIONS)]
    rnd = rnds[0]
    envs = [envelope_incomplete(e, n_iter=k, real=real) for e in ("standard", "hydraulics")
            for k, real in ((N_ITERATIONS, "double"), (OLD_N_ITERATIONS, "double"),
                            (N_ITERATIONS, "float"))]
    lines = [
        "# k2_cmpc: the generated QP solver against OSQP and DAQP",
        "",
        "Reproduce with `make cmpc-validation` (writes this page). Formulation: "
        "`k2gen/symbolic/qp.py`; solver: `k2gen/symbolic/dual_active_set.py`, "
        f"at most {N_ITERATIONS} steps of Goldfarb and Idnani's dual active-set method per "
        "sample; "
        "OSQP (eps 1e-10, polished) and DAQP solve the same scaled QP exactly.",
        "",
        "## The operation count, and the bound on the steps",
        "",
        "Every sample runs prepare (front end, QP, the solver's first state), then at most "
        f"{N_ITERATIONS} dual steps (the first only finds the row to add), then finish. A "
        "step has no branch on the data beyond "
        "its selections, and each finds the row to add at the point it leaves, so the "
        "solver's state says whether the QP is solved: the C ends the steps there (a step "
        "after convergence would change nothing). The step's count therefore varies with "
        "the steps taken; its worst case is the count with every step run (`make qp-bench` "
        "measures both).",
        "",
        "The dual method starts from the cost's minimizer with the slack on its bound, which "
        "is dual feasible, and every step either adds the most violated row (a full step) "
        "or drops an active row whose multiplier reached zero (a partial step, after which "
        "the same row is added). Every iterate is the exact minimizer on its active set, "
        "and the dual objective never falls and rises with every full step of positive "
        "length, so (degenerate steps of zero length aside) no active set comes back and the "
        "method ends in finitely many steps, at the exact solution. A general "
        "bound is the number of active sets (rows of at most 3 out of "
        f"{g_sparsity().size1()}), far beyond any that occurs; the bound used is measured "
        f"instead. Over every sample of the recorded runs ({len(counts)} QPs), the steps "
        "that changed the solution:",
        "",
        "| steps | " + " | ".join(str(k) for k in range(len(hist))) + " |",
        "|---|" + "---|" * len(hist),
        "| QPs | " + " | ".join(str(int(v)) for v in hist) + " |",
        "",
        "## When the steps run out: QP_INCOMPLETE",
        "",
        "When the QP needs more steps than the solver has, status bit 9 (`QP_INCOMPLETE`) "
        "is set and the move sent is the last iterate's first move (the minimizer on fewer "
        "rows than the solution's) clamped into its current range [0, U_max] and its slew "
        "bound (`k2gen/controllers/qp_stage.py`: `applied_move`): feasible, never silently "
        "taken for the optimum. How often, on",
        "",
        f"- {rnd.n} random instances of the unit test's generator (`random_instance`: "
        "states and weights far from any closed loop), float64, first moves against DAQP's;",
        "- the campaign's closed loops (its C, `k2gen.campaign.c_runner`) on "
        f"{envs[0].plants} plants of each envelope, each at the three levels:",
        "",
        "| QPs | incomplete | largest first-move error, flagged mA "
        "| largest first-move error, not flagged mA (target 1e-06) |",
        "|---|---|---|---|",
        *[f"| random instances, at most {k} steps ({r.n}; the most any needs: "
          f"{r.steps_needed_max}) | {r.incomplete} ({100 * r.incomplete / r.n:.1f} %) "
          f"| {r.worst_flagged_ma:.3g} | {r.worst_unflagged_ma:.3g} |".replace(
              "| 0 (0.0 %) | 0 |", "| 0 (0.0 %) | – |")
          for k, r in zip((N_ITERATIONS, OLD_N_ITERATIONS), rnds, strict=True)],
        *[f"| envelope `{e.envelope}`, {e.prefix}, at most {e.n_iter} steps: {e.runs} runs "
          f"| {e.runs_incomplete} runs with QP_INCOMPLETE ({e.runs_solver_failed} with "
          "SOLVER_FAILED) | – | – |" for e in envs],
        "",
        f"The solver before issue 28 (7 steps, each finding its row first: {OLD_N_ITERATIONS} "
        f"here) is measured beside today's {N_ITERATIONS} on the same plants: where its "
        "rows show runs, it sent those "
        "unsolved moves without a word. The first-move error of a flagged move on the "
        "envelopes is not measured: the campaign's C reports the status bits, not the QPs. "
        "The float32 twin's flags are, as far as measured, its rounding: a row a few 1e-6 "
        "over its bound that no step removes; a tolerance of 1e-5 flags far fewer but lets "
        "the twin's first move part from float64's by up to 0.9 mA (`SOLVER_SETTINGS` in "
        "`k2gen/controllers/qp_stage.py`). Its moves are not measured against DAQP here.",
        "",
        f"## {len(instances)} QP instances recorded from closed-loop runs",
        "",
        "Every 10th sample of: " + "; ".join(run.label for run in RUNS) + ".",
        "",
        "| reference solver | largest first-move difference mA | 99th percentile mA "
        "| median mA | tolerance mA |",
        "|---|---|---|---|---|",
    ]
    for name, err in (("DAQP", err_daqp), ("OSQP", err_osqp)):
        tolerance = EXACT_TOLERANCE_MA if name == "DAQP" else FIRST_MOVE_TOLERANCE_MA
        lines.append(f"| {name} | {err.max():.3g} | {np.quantile(err, 0.99):.3g} "
                     f"| {np.median(err):.3g} | {tolerance:g} |")
    lines += ["", "## Constructed edge cases", "",
              "| case | first move mA | slack (DAQP) | difference to DAQP mA |",
              "|---|---|---|---|"]
    for name, inst in edges.items():
        e_d, _, slack = first_move_errors([inst])
        lines.append(f"| {name} | {inst[1]:.3f} | {slack[0]:.4g} | {e_d[0]:.3g} |")
    lines += ["", "## Closed loop: generated solver against the exact QP solution", "",
              "| plant | step % | overshoot % generated / exact | T_r ms | T_s ms |",
              "|---|---|---|---|---|"]
    for model in (SINGLE_MODEL, THREE_REGION_MODEL):
        for level in (0.25, 0.5, 0.75):
            gen, ex = closed_loop_against_exact(level, model)
            lines.append(f"| {model.name} | {level * 100:.0f} | {gen.overshoot_pct:.3f} / "
                         f"{ex.overshoot_pct:.3f} | {gen.rise_ms:.0f} / {ex.rise_ms:.0f} "
                         f"| {gen.settle_ms:.0f} / {ex.settle_ms:.0f} |")
    lines.append("")
    return "\n".join(lines)
