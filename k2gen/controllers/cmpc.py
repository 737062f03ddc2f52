"""k2_cmpc: adaptive constrained horizon MPC, its QP solved on the ECU (SPEC.md 5.1).

The estimate of k2_ampc feeds, every sample, the condensed QP of
:mod:`k2gen.symbolic.qp` (input, slew-rate and soft overshoot constraints, explicit and/or
implicit integral action), solved by a fixed number of interior-point iterations
(:mod:`k2gen.symbolic.ipm`) warm-started from the previous solution; the first move goes
through the dead-zone inverse. In C the step is three CasADi functions: ``prepare`` (guards,
estimator, QP), ``iterate`` (one solver iteration, called a fixed number of times in a loop)
and ``finish`` (first move, dead-zone inverse, state).
"""

from __future__ import annotations

import casadi as ca

from k2gen.actuator.model import SINGLE_MODEL, Limits
from k2gen.controllers.adaptive import (
    CROSS_CHECKS,
    INIT_ONLY,
    OUTPUTS,
    OUTPUTS_FROM_STATE,
    STATE,
    STATUS_BITS,
    estimate,
    estimator_fields,
    guard_fields,
    guarded_inputs,
    initial_state,
    integral_candidate,
    status_word,
    valve_command,
)
from k2gen.controllers.estimator_options import ESTIMATORS
from k2gen.controllers.spec import CalibField, ControllerSpec, Signal, SolverStages, StatusBit
from k2gen.symbolic.ipm import (
    IpmSettings,
    inequality_form,
    ipm_start,
    iteration_function,
    pack_qp,
)
from k2gen.symbolic.logic import both, clamp, in_range, select
from k2gen.symbolic.qp import Actuator, Horizons, QpWeights, condensed_qp

DEFAULT_HORIZONS = Horizons(hp=20, hc=2, lagged_outputs=True)
#: longest transport delay the actuator model can be calibrated to, samples
MAX_DELAY = 8
#: the carry vector prepare hands to finish: CARRY_HEAD scalars, then the n column scales
#: of the QP, the lag pole and the delay one-hot
CARRY_HEAD = 8
CLOSED_VALVE_MA = 0.5
#: interior-point iterations per sample: with 10 and the central warm start, the first move
#: on the QPs recorded in closed loop is within 0.2 mA of DAQP and OSQP (docs/cmpc.md), in
#: float32 too. 9 left 1.1 mA where the slack takes over, and a cold start needs 12 for
#: the same accuracy
N_ITERATIONS = 10
#: float32 copes with these floors (tried: 1e-6 / 1e-5 cost 400 mA near active-set changes)
IPM_SETTINGS = {"double": IpmSettings(mu_floor=1e-10, positive_floor=1e-14),
                "float": IpmSettings(mu_floor=1e-8, positive_floor=1e-8)}

SUMMARY = (
    "Adaptive constrained horizon MPC (SPEC 5.1): the normalized-gradient estimate of "
    "k2_ampc, then every sample the condensed QP over Hp = {hp}, Hc = {hc} with input, "
    "slew-rate and soft overshoot constraints and integral action, solved by {n} "
    "interior-point iterations warm-started from the previous solution, then the dead-zone "
    "inverse. The overshoot ceiling is a constraint on the predicted pressure, so it holds "
    "where the one-step law of k2_ampc overshoots (a longer current lag and delay)."
)


def law_fields() -> tuple[CalibField, ...]:
    """Weights and constraint settings of the QP."""
    f = CalibField
    return (
        f("q_p", 1e8, 0.0, 1e12, "1/bar^2", "pressure tracking weight Q_p", lo_open=True),
        f("r_w", 0.0, 0.0, 1e12, "1/mA^2", "input weight R"),
        f("r_dw", 3e5, 0.0, 1e12, "1/mA^2", "input increment weight (2.35)"),
        f("q_int", 3e12, 0.0, 1e16, "1/(bar*s)^2", "integral weight Q_int (2.32)"),
        f("q_int_max_bar_s", 0.5, 0.0, 1e3, "bar*s", "clamp of the integral state",
          lo_open=True),
        f("rho_slack", 1e10, 0.0, 1e16, "1/bar^2", "penalty of the output-constraint slack",
          lo_open=True),
        f("overshoot_frac", 0.04, 0.0, 1.0, "-", "pressure ceiling above the reference "
          "(inside the 5 % settling band, so that riding it counts as settled)"),
        f("dw_max_ma", 100.0, 0.0, 1000.0, "mA", "slew-rate bound per sample", lo_open=True),
        f("model_delay_samples", 0.0, 0.0, float(MAX_DELAY), "samples",
          "transport delay of the valve the prediction assumes (rounded to a whole sample)"),
        f("model_lag_s", 0.0, 0.0, 0.1, "s", "time constant of the solenoid current lag the "
          "prediction assumes (0: none)"),
    )


def actuator_state() -> tuple[Signal, ...]:
    """The moves still on their way to the valve, and the lagged input acting on it."""
    past = tuple(Signal(f"w_past_{i + 1}", "mA", f"move of {i + 1} samples ago")
                 for i in range(MAX_DELAY))
    return (*past, Signal("w_acting", "mA", "lagged virtual input acting on the valve"))


def build_stages(prefix: str, limits: Limits, horizons: Horizons, real: str):
    """prepare, iterate, finish and init as CasADi functions."""
    option = ESTIMATORS["ng"]
    fields = (*estimator_fields(limits, option), *law_fields(), *guard_fields(limits))
    c = {f.name: ca.SX.sym(f.name) for f in fields}
    step_names = [f.name for f in fields if f.name not in INIT_ONLY]
    n = horizons.n
    n_act = MAX_DELAY + 1
    x = ca.SX.sym("x", len(STATE) + n_act + n)
    xs = ca.vertsplit(x)
    calib_ok, p_meas, p_ref = ca.SX.sym("calib_ok"), ca.SX.sym("p_meas"), ca.SX.sym("p_ref")
    step_inputs = [x, *[c[k] for k in step_names], calib_ok, p_meas, p_ref]
    step_input_names = ["x", *step_names, "calib_ok", "p_meas", "p_ref"]

    qp_vec, carry, it0, G = _prepare_outputs(xs, c, p_meas, p_ref, limits, horizons)
    # dense: the iterations read every entry, structural zeros included
    prepare = ca.Function(f"{prefix}_prepare", step_inputs,
                          [ca.densify(qp_vec), ca.densify(carry), ca.densify(it0)],
                          step_input_names, ["qp", "carry", "iterate"])
    iterate = iteration_function(f"{prefix}_iterate", G, qp_vec.shape[0], n, IPM_SETTINGS[real])

    carry_in = ca.SX.sym("carry", carry.shape[0])
    it_in = ca.SX.sym("it", iterate.size1_in(1))
    x_next, u, status, error_n = _finish_outputs(xs, carry_in, it_in, c, calib_ok, limits, n)
    finish_names = [k for k in step_names if k in ("u_dz_ma", "r_open_bar", "dw_max_ma")]
    finish = ca.Function(f"{prefix}_finish",
                         [x, carry_in, it_in, *[c[k] for k in finish_names], calib_ok],
                         [x_next, u, status, error_n],
                         ["x", "carry", "it", *finish_names, "calib_ok"],
                         ["x_next", "u", "status", "pred_error"])
    x0 = ca.vertcat(initial_state(option, c), ca.DM.zeros(n_act + n))
    init = ca.Function(f"{prefix}_casadi_init", [c[f.name] for f in fields], [x0],
                       [f.name for f in fields], ["x0"])
    return fields, SolverStages(prepare, iterate, N_ITERATIONS, finish, finish_names), init


def _split_extra_state(xs: list[ca.SX]) -> tuple[list[ca.SX], ca.SX, list[ca.SX]]:
    """The state after the shared part: moves in the delay line, acting input, warm start."""
    extra = xs[len(STATE):]
    return extra[:MAX_DELAY], extra[MAX_DELAY], extra[MAX_DELAY + 1:]


def _prepare_outputs(xs: list[ca.SX], c: dict[str, ca.SX], p_meas: ca.SX, p_ref: ca.SX,
                     limits: Limits, horizons: Horizons
                     ) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """Guards, estimator (on the input that acted), integral candidate, QP, start.

    Returns the packed QP, the carry to finish, the solver's starting point and ``G``.
    """
    past, acting, warm_prev = _split_extra_state(xs)
    x_acting = [*xs[:3], acting, *xs[4:]]
    meas_ok, r, ref_ok, p_used = guarded_inputs(x_acting, c, p_meas, p_ref, limits)
    (pole, gain), error_bar = estimate(ESTIMATORS["ng"], x_acting, p_used,
                                       both(meas_ok, xs[6]), c, limits)
    lag_pole = ca.exp(-limits.ts_s / ca.fmax(c["model_lag_s"], 1e-9))
    delay = c["model_delay_samples"]
    onehot = [both(delay > d - 0.5, delay <= d + 0.5) for d in range(MAX_DELAY + 1)]
    actuator = Actuator(lag_pole, onehot, past, acting)
    q_cand = integral_candidate(xs[4], meas_ok, r, p_used, c, limits)
    w_max = limits.u_max_ma - c["u_dz_ma"]
    weights = QpWeights(c["q_p"], c["q_int"], c["r_w"], c["r_dw"], c["rho_slack"],
                        c["overshoot_frac"], c["dw_max_ma"])
    qp = condensed_qp(pole, gain, p_used, xs[3], q_cand, r, w_max, weights, horizons, limits,
                      actuator)
    G, h = inequality_form(qp.A, qp.lower, qp.upper, *horizons.inequality_rows())
    qp_vec = pack_qp(qp.H, qp.g, G, h)
    carry = ca.vertcat(pole, gain, p_used, r, meas_ok, ref_ok, q_cand, error_bar,
                       qp.col_scale, lag_pole, *onehot)
    it0 = ipm_start(G, h, qp.scale(ca.vertcat(*warm_prev)))
    return qp_vec, carry, it0, G


def _finish_outputs(xs: list[ca.SX], carry_in: ca.SX, it_in: ca.SX, c: dict[str, ca.SX],
                    calib_ok: ca.SX, limits: Limits, n: int
                    ) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """First move, integral, clutch open, dead-zone inverse, next state."""
    past, acting, warm_prev = _split_extra_state(xs)
    pole_n, gain_n, p_used_n, r_n, meas_ok_n, ref_ok_n, q_cand_n, error_n = \
        ca.vertsplit(carry_in[:CARRY_HEAD])
    raw = it_in[:n] * carry_in[CARRY_HEAD:CARRY_HEAD + n]  # back to full-scale units
    # a solver breakdown (a non-finite iterate) must neither reach the valve nor stay in the
    # warm start: the last move is held and the next sample starts cold
    solver_ok = ca.SX(1.0)
    for i in range(n):
        solver_ok = both(solver_ok, in_range(raw[i], -1e6, 1e6))
    solution = ca.vertcat(*[select(solver_ok, raw[i], 0.0) for i in range(n)])
    lag_n, onehot_n = carry_in[CARRY_HEAD + n], ca.vertsplit(carry_in[CARRY_HEAD + 1 + n:])
    w_max_ma = limits.u_max_ma - c["u_dz_ma"]
    # the solver lands on a closed valve only to within its accuracy: a move below half a
    # mA is that residue, and opening the valve to the dead zone for it would make the
    # current chatter between 0 and u_dz
    w0 = clamp(select(solver_ok, solution[0] * limits.u_max_ma, xs[3]), 0.0, w_max_ma)
    w0 = ca.if_else(w0 > CLOSED_VALVE_MA, w0, 0.0)
    # mA: the first move counts as saturated within this of a bound; wider than the
    # solver's accuracy in float32, so that both precisions freeze the integral alike
    margin = 1.0
    # conditional integration: frozen while the first move sits on its range or slew bound
    slew = c["dw_max_ma"] - margin
    unsaturated = both(in_range(w0, margin, w_max_ma - margin),
                       in_range(w0 - xs[3], -slew, slew))
    w_applied, q_next, u = valve_command(w0, unsaturated, q_cand_n, xs[4], r_n, c, calib_ok,
                                         limits)
    warm = [select(calib_ok, solution[i], warm_prev[i]) for i in range(n)]
    # the move that reaches the valve now (d samples old), then the current lag
    moves = [w_applied, *past]
    arriving = sum(weight * moves[d] for d, weight in enumerate(onehot_n))
    acting_next = lag_n * acting + (1.0 - lag_n) * arriving
    x_next = ca.vertcat(select(calib_ok, pole_n, xs[0]), select(calib_ok, gain_n, xs[1]),
                        p_used_n, w_applied, select(calib_ok, q_next, xs[4]), r_n, meas_ok_n,
                        w_applied, *past[:-1], acting_next, *warm)
    status = status_word(meas_ok_n, ref_ok_n, calib_ok, solver_ok)
    return x_next, u, status, error_n


def make_spec(prefix: str = "k2_cmpc", real: str = "double", horizons: Horizons | None = None,
              limits: Limits | None = None) -> ControllerSpec:
    """The spec of k2_cmpc (``real="float"``: its twin) for the given horizons."""
    limits = limits or SINGLE_MODEL.limits
    horizons = horizons or DEFAULT_HORIZONS
    fields, stages, init = build_stages(prefix, limits, horizons, real)
    warm_state = tuple(Signal(f"qp_warm_{i}", "-", f"previous QP solution, entry {i}")
                       for i in range(horizons.n))
    return ControllerSpec(
        prefix=prefix, real=real, limits=limits, calib=fields, cross_checks=CROSS_CHECKS,
        state=STATE + actuator_state() + warm_state, outputs=OUTPUTS,
        status_bits=STATUS_BITS + (StatusBit(3, "SOLVER_FAILED", "the QP solver produced a "
                                             "non-finite iterate: the last move is held and "
                                             "the next sample starts cold"),),
        step=stages.composed_step(prefix), init=init,
        summary=SUMMARY.format(hp=horizons.hp, hc=horizons.hc, n=N_ITERATIONS),
        outputs_from_state=OUTPUTS_FROM_STATE,
        init_only=tuple(n for n in INIT_ONLY if n in {f.name for f in fields}),
        solver=stages,
    )
