"""What every robust controller does before its law: guards, the valve bank, the estimator.

Per sample, in this order:

1. the input guards of the C contract (plausible measurement, clamped reference);
2. the valve bank (:mod:`k2gen.symbolic.valve_bank`): which base model, transport delay and
   current lag explain the last samples; a rejected measurement is replaced by the
   prediction of the hypothesis in use;
3. the estimator (one of the thesis's four, :mod:`k2gen.controllers.estimator_options`) on
   the one-step error of that hypothesis, regressed on the current that actually acted. It
   estimates a correction shared by every base and region: an offset of the pole and a
   factor on the gain, projected into a box around the identified models (the drift of
   oil temperature and supply pressure, SPEC.md section 7, is +-30 %);
4. an output bias (``bias += bias_gain * error``): the integral action of the laws. It
   removes the steady-state error whatever is left of the model mismatch, without the
   wind-up of an integral of the tracking error during the rise;
5. the prediction through the delay of the hypothesis in use.

The law then acts on the predicted pressure and the acting current.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca

from k2gen.actuator.model import (
    SINGLE_MODEL,
    THREE_REGION_MODEL,
    HammersteinModel,
    Limits,
)
from k2gen.controllers.estimator_options import EstimatorOption
from k2gen.controllers.spec import CalibField, CrossCheck, Signal, StatusBit
from k2gen.symbolic import valve_bank as vb
from k2gen.symbolic.estimators import Covariance, regression
from k2gen.symbolic.guards import guarded_reference, measurement_ok
from k2gen.symbolic.logic import both, clamp, select

STATUS_BITS = (
    StatusBit(0, "MEAS_REJECTED", "p_meas was NaN, +-Inf or outside [p_meas_min_bar, "
              "p_meas_max_bar]: the model prediction was used and nothing was learned"),
    StatusBit(1, "REF_CLAMPED", "p_ref was outside [0, P_max] (clamped) or NaN (last "
              "reference kept)"),
    StatusBit(2, "CALIB_INVALID", "a calibration field the step uses is outside its range or "
              "a relation is broken: u = 0 mA, estimates and integral frozen"),
)

#: used by init only: init projects them into their bounds, so step need not check them
INIT_ONLY = ("cov_init",)

#: the valve bank's base models when no model file says otherwise: the thesis's two
DEFAULT_BASES = (SINGLE_MODEL, THREE_REGION_MODEL)

#: what every robust controller reports (entries after ``u`` and ``status``)
OUTPUTS = (
    Signal("pole_offset", "-", "estimated pole offset after this sample"),
    Signal("gain_factor", "-", "estimated gain factor after this sample"),
    Signal("bias_bar", "bar", "output bias after this sample"),
    Signal("p_used", "bar", "pressure the bank used (measurement or prediction)"),
    Signal("hypothesis", "-", "bank hypothesis in use"),
    Signal("pred_error", "bar", "one-step prediction error of the hypothesis in use"),
)
OUTPUTS_FROM_STATE = (("pole_offset", "pole_offset"), ("gain_factor", "gain_factor"),
                      ("bias_bar", "bias_bar"), ("p_used", "p_prev"),
                      ("hypothesis", "hypothesis"))

#: time constants of the solenoid current lag the bank tells apart: SPEC.md section 7 has
#: 0-5 ms; a hypothesis beyond it (8 ms) also stands for a delay and a lag together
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
                f(region_name(b, j, "gain_bar_per_ma"), reg.gain_bar_per_ma, 0.0, 1.0,
                  "bar/mA", f"{label}: gain", lo_open=True),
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
        f("switch_ratio", 0.3, 0.0, 1.0, "-", "another hypothesis takes over when its "
          "error is below this fraction of the one in use", lo_open=True),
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
    """Clutch-open threshold and the plausible measurement range."""
    p_max = limits.p_max_bar
    f = CalibField
    return (
        f("r_open_bar", 0.0, 0.0, 0.1 * p_max, "bar",
          "clutch open at or below this reference: valve closed (0 mA)"),
        f("p_meas_min_bar", -0.05 * p_max, -p_max, 0.0, "bar", "plausible measurement: lowest"),
        f("p_meas_max_bar", 1.1 * p_max, 0.5 * p_max, 2.0 * p_max, "bar",
          "plausible measurement: highest"),
    )


def status_word(meas_ok: ca.SX, ref_ok: ca.SX, calib_ok: ca.SX,
                solver_ok: ca.SX | None = None) -> ca.SX:
    """Bit i set when check i failed (1 meas, 2 ref, 4 calib, 8 solver), each a 0/1 value."""
    if solver_ok is None:
        return 7.0 - meas_ok - 2.0 * ref_ok - 4.0 * calib_ok
    return 15.0 - meas_ok - 2.0 * ref_ok - 4.0 * calib_ok - 8.0 * solver_ok


def calibration_table(limits: Limits, option: EstimatorOption,
                      bases: Sequence[HammersteinModel], law: tuple[CalibField, ...]
                      ) -> tuple[tuple[CalibField, ...], tuple[CrossCheck, ...]]:
    """A robust controller's calibration fields and the relations between them.

    The estimator's fields, the bank's, the ``law``'s and the guards', in that order.
    """
    bank, checks = bank_fields(bases, limits)
    return ((*estimator_fields(option, limits), *bank, *law, *guard_fields(limits)),
            (CrossCheck("gain_factor_min", "gain_factor_max"), *checks, *option.cross_checks))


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
    return (*HEAD, *option.state, *past, *currents, *errors)


@dataclass(frozen=True)
class FrontEnd:
    """What the law gets, and the state entries the front end has updated."""

    meas_ok: ca.SX
    ref_ok: ca.SX
    r_bar: ca.SX
    model: vb.Model          # with this sample's correction and bias
    pred: vb.Prediction
    lag_pole: ca.SX
    error_bar: ca.SX
    head: list[ca.SX]        # HEAD entries after the sample
    estimator: list[ca.SX]   # covariance entries after the sample
    bank: vb.BankState


def _regions(c: dict[str, ca.SX], bases: Sequence[HammersteinModel]
             ) -> tuple[tuple[vb.Region, ...], ...]:
    out = []
    for b, model in enumerate(bases):
        n = len(model.regions)
        out.append(tuple(vb.Region(c[region_name(b, j, "u_dz_ma")], c[region_name(b, j, "pole")],
                                   c[region_name(b, j, "gain_bar_per_ma")],
                                   c[region_name(b, j, "p_upper_bar")] if j < n - 1 else None)
                         for j in range(n)))
    return tuple(out)


def split_state(xs: list[ca.SX], layout: vb.Hypotheses, option: EstimatorOption
                ) -> tuple[list[ca.SX], list[ca.SX], vb.BankState]:
    """HEAD entries, covariance entries and the bank's state."""
    k = len(HEAD)
    head, xs = xs[:k], xs[k:]
    n_cov = len(option.state)
    cov, xs = xs[:n_cov], xs[n_cov:]
    past, xs = xs[:layout.n_past], xs[layout.n_past:]
    currents, xs = xs[:layout.n_currents], xs[layout.n_currents:]
    return head, cov, vb.BankState(past, currents, xs[:layout.n], head[6])


def front_end(xs: list[ca.SX], c: dict[str, ca.SX], p_meas: ca.SX, p_ref: ca.SX,
              calib_ok: ca.SX, limits: Limits, option: EstimatorOption,
              bases: Sequence[HammersteinModel]) -> FrontEnd:
    """Guards, bank, estimator, bias and prediction for one sample."""
    layout = layout_for(bases)
    head, cov_entries, bank = split_state(xs, layout, option)
    offset, factor, p_prev, bias, r_prev, prev_valid, _ = head
    meas_ok = measurement_ok(p_meas, c["p_meas_min_bar"], c["p_meas_max_bar"])
    r, ref_ok = guarded_reference(p_ref, r_prev, limits.p_max_bar)
    lag_poles = [c[f"lag_pole_{li + 1}"] for li in range(layout.n_lags)]
    model = vb.Model(_regions(c, bases), 1.0 / c["blend_width_bar"], lag_poles, offset,
                     factor, bias)
    sel = vb.update(layout, bank, model, p_meas, meas_ok, p_prev, prev_valid,
                    c["select_memory"], c["switch_ratio"])
    # an invalid calibration learns nothing (the valve is closed, the state frozen)
    learning = both(sel.valid, calib_ok)
    offset_new, factor_new, cov_new = _estimate(option, sel, cov_entries, c, learning,
                                                (offset, factor, p_prev, bias), limits)
    bias_new = select(learning, bias + c["bias_gain"] * sel.error_bar, bias)
    model_new = vb.Model(model.bases, model.inv_blend, lag_poles, offset_new, factor_new,
                         bias_new)
    pred = vb.predict(layout, sel, model_new, sel.p_used)
    new_head = [offset_new, factor_new, sel.p_used, bias_new, r, meas_ok, sel.state.selected]
    # reported only where it means something: this and the previous pressure measured
    reported_error = sel.valid * sel.error_bar
    return FrontEnd(meas_ok, ref_ok, r, model_new, pred, sel.lag_pole, reported_error,
                    new_head, cov_new, sel.state)


def _estimate(option: EstimatorOption, sel: vb.Selection, cov_entries: list[ca.SX],
              c: dict[str, ca.SX], learning: ca.SX, old: tuple[ca.SX, ...], limits: Limits
              ) -> tuple[ca.SX, ca.SX, list[ca.SX]]:
    """The estimator's correction of the model, and its covariance, after this sample.

    The regression is the hypothesis in use: ``p - bias = pole p_prev + gain w_acting``,
    with ``w_acting`` the current that acted above the dead zone.
    """
    offset, factor, p_prev, bias = old
    loc = sel.used_prev
    w_acting = ca.fmax(sel.used_acting_ma - loc.u_dz, 0.0)
    reg = regression(loc.pole, loc.gain, p_prev, w_acting, sel.p_used - bias, limits)
    cov = Covariance(*cov_entries) if option.has_covariance else None
    d_pole, d_gain_n, cov_upd = option.update(reg, cov, c)
    learn = both(learning, ca.fabs(sel.error_bar) > c["est_deadband_bar"])
    limit = c["pole_offset_max"]
    offset_new = clamp(offset + d_pole, -limit, limit)
    # the gain correction is relative: the same factor for every region and base
    d_gain = d_gain_n * (limits.p_max_bar / limits.u_max_ma)
    factor_new = clamp(factor * (1.0 + d_gain / loc.gain), c["gain_factor_min"],
                       c["gain_factor_max"])
    return (select(learn, offset_new, offset), select(learn, factor_new, factor),
            option.next_state(cov_upd, cov_entries, learn, c))


def initial_state(layout: vb.Hypotheses, option: EstimatorOption, c: dict[str, ca.SX]
                  ) -> ca.SX:
    """No correction, no bias, the most cautious hypothesis, everything at rest."""
    head = [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, float(layout.n - 1)]
    zeros = [0.0] * (layout.n_past + layout.n_currents + layout.n)
    return ca.vertcat(*head, *option.initial_state(c), *zeros)


def next_state(fe: FrontEnd, u_ma: ca.SX) -> list[ca.SX]:
    """The front end's state after the sample, with ``u_ma`` sent.

    With an invalid calibration nothing was learned (correction, bias and covariance kept);
    pressure, reference, validity and the bank keep tracking the inputs.
    """
    return _with_delay_line(carried_state(fe), fe.bank.u_past, u_ma,
                            len(fe.head) + len(fe.estimator))


def _with_delay_line(carried: list[ca.SX], u_past: list[ca.SX], u_ma: ca.SX,
                     n_head: int) -> list[ca.SX]:
    """The state in its order, with ``u_ma`` sent.

    The ``n_head`` head and estimator entries, the delay line, the bank's currents and errors.
    """
    return [*carried[:n_head], *vb.shifted(u_past, u_ma), *carried[n_head:]]


def carried_state(fe: FrontEnd) -> list[ca.SX]:
    """The state after the sample except the delay line, which a staged law's finish adds.

    What prepare hands to finish, which sends the current (:func:`state_after`).
    """
    return [*fe.head, *fe.estimator, *fe.bank.currents, *fe.bank.errors]


def past_currents(xs: list[ca.SX], layout: vb.Hypotheses, option: EstimatorOption
                  ) -> list[ca.SX]:
    """The delay line in the state ``xs``: the currents sent 1, 2, ... samples ago."""
    n_head = len(HEAD) + len(option.state)
    return xs[n_head:n_head + layout.n_past]


def state_after(xs: list[ca.SX], carried: list[ca.SX], u_ma: ca.SX, layout: vb.Hypotheses,
                option: EstimatorOption) -> list[ca.SX]:
    """The front end's state after the sample from :func:`carried_state`, ``u_ma`` sent."""
    return _with_delay_line(carried, past_currents(xs, layout, option), u_ma,
                            len(HEAD) + len(option.state))
