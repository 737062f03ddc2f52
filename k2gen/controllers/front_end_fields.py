"""The front end's tables: calibration fields, relations, state entries, outputs, status bits.

What every robust controller carries before its law (:mod:`k2gen.controllers.front_end` has
what it computes): the estimator's fields, the valve bank's (base models, lag poles, its
settings), the guards'; the state entries of the estimator, the bank and the delay line; the
outputs it reports and the three status bits of the C contract.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from types import MappingProxyType

from k2gen.actuator.model import (
    GAIN_MAX_BAR_PER_MA,
    SINGLE_MODEL,
    THREE_REGION_MODEL,
    HammersteinModel,
    Limits,
)
from k2gen.controllers.estimator_options import EstimatorOption
from k2gen.controllers.spec import CalibField, CrossCheck, Signal, StatusBit
from k2gen.errors import K2GenError
from k2gen.symbolic import valve_bank as vb

#: the common bits 0-7 of out.status (a law's own bits start at LAW_STATUS_BIT); bits 0-2
#: come from the step function, 3 and 4 from the C contract around it
STATUS_BITS = (
    StatusBit(0, "MEAS_REJECTED", "p_meas was NaN, +-Inf or outside [p_meas_min_bar, "
              "p_meas_max_bar]: the model prediction was used and nothing was learned",
              reaction="nothing for a sample or two; persistent (say 20 ms), the sensor or its "
                       "wiring is faulty: the controller runs on its model alone, so raise a "
                       "sensor fault and take the transmission's fault reaction for the clutch"),
    StatusBit(1, "REF_CLAMPED", "p_ref was outside [0, P_max] (clamped) or NaN (last "
              "reference kept)",
              reaction="a fault of the calling software: log it and fix the caller"),
    StatusBit(2, "CALIB_INVALID", "the calibration read this sample has a field outside its "
              "range or a broken relation: the step goes on with the last calibration that "
              "was whole and valid (none ever seen since init: u = 0 mA, nothing learned)",
              reaction="expected for a sample or two while a tool writes; persistent, "
                       "CALIB_SAFE_REACTION follows; at start-up, flash a valid calibration "
                       "(the valve stays closed)"),
    StatusBit(3, "CALIB_SAFE_REACTION", "the calibration has been invalid for longer than "
              "calib_hold_s: the current ramps to 0 mA at safe_ramp_ma_per_s",
              reaction="treat the clutch as unavailable (a fault reaction, a trouble code); "
                       "control resumes once a whole valid calibration is written: from a "
                       "closed valve at once, else at no more than the same rate"),
    StatusBit(4, "STATE_RESTARTED", "the state held a NaN, an infinity or an entry outside "
              "its range: the estimates restarted from init this sample, and the command "
              "moves from the last one at no more than safe_ramp_ma_per_s",
              reaction="count it; more than one is a hardware fault or another task writing "
                       "the instance: raise a trouble code"),
)
#: the first bit of out.status a law may use for its own
LAW_STATUS_BIT = 8

#: the share of the estimator's correction the valve bank leaves out when it judges the base
#: model not in use (docs/tuning.md §2); :data:`OTHERS_NOMINAL` is the default of the
#: architectures that judge it by its identified model alone (docs/hydraulics.md measures
#: both, per architecture)
BANK_NOMINAL_OTHERS = 0.75
OTHERS_NOMINAL: Mapping[str, float] = MappingProxyType({"bank_nominal_others": 1.0})

#: used by init only: init projects them into their bounds, so step need not check them
INIT_ONLY = ("cov_init",)
#: read by the C contract around the step (guard_fields has them), not by the step function
CONTRACT_ONLY = ("calib_hold_s", "safe_ramp_ma_per_s", "restart_s")

#: the valve bank's base models when no model file says otherwise: the thesis's two
DEFAULT_BASES = (SINGLE_MODEL, THREE_REGION_MODEL)

#: what every robust controller reports (entries after ``u`` and ``status``)
OUTPUTS = (
    Signal("pole_offset", "-", "estimated pole offset after this sample"),
    Signal("gain_factor", "-", "estimated gain factor after this sample"),
    Signal("bias_bar", "bar", "output bias after this sample"),
    Signal("p_used", "bar", "pressure estimate the law started from (the measurement at "
           "meas_gain 1, the prediction for a rejected one)"),
    Signal("hypothesis", "-", "bank hypothesis in use"),
    Signal("pred_error", "bar", "one-step prediction error of the hypothesis in use"),
)
OUTPUTS_FROM_STATE = (("pole_offset", "pole_offset"), ("gain_factor", "gain_factor"),
                      ("bias_bar", "bias_bar"), ("p_used", "p_prev"),
                      ("hypothesis", "hypothesis"))

#: time constants of the solenoid current lag the bank tells apart (docs/requirements.md §7 has
#: 0-5 ms); a hypothesis beyond it (8 ms) also stands for a delay and a lag together
LAG_TIME_CONSTANTS_S = (0.0, 4e-3, 8e-3)

HEAD = (
    Signal("pole_offset", "-", "estimated offset of every region's pole"),
    Signal("gain_factor", "-", "estimated factor on every region's gain"),
    Signal("p_prev", "bar", "pressure used at the previous sample"),
    Signal("bias_bar", "bar", "output bias per sample (the integral action)"),
    Signal("r_prev", "bar", "last reference used"),
    Signal("prev_valid", "-", "1 when the previous measurement was accepted"),
    Signal("hypothesis", "-", "index of the bank hypothesis in use (base, delay, lag)"),
)


def layout_for(bases: Sequence[HammersteinModel]) -> vb.Hypotheses:
    """The bank's layout for these base models: the envelope's delays on top of theirs.

    Base models with different delays of their own share the smallest.
    """
    own = min(b.delay_samples for b in bases)
    return vb.Hypotheses(len(bases), len(LAG_TIME_CONSTANTS_S),
                         tuple(own + d for d in vb.DELAYS))


def region_name(b: int, j: int, what: str) -> str:
    """Calibration name of one region parameter: ``m<base>_r<region>_<what>``."""
    return f"m{b}_r{j}_{what}"


def bank_fields(bases: Sequence[HammersteinModel], limits: Limits
                ) -> tuple[tuple[CalibField, ...], tuple[CrossCheck, ...]]:
    """The base models' regions, the lag poles and the bank's settings; their relations."""
    f = CalibField
    fields, checks = [], []
    for b, model in enumerate(bases):
        for j, reg in enumerate(model.regions):
            label = f"base {b} ({model.name}) region {j}"
            fields += [
                f(region_name(b, j, "u_dz_ma"), reg.u_dz_ma, 0.0, limits.u_max_ma, "mA",
                  f"{label}: dead zone", hi_open=True),
                f(region_name(b, j, "pole"), reg.pole, 0.0, 1.0, "-", f"{label}: pole",
                  lo_open=True, hi_open=True),
                f(region_name(b, j, "gain_bar_per_ma"), reg.gain_bar_per_ma, 0.0,
                  GAIN_MAX_BAR_PER_MA, "bar/mA", f"{label}: gain", lo_open=True),
            ]
            if j < len(model.regions) - 1:
                fields.append(f(region_name(b, j, "p_upper_bar"), reg.p_upper_bar, 0.0,
                                limits.p_max_bar, "bar", f"{label}: upper pressure bound",
                                lo_open=True))
                if j > 0:
                    checks.append(CrossCheck(region_name(b, j - 1, "p_upper_bar"),
                                             region_name(b, j, "p_upper_bar")))
    own_lag_s = min(b.lag_s for b in bases)
    for li, extra in enumerate(LAG_TIME_CONSTANTS_S):
        # a lag of the model file's own adds to the envelope's (time constants add, to
        # first order, when two lags follow each other)
        tau = own_lag_s + extra
        pole = math.exp(-limits.ts_s / tau) if tau > 0 else 0.0
        fields.append(f(f"lag_pole_{li + 1}", pole, 0.0, 1.0, "-",
                        f"current-lag hypothesis {li + 1}: pole exp(-Ts/tau), tau = "
                        f"{tau * 1e3:g} ms by default (0: no lag)", hi_open=True))
    fields += [
        f("blend_width_bar", 2.0, 0.0, limits.p_max_bar, "bar",
          "the model's regions blend linearly over this width around each boundary",
          lo_open=True),
        f("select_memory", 0.9, 0.0, 1.0, "-",
          "forgetting factor of the hypotheses' squared errors", hi_open=True),
        f("bank_nominal_others", BANK_NOMINAL_OTHERS, 0.0, 1.0, "-", "share of the "
          "estimator's correction the bank leaves out when it judges another base than the "
          "one in use"),
        f("switch_ratio", 0.3, 0.0, 1.0, "-", "another hypothesis takes over when its "
          "error is below this fraction of the one in use", lo_open=True),
        f("meas_gain", 1.0, 0.0, 1.0, "-", "pressure estimate: share of each one-step "
          "error taken into the predicted pressure (1: the measurement itself)", lo_open=True),
        f("bias_gain", 0.04, 0.0, 1.0, "-", "output bias: share of each one-step error "
          "it takes up (the integral action)"),
    ]
    return tuple(fields), tuple(checks)


def estimator_fields(option: EstimatorOption, limits: Limits) -> tuple[CalibField, ...]:
    """The estimator's own fields, its dead band and the box of its correction."""
    f = CalibField
    return (
        *option.fields,
        f("est_deadband_bar", 0.1, 0.0, limits.p_max_bar, "bar",
          "no learning below this prediction error"),
        f("pole_offset_max", 0.03, 0.0, 0.5, "-", "projection: largest pole offset (+-)"),
        f("gain_factor_min", 0.5, 0.0, 1.0, "-", "projection: smallest gain factor",
          lo_open=True),
        f("gain_factor_max", 2.0, 1.0, 10.0, "-", "projection: largest gain factor"),
    )


def guard_fields(limits: Limits) -> tuple[CalibField, ...]:
    """Clutch-open threshold, the plausible measurement range, the calibration's safe reaction.

    The last two are read by the C contract around the step (a calibration that stays
    invalid, a restarted state), not by the step function.
    """
    p_max = limits.p_max_bar
    f = CalibField
    return (
        f("r_open_bar", 0.0, 0.0, 0.1 * p_max, "bar",
          "clutch open at or below this reference: valve closed (0 mA)"),
        f("p_meas_min_bar", -0.05 * p_max, -p_max, 0.0, "bar", "plausible measurement: lowest"),
        f("p_meas_max_bar", 1.1 * p_max, 0.5 * p_max, 2.0 * p_max, "bar",
          "plausible measurement: highest"),
        f("calib_hold_s", 0.1, 0.0, 10.0, "s", "an invalid calibration is bridged with the "
          "last valid one this long before the safe reaction starts"),
        f("safe_ramp_ma_per_s", 2.0 * limits.u_max_ma, 0.0, 1e3 * limits.u_max_ma, "mA/s",
          "the safe reaction's ramp of the current to 0 mA, and the fastest the command "
          "moves after it or after a restart of the state", lo_open=True),
        f("restart_s", 0.2, 0.0, 10.0, "s", "after a restart of the state the command moves "
          "at no more than safe_ramp_ma_per_s for at least this long"),
    )


def calibration_table(limits: Limits, option: EstimatorOption,
                      bases: Sequence[HammersteinModel], law: tuple[CalibField, ...],
                      defaults: Mapping[str, float] | None = None
                      ) -> tuple[tuple[CalibField, ...], tuple[CrossCheck, ...]]:
    """A robust controller's calibration fields and the relations between them.

    Parameters
    ----------
    limits : Limits
        The valve's limits (the ranges of the bank's and the guards' fields).
    option : EstimatorOption
        The estimator, with its own fields and relations.
    bases : sequence of HammersteinModel
        The valve bank's base models (their regions' fields).
    law : tuple of CalibField
        The law's fields, with their own defaults.
    defaults : mapping of str to float, optional
        A default per front-end field: an architecture's own tuning of a field every front
        end has (the law's fields are not among them).

    Returns
    -------
    fields : tuple of CalibField
        The estimator's fields, the bank's, the ``law``'s and the guards', in that order.
    checks : tuple of CrossCheck
        The relations between them.

    Raises
    ------
    K2GenError
        When a name of ``defaults`` is no front-end field, its value is outside the field's
        range, or the defaults break a relation between the fields.

    """
    bank, checks = bank_fields(bases, limits)
    front = (*estimator_fields(option, limits), *bank)
    guards = guard_fields(limits)
    defaults = defaults or {}
    unknown = sorted(set(defaults) - {f.name for f in (*front, *guards)})
    if unknown:
        raise K2GenError(unknown[0], "a field of the front end (a law's field has its own "
                         "default)", defaults[unknown[0]])
    replaced = [_with_default(f, defaults.get(f.name)) for f in (*front, *guards)]
    front_out, guards_out = replaced[:len(front)], replaced[len(front):]
    fields = (*front_out, *law, *guards_out)
    relations = (CrossCheck("gain_factor_min", "gain_factor_max"), *checks,
                 *option.cross_checks)
    values = {f.name: f.default for f in fields}
    for check in relations:
        if not check.holds(values):
            raise K2GenError(check.upper, f"{check.describe()} by default",
                             values[check.upper])
    return fields, relations


def _with_default(f: CalibField, value: float | None) -> CalibField:
    """``f`` with ``value`` as its default (``f`` itself for None)."""
    if value is None:
        return f
    if not f.contains(value):
        raise K2GenError(f.name, f.allowed(), value)
    return replace(f, default=float(value))


def state_signals(layout: vb.Hypotheses, option: EstimatorOption,
                  bases: Sequence[HammersteinModel]) -> tuple[Signal, ...]:
    """Every state entry, in order."""
    past = tuple(Signal(f"u_past_{j + 1}", "mA", f"current sent {j + 1} samples ago")
                 for j in range(layout.n_past))
    currents = tuple(Signal(f"i_d{d}_l{li + 1}", "mA", f"acting current, delay {d}, lag "
                            f"hypothesis {li + 1}")
                     for d in layout.delays for li in range(layout.n_lags))
    errors = []
    for h in range(layout.n):
        b, d, li = layout.split(h)
        delay = layout.delays[d]
        errors.append(Signal(f"j_m{b}_d{delay}_l{li + 1}", "bar^2",
                             f"filtered squared error: base {bases[b].name}, delay "
                             f"{delay}, lag hypothesis {li + 1}"))
    return (*bounded_head(layout), *option.state, *past, *currents, *errors)


def bounded_head(layout: vb.Hypotheses) -> tuple[Signal, ...]:
    """:data:`HEAD` with the ranges its entries hold: a state outside them is restarted.

    The hypothesis indexes the bank, the validity flag is 0 or 1, the gain factor is
    positive; the other entries need only be finite.
    """
    ranges = {"hypothesis": (0.0, float(layout.n - 1)), "prev_valid": (0.0, 1.0),
              "gain_factor": (0.0, math.inf)}
    return tuple(replace(s, lo=ranges[s.name][0], hi=ranges[s.name][1]) if s.name in ranges
                 else s for s in HEAD)
