"""What every adaptive controller shares: status bits, state, guards, the estimator stage."""

from __future__ import annotations

import casadi as ca

from k2gen.actuator.model import SINGLE_MODEL, Limits
from k2gen.controllers.estimator_options import EstimatorOption
from k2gen.controllers.spec import CalibField, CrossCheck, Signal, StatusBit
from k2gen.symbolic.deadzone import dead_zone_inverse
from k2gen.symbolic.estimators import (
    Covariance,
    ProjectionBox,
    apply_correction,
    regression,
)
from k2gen.symbolic.guards import guarded_reference, measurement_ok
from k2gen.symbolic.logic import both, clamp, negate, select

NOMINAL = SINGLE_MODEL.regions[0]

STATUS_BITS = (
    StatusBit(0, "MEAS_REJECTED", "p_meas was NaN, +-Inf or outside [p_meas_min_bar, "
              "p_meas_max_bar]: the model prediction was used and nothing was learned"),
    StatusBit(1, "REF_CLAMPED", "p_ref was outside [0, P_max] (clamped) or NaN (last "
              "reference kept)"),
    StatusBit(2, "CALIB_INVALID", "a calibration field the step uses is outside its range or "
              "a relation is broken: u = 0 mA, estimates and integral frozen"),
)

STATE = (
    Signal("pole_hat", "-", "estimated pole of the first-order model (= -alpha)"),
    Signal("gain_hat", "bar/mA", "estimated input gain (= beta)"),
    Signal("p_prev", "bar", "pressure used at the previous sample"),
    Signal("w_prev", "mA", "virtual input (current above the dead zone) applied last"),
    Signal("integral", "bar*s", "integral of the tracking error (2.30)"),
    Signal("r_prev", "bar", "last reference used"),
    Signal("prev_valid", "-", "1 when the previous measurement was accepted"),
)

OUTPUTS = (
    Signal("w", "mA", "virtual input before the dead-zone inverse"),
    Signal("pole_hat", "-", "estimated pole after this sample"),
    Signal("gain_hat", "bar/mA", "estimated gain after this sample"),
    Signal("integral", "bar*s", "integral state after this sample"),
    Signal("p_used", "bar", "pressure the law used (measurement or model prediction)"),
    Signal("pred_error", "bar", "one-step prediction error of the estimator"),
)


def estimator_fields(limits: Limits, option: EstimatorOption) -> tuple[CalibField, ...]:
    """Dead zone, the estimator's own fields, dead band, initial estimate, projection box."""
    f = CalibField
    return (
        f("u_dz_ma", NOMINAL.u_dz_ma, 0.0, limits.u_max_ma, "mA", "valve dead zone",
          hi_open=True),
        *option.fields,
        f("est_deadband_bar", 0.1, 0.0, limits.p_max_bar, "bar",
          "no learning below this prediction error"),
        f("pole_init", NOMINAL.pole, 0.0, 1.0, "-", "initial pole estimate (= -alpha(0))",
          lo_open=True, hi_open=True),
        f("gain_init_bar_per_ma", NOMINAL.gain_bar_per_ma, 0.0, 1.0, "bar/mA",
          "initial gain estimate (= beta(0))", lo_open=True),
        f("pole_min", 0.5, 0.0, 1.0, "-", "projection: smallest pole", lo_open=True,
          hi_open=True),
        f("pole_max", 0.9995, 0.0, 1.0, "-", "projection: largest pole (< 1: stable model)",
          lo_open=True, hi_open=True),
        f("gain_min_bar_per_ma", 1e-5, 0.0, 1.0, "bar/mA", "projection: smallest gain",
          lo_open=True),
        f("gain_max_bar_per_ma", 1e-2, 0.0, 1.0, "bar/mA", "projection: largest gain",
          lo_open=True),
    )


def guard_fields(limits: Limits, on_open: str = "valve closed, integral cleared"
                 ) -> tuple[CalibField, ...]:
    """Clutch-open threshold and the plausible measurement range.

    ``on_open`` says what the law does when the clutch is open.
    """
    p_max = limits.p_max_bar
    f = CalibField
    return (
        f("r_open_bar", 0.0, 0.0, 0.1 * p_max, "bar",
          f"clutch open at or below this reference: {on_open}"),
        f("p_meas_min_bar", -0.05 * p_max, -p_max, 0.0, "bar", "plausible measurement: lowest"),
        f("p_meas_max_bar", 1.1 * p_max, 0.5 * p_max, 2.0 * p_max, "bar",
          "plausible measurement: highest"),
    )


CROSS_CHECKS = (
    CrossCheck("pole_min", "pole_max"),
    CrossCheck("pole_min", "pole_init", strict=False),
    CrossCheck("pole_init", "pole_max", strict=False),
    CrossCheck("gain_min_bar_per_ma", "gain_max_bar_per_ma"),
    CrossCheck("gain_min_bar_per_ma", "gain_init_bar_per_ma", strict=False),
    CrossCheck("gain_init_bar_per_ma", "gain_max_bar_per_ma", strict=False),
)


#: used by init only: init projects them into the box, so step need not check them
INIT_ONLY = ("pole_init", "gain_init_bar_per_ma", "cov_init")

#: output fields that are the state after the step
OUTPUTS_FROM_STATE = (("w", "w_prev"), ("pole_hat", "pole_hat"), ("gain_hat", "gain_hat"),
                      ("integral", "integral"), ("p_used", "p_prev"))


def guarded_inputs(x: list[ca.SX], c: dict[str, ca.SX], p_meas: ca.SX, p_ref: ca.SX,
                   limits: Limits) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """``meas_ok``, the reference used, ``ref_ok`` and the pressure used.

    The pressure used is the model's prediction when the measurement is rejected.
    """
    pole, gain, p_prev, w_prev, r_prev = x[0], x[1], x[2], x[3], x[5]
    meas_ok = measurement_ok(p_meas, c["p_meas_min_bar"], c["p_meas_max_bar"])
    r, ref_ok = guarded_reference(p_ref, r_prev, limits.p_max_bar)
    return meas_ok, r, ref_ok, select(meas_ok, p_meas, pole * p_prev + gain * w_prev)


def estimate(option: EstimatorOption, x: list[ca.SX], p_used: ca.SX, may_learn: ca.SX,
              c: dict[str, ca.SX], limits: Limits) -> tuple[list[ca.SX], ca.SX]:
    """The estimator's next state entries (pole, gain, covariance...) and its error, bar.

    Nothing is learned when ``may_learn`` is 0 (a rejected measurement now or at the
    previous sample) or when the prediction error is within the dead band: sensor noise
    alone must not move the estimate (no drift, no bursting, no covariance wind-up).
    """
    pole, gain, p_prev, w_prev = x[0], x[1], x[2], x[3]
    reg = regression(pole, gain, p_prev, w_prev, p_used, limits)
    learn = both(may_learn, ca.fabs(reg.error_n) * limits.p_max_bar > c["est_deadband_bar"])
    cov = Covariance(*x[7:10]) if option.has_covariance else None
    d_pole, d_gain, cov_new = option.update(reg, cov, c)
    box = ProjectionBox(c["pole_min"], c["pole_max"], c["gain_min_bar_per_ma"],
                        c["gain_max_bar_per_ma"])
    pole_new, gain_new = apply_correction(pole, gain, d_pole, d_gain, box, limits)
    # a select, not a 0/1 factor: the C compiler then skips the update when not learning
    entries = [select(learn, pole_new, pole), select(learn, gain_new, gain),
               *option.next_state(cov_new, x[7:10], learn, c)]
    return entries, may_learn * (reg.error_n * limits.p_max_bar)


def integral_candidate(q: ca.SX, meas_ok: ca.SX, r: ca.SX, p_used: ca.SX,
                       c: dict[str, ca.SX], limits: Limits) -> ca.SX:
    """The integral (2.30) after this sample's error, clamped to ``+-q_int_max_bar_s``.

    A rejected measurement adds nothing (``p_used`` is then the finite model prediction).
    """
    q_limit = c["q_int_max_bar_s"]
    return clamp(q + meas_ok * (limits.ts_s * (r - p_used)), -q_limit, q_limit)


def valve_command(w_ma: ca.SX, unsaturated: ca.SX, q_cand: ca.SX, q: ca.SX, r: ca.SX,
                  c: dict[str, ca.SX], calib_ok: ca.SX, limits: Limits
                  ) -> tuple[ca.SX, ca.SX, ca.SX]:
    """The move applied, the next integral and the valve current, from a law's move.

    The integral is frozen while the move is saturated (conditional integration). A
    reference at or below ``r_open_bar`` means "clutch open": valve closed, integral cleared
    (a dead zone calibrated too high would otherwise hold a residual pressure). An invalid
    calibration closes the valve. Then the dead-zone inverse.
    """
    closing = c["r_open_bar"] >= r
    q_next = ca.if_else(closing, 0.0, select(unsaturated, q_cand, q))
    w_applied = ca.if_else(both(calib_ok, negate(closing)), w_ma, 0.0)
    return w_applied, q_next, dead_zone_inverse(w_applied, c["u_dz_ma"], limits.u_max_ma)


def status_word(meas_ok: ca.SX, ref_ok: ca.SX, calib_ok: ca.SX,
                solver_ok: ca.SX | None = None) -> ca.SX:
    """Bit i set when check i failed (1 meas, 2 ref, 4 calib, 8 solver), each a 0/1 value."""
    if solver_ok is None:
        return 7.0 - meas_ok - 2.0 * ref_ok - 4.0 * calib_ok
    return 15.0 - meas_ok - 2.0 * ref_ok - 4.0 * calib_ok - 8.0 * solver_ok


def initial_state(option: EstimatorOption, c: dict[str, ca.SX]) -> ca.SX:
    """A bad initial estimate (NaN too) starts at the box edge, never outside it."""
    x0 = [clamp(c["pole_init"], c["pole_min"], c["pole_max"]),
          clamp(c["gain_init_bar_per_ma"], c["gain_min_bar_per_ma"], c["gain_max_bar_per_ma"]),
          0.0, 0.0, 0.0, 0.0, 0.0]
    return ca.vertcat(*x0, *option.initial_state(c))


