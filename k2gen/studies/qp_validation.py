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
    law_fields,
    sample_qp,
)
from k2gen.controllers.spec import ControllerSpec
from k2gen.sil.metrics import StepMetrics, step_metrics
from k2gen.sil.scenarios import Scenario, ramp, stairs, step, step_sequence
from k2gen.symbolic import dual_active_set as das
from k2gen.symbolic.qp import Horizons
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
                   c, horizons, LIMITS, ca.SX.sym("near_fold"))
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
        # as the C: the steps end once the iterate says a further one changes nothing
        # (the reference composition runs them all, to the same result)
        for _ in range(st.n_iter):
            if st.work_index is not None and it[st.work_index] == 0.0:
                break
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
    from k2gen.studies.qp_incomplete import incomplete_section

    runs = recorded_runs(count_steps=True)
    instances = recorded_instances(runs=runs)
    err_daqp, err_osqp, _ = first_move_errors(instances)
    edges = edge_instances()
    counts = np.asarray([k for stepper in runs for k in stepper.steps])
    hist = np.bincount(counts)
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
        *incomplete_section(),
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
