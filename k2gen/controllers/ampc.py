"""k2_ampc and its siblings: adaptive one-step MPC with one of the four estimators (ch. 4)."""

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
from k2gen.controllers.estimator_options import ESTIMATORS, EstimatorOption
from k2gen.controllers.spec import CalibField, ControllerSpec
from k2gen.symbolic.logic import both, select
from k2gen.symbolic.mpc import one_step_move

SUMMARY_NG = (
    "Adaptive one-step MPC (thesis ch. 4): normalized-gradient estimate of the first-order "
    "model with projection, explicit saturated solution of (2.26) with explicit integral "
    "action, then the dead-zone inverse. Tuned default, not the thesis settings (4.22): their "
    "initial estimate alpha(0) = -8.49e-3, beta(0) = 0.0406 is far from the valve, so steps "
    "overshoot by 13-63 % and settle in 240-670 ms; started at the identified model instead, "
    "R = 1e-4 still makes the move dead-beat, and 0.05 bar of sensor noise reaches the valve "
    "as about 350 mA of command noise across the dead zone, while Q_int = 0 leaves an offset "
    "when the dead zone is off. The default starts at the identified single model, keeps "
    "gamma = 0.05 (section 4.3.4), softens the move with R = 300 and removes the offset with "
    "Q_int = 3e12; docs/tuning.md has the numbers."
)

SUMMARY_OTHER = (
    "Adaptive one-step MPC as k2_ampc (explicit saturated solution of (2.26) with explicit "
    "integral action, dead-zone inverse, the same guards), with the {title} estimate of the "
    "first-order model instead of the normalized gradient: projected into the same box{cov}. "
    "Law calibration as k2_ampc; the estimator defaults are tuned on the reference plants "
    "(docs/estimators.md has the study)."
)

PRESETS = {
    # thesis (4.22), for comparison only: see SUMMARY for why it is not the default
    "thesis": {
        "pole_init": 8.4937e-3, "gain_init_bar_per_ma": 0.040574, "q_p": 1e8, "q_int": 0.0,
        "r_w": 1e-4, "gamma": 0.01, "est_deadband_bar": 0.0, "pole_min": 1e-3,
        "gain_max_bar_per_ma": 0.1,
    },
}


def calibration_table(limits: Limits, option: EstimatorOption) -> tuple[CalibField, ...]:
    """Calibration fields: the estimator's, the one-step law's, the guards'."""
    f = CalibField
    return (
        *estimator_fields(limits, option),
        f("q_p", 1e8, 0.0, 1e12, "1/bar^2", "pressure tracking weight Q_p", lo_open=True),
        f("r_w", 300.0, 0.0, 1e12, "1/mA^2", "input weight R"),
        f("q_int", 3e12, 0.0, 1e16, "1/(bar*s)^2", "integral weight Q_int (2.32)"),
        f("q_int_max_bar_s", 0.5, 0.0, 1e3, "bar*s", "clamp of the integral state",
          lo_open=True),
        *guard_fields(limits),
    )


def build_functions(prefix: str, limits: Limits,
                    option: EstimatorOption) -> tuple[ca.Function, ca.Function]:
    """The CasADi ``step`` and ``init`` functions."""
    fields = calibration_table(limits, option)
    c = {f.name: ca.SX.sym(f.name) for f in fields}
    x = ca.SX.sym("x", len(STATE) + len(option.state))
    p_meas, p_ref = ca.SX.sym("p_meas"), ca.SX.sym("p_ref")
    xs = ca.vertsplit(x)
    pole, gain, p_prev, w_prev, q, r_prev, prev_valid = xs[:7]

    calib_ok = ca.SX.sym("calib_ok")
    meas_ok, r, ref_ok, p_used = guarded_inputs(xs, c, p_meas, p_ref, limits)
    est_next, error_bar = estimate(option, xs, p_used, both(meas_ok, prev_valid), c, limits)

    q_cand = integral_candidate(q, meas_ok, r, p_used, c, limits)
    w_max = limits.u_max_ma - c["u_dz_ma"]
    move = one_step_move(est_next[0], est_next[1], p_used, r, q_cand, c["q_p"],
                         c["q_int"], c["r_w"], w_max, limits.ts_s)
    w_applied, q_next, u = valve_command(move.w_ma, move.unsaturated, q_cand, q, r, c,
                                         calib_ok, limits)

    # invalid calibration: estimates and integral frozen, the valve closed (so the last
    # move is 0); pressure, reference and validity history keep tracking the inputs,
    # which depend on the state alone and stay finite whatever the calibration
    frozen = [select(calib_ok, new, old) for new, old in zip(est_next, xs[:2] + xs[7:],
                                                              strict=True)]
    x_next = ca.vertcat(*frozen[:2], p_used, w_applied, select(calib_ok, q_next, q), r,
                        meas_ok, *frozen[2:])
    status = status_word(meas_ok, ref_ok, calib_ok)
    step_names = [f.name for f in fields if f.name not in INIT_ONLY]
    # pred_error is not masked: with CALIB_INVALID set it is not meaningful
    step = ca.Function(f"{prefix}_casadi_step",
                       [x, *[c[n] for n in step_names], calib_ok, p_meas, p_ref],
                       [x_next, u, status, error_bar],
                       ["x", *step_names, "calib_ok", "p_meas", "p_ref"],
                       ["x_next", "u", "status", "pred_error"])
    init = ca.Function(f"{prefix}_casadi_init", [c[f.name] for f in fields],
                       [initial_state(option, c)], [f.name for f in fields], ["x0"])
    return step, init


def make_spec(prefix: str = "k2_ampc", real: str = "double", estimator: str = "ng",
              limits: Limits | None = None) -> ControllerSpec:
    """The spec of an adaptive MPC.

    ``real`` is ``"double"`` or ``"float"`` (the twin), ``estimator`` one of ``ng``, ``ug``,
    ``kf``, ``ff``.
    """
    limits = limits or SINGLE_MODEL.limits
    option = ESTIMATORS[estimator]
    step, init = build_functions(prefix, limits, option)
    fields = calibration_table(limits, option)
    summary = SUMMARY_NG if estimator == "ng" else SUMMARY_OTHER.format(
        title=option.title,
        cov=", with a covariance kept symmetric, positive definite and within "
            "[cov_min, cov_max]" if option.has_covariance else "")
    return ControllerSpec(
        prefix=prefix, real=real, limits=limits, calib=fields,
        cross_checks=CROSS_CHECKS + option.cross_checks, state=STATE + option.state,
        outputs=OUTPUTS, status_bits=STATUS_BITS, step=step, init=init, summary=summary,
        outputs_from_state=OUTPUTS_FROM_STATE,
        init_only=tuple(n for n in INIT_ONLY if n in {f.name for f in fields}),
        presets=PRESETS if estimator == "ng" else {},
    )
