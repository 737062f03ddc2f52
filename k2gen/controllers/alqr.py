"""k2_alqr: adaptive LQR with integral action, its Riccati equation solved on the ECU (ch. 5).

The normalized-gradient estimate of k2_ampc gives, every sample, the first-order model; it
is augmented with the integral of the tracking error (5.3) and the infinite-horizon LQR gain
(5.5)-(5.6) follows from the Riccati solution of :mod:`k2gen.symbolic.riccati`:
``N_DOUBLINGS`` doublings, that is ``2^N_DOUBLINGS`` Riccati iterations, applied to the
previous sample's solution. The move is

    w = f w_ss(r) - K_p (p - f r) - K_q q,     w_ss(r) = (1 - pole) r / gain,

``f`` the reference feed-forward fraction (``f = 0`` is the thesis's ``u = -K x`` (5.7),
``f = 1`` regulates the deviation from the model's steady state, so that the integral only
has to remove the model's error), then saturation with the integral frozen while saturated
(anti-windup), and the dead-zone inverse. The Riccati equation runs in full-scale units
(``p / P_max``, ``q / P_max``, ``w / U_max``) with the cost divided by ``R``, so that its
numbers stay of order one in float32 too.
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
from k2gen.symbolic.logic import both, clamp, in_range, select
from k2gen.symbolic.riccati import (
    doubling_step,
    lqr_gain,
    pack,
    riccati_map,
    unpack,
)

#: doublings per sample, 2^8 = 256 Riccati iterations, warm-started. With the default
#: weights the gain is back within 1e-6 of the DARE's one or two samples after the model
#: jumps anywhere in the projection box (worst corner, gain_min with pole_max: closed-loop
#: radius 0.996, 8 samples); with the thesis weights (radius 0.99984) 130 samples.
#: docs/alqr.md has the measurements
N_DOUBLINGS = 8
RICCATI_STATE = (
    Signal("ric_s_pp", "-", "Riccati solution, pressure entry (full-scale units, / R)"),
    Signal("ric_s_pq", "-", "Riccati solution, cross entry"),
    Signal("ric_s_qq", "-", "Riccati solution, integral entry"),
)

SOLVER_BIT = StatusBit(3, "RICCATI_FAILED", "the Riccati solution or the gain was not "
                       "finite: the last move is held and the next sample starts cold")

SUMMARY = (
    "Adaptive LQR with integral action (thesis ch. 5): the normalized-gradient estimate of "
    "k2_ampc, the model augmented with the integral state (5.3), the infinite-horizon gain "
    "(5.5)-(5.6) from {n} doublings ({iters} Riccati iterations) of the Riccati equation "
    "warm-started from the previous sample, a reference feed-forward, saturation with the "
    "integral frozen while saturated, then the dead-zone inverse. Tuned default, not the "
    "thesis settings (5.8): with Q_x = 10, Q_int = 5, R = 1 in bar, bar*s and mA the "
    "integral mode has a 7 s time constant; the preset \"thesis\" keeps them for "
    "comparison (docs/alqr.md)."
)

PRESETS = {
    # thesis (5.8): Q_x = 10, Q_int = 5, R = 1, gamma = 0.1, the law u = -K x (5.7)
    "thesis": {"q_x": 10.0, "q_int": 5.0, "r_w": 1.0, "gamma": 0.1, "ff_frac": 0.0},
}


def law_fields() -> tuple[CalibField, ...]:
    """Weights of the LQR and the shape of the law."""
    f = CalibField
    return (
        f("q_x", 3e3, 0.0, 1e12, "1/bar^2", "pressure weight Q_x (5.5)"),
        f("q_int", 1e7, 0.0, 1e16, "1/(bar*s)^2", "integral weight Q_int (5.5); > 0, or the "
          "integral mode is not detectable and the Riccati equation has no stabilizing "
          "solution", lo_open=True),
        f("r_w", 1.0, 0.0, 1e12, "1/mA^2", "input weight R (5.5)", lo_open=True),
        f("q_int_max_bar_s", 0.5, 0.0, 1e3, "bar*s", "clamp of the integral state",
          lo_open=True),
        f("ff_frac", 1.0, 0.0, 1.0, "-", "reference feed-forward: 1 regulates the deviation "
          "from the model's steady state, 0 is the thesis's u = -K x (5.7)"),
    )


def augmented_model(pole: ca.SX, gain_bar_per_ma: ca.SX, limits: Limits
                    ) -> tuple[ca.SX, ca.SX]:
    """``A``, ``B`` of (5.3) in full-scale units: pressure, then the integral state."""
    A = ca.vertcat(ca.horzcat(pole, 0.0), ca.horzcat(-limits.ts_s, 1.0))
    B = ca.vertcat(gain_bar_per_ma * (limits.u_max_ma / limits.p_max_bar), 0.0)
    return A, B


def cost_weights(c: dict[str, ca.SX], limits: Limits) -> ca.SX:
    """``Q / R`` in full-scale units (the Riccati equation is solved with ``R = 1``)."""
    P, U = limits.p_max_bar, limits.u_max_ma
    per_r = (P * P) / (c["r_w"] * (U * U))
    return ca.diag(ca.vertcat(c["q_x"] * per_r, c["q_int"] * per_r))


def solution_entries(S: ca.SX) -> list[ca.SX]:
    """The three entries of a symmetric 2x2 as stored in the state."""
    return [S[0, 0], S[0, 1], S[1, 1]]


def solution_matrix(entries: list[ca.SX]) -> ca.SX:
    """A symmetric 2x2 from its three stored entries."""
    return ca.vertcat(ca.horzcat(entries[0], entries[1]), ca.horzcat(entries[1], entries[2]))


#: what prepare hands to finish
CARRY = ("pole", "gain", "p_used", "r", "meas_ok", "ref_ok", "q_cand", "error_bar")
#: calibration fields finish reads
FINISH_CALIB = ("u_dz_ma", "ff_frac", "r_open_bar")


def build_stages(prefix: str, limits: Limits
                 ) -> tuple[tuple[CalibField, ...], SolverStages, ca.Function]:
    """The calibration table, the staged step (prepare, doubling x N, finish) and init.

    In C the doubling is one small function called ``N_DOUBLINGS`` times in a loop, not
    unrolled: 4 KB of code instead of about 13 KB, for 14 % more instructions (Cortex-M7).
    """
    option = ESTIMATORS["ng"]
    fields = (*estimator_fields(limits, option), *law_fields(), *guard_fields(limits))
    c = {f.name: ca.SX.sym(f.name) for f in fields}
    step_names = [f.name for f in fields if f.name not in INIT_ONLY]
    x = ca.SX.sym("x", len(STATE) + len(RICCATI_STATE))
    xs = ca.vertsplit(x)
    calib_ok, p_meas, p_ref = ca.SX.sym("calib_ok"), ca.SX.sym("p_meas"), ca.SX.sym("p_ref")

    # prepare: guards, estimator, integral candidate, the doubling's starting point
    meas_ok, r, ref_ok, p_used = guarded_inputs(xs, c, p_meas, p_ref, limits)
    (pole, gain), error_bar = estimate(option, xs, p_used, both(meas_ok, xs[6]), c, limits)
    q_cand = integral_candidate(xs[4], meas_ok, r, p_used, c, limits)
    A, B = augmented_model(pole, gain, limits)
    start = pack(A, ca.mtimes(B, B.T), cost_weights(c, limits))
    carry = ca.vertcat(pole, gain, p_used, r, meas_ok, ref_ok, q_cand, error_bar)
    prepare = ca.Function(f"{prefix}_prepare",
                          [x, *[c[n] for n in step_names], calib_ok, p_meas, p_ref],
                          [ca.densify(carry), ca.densify(start)],
                          ["x", *step_names, "calib_ok", "p_meas", "p_ref"],
                          ["carry", "iterate"])

    it = ca.SX.sym("it", start.shape[0])
    # dense: the C buffers hold every entry, structural zeros (A's upper right) included
    iterate = ca.Function(f"{prefix}_iterate", [it],
                          [ca.densify(pack(*doubling_step(*unpack(it))))], ["it"], ["it_next"])

    carry_in, it_in = ca.SX.sym("carry", len(CARRY)), ca.SX.sym("it", start.shape[0])
    fin = dict(zip(CARRY, ca.vertsplit(carry_in), strict=True))
    x_next, u, status = _finish(xs, fin, unpack(it_in), c, calib_ok, limits)
    finish = ca.Function(f"{prefix}_finish",
                         [x, carry_in, it_in, *[c[n] for n in FINISH_CALIB], calib_ok],
                         [x_next, u, status, fin["error_bar"]],
                         ["x", "carry", "it", *FINISH_CALIB, "calib_ok"],
                         ["x_next", "u", "status", "pred_error"])
    stages = SolverStages(prepare, iterate, N_DOUBLINGS, finish, FINISH_CALIB)
    return fields, stages, _init(prefix, fields, c)


def _finish(xs: list[ca.SX], fin: dict[str, ca.SX], doubled: tuple[ca.SX, ca.SX, ca.SX],
            c: dict[str, ca.SX], calib_ok: ca.SX, limits: Limits
            ) -> tuple[ca.SX, ca.SX, ca.SX]:
    """Warm start, gain, law, anti-windup, dead-zone inverse and the next state."""
    pole, gain, r, q_cand = fin["pole"], fin["gain"], fin["r"], fin["q_cand"]
    A, B = augmented_model(pole, gain, limits)
    S = riccati_map(*doubled, solution_matrix(xs[len(STATE):]))
    K = lqr_gain(A, B, ca.SX(1.0), S) * (limits.u_max_ma / limits.p_max_bar)  # mA/bar
    ff = c["ff_frac"]
    w_ss = (1.0 - pole) * r / gain
    w_free = ff * w_ss - K[0] * (fin["p_used"] - ff * r) - K[1] * q_cand
    ok = in_range(w_free, -1e9, 1e9)  # NaN and infinities fail
    for entry in solution_entries(S):
        ok = both(ok, in_range(entry, -1e30, 1e30))
    w_max = limits.u_max_ma - c["u_dz_ma"]
    w = select(ok, clamp(w_free, 0.0, w_max), clamp(xs[3], 0.0, w_max))
    unsaturated = both(ok, in_range(w_free, 0.0, w_max))
    q = xs[4]
    w_applied, q_next, u = valve_command(w, unsaturated, q_cand, q, r, c, calib_ok, limits)
    # invalid calibration: estimates, integral and Riccati solution frozen, valve closed;
    # a failed solution restarts cold
    keep = [select(calib_ok, new, old) for new, old in zip((pole, gain), xs[:2], strict=True)]
    s_next = [select(both(calib_ok, ok), new, select(calib_ok, 0.0, old))
              for new, old in zip(solution_entries(S), xs[len(STATE):], strict=True)]
    x_next = ca.vertcat(*keep, fin["p_used"], w_applied, select(calib_ok, q_next, q), r,
                        fin["meas_ok"], *s_next)
    status = status_word(fin["meas_ok"], fin["ref_ok"], calib_ok, select(calib_ok, ok, 1.0))
    return x_next, u, status


def _init(prefix: str, fields: tuple[CalibField, ...], c: dict[str, ca.SX]) -> ca.Function:
    """The initial state: the estimate in the box, the Riccati solution cold (zero).

    The first sample's doublings then give ``F^(2^N)(0)``, the gain of a 256-step horizon:
    with the default weights at most 2e-6 from the DARE's, and within 1e-6 from the second
    sample on (docs/alqr.md). Solving it here, unrolled, would triple the code for a
    single call.
    """
    x0 = initial_state(ESTIMATORS["ng"], c)
    return ca.Function(f"{prefix}_casadi_init", [c[f.name] for f in fields],
                       [ca.vertcat(x0, ca.DM.zeros(len(RICCATI_STATE)))],
                       [f.name for f in fields], ["x0"])


def make_spec(prefix: str = "k2_alqr", real: str = "double",
              limits: Limits | None = None) -> ControllerSpec:
    """The spec of k2_alqr (``real="float"``: its twin)."""
    limits = limits or SINGLE_MODEL.limits
    fields, stages, init = build_stages(prefix, limits)
    return ControllerSpec(
        prefix=prefix, real=real, limits=limits, calib=fields, cross_checks=CROSS_CHECKS,
        state=STATE + RICCATI_STATE, outputs=OUTPUTS, status_bits=STATUS_BITS + (SOLVER_BIT,),
        step=stages.composed_step(prefix), init=init,
        summary=SUMMARY.format(n=N_DOUBLINGS, iters=2 ** N_DOUBLINGS),
        outputs_from_state=OUTPUTS_FROM_STATE,
        init_only=tuple(n for n in INIT_ONLY if n in {f.name for f in fields}),
        presets=PRESETS,
        solver=stages,
    )
