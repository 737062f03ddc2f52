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
   oil temperature and supply pressure, docs/requirements.md §7, is +-30 %);
4. an output bias (``bias += bias_gain * error``): the integral action of the laws. It
   removes the steady-state error whatever is left of the model mismatch, without the
   wind-up of an integral of the tracking error during the rise;
5. the prediction through the delay of the hypothesis in use.

The law then acts on the predicted pressure and the acting current.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi as ca

from k2gen.actuator.model import SINGLE_MODEL, HammersteinModel, Limits
from k2gen.controllers.estimator_options import ESTIMATORS, EstimatorOption
from k2gen.controllers.front_end_fields import (
    CONTRACT_ONLY,
    DEFAULT_BASES,
    HEAD,
    INIT_ONLY,
    LAW_STATUS_BIT,
    OUTPUTS,
    OUTPUTS_FROM_STATE,
    STATUS_BITS,
    calibration_table,
    layout_for,
    region_name,
    state_signals,
)
from k2gen.controllers.spec import CalibField, CrossCheck, Hypothesis, Signal
from k2gen.errors import K2GenError
from k2gen.symbolic import valve_bank as vb
from k2gen.symbolic.estimators import Covariance, regression
from k2gen.symbolic.guards import guarded_reference, measurement_ok
from k2gen.symbolic.logic import both, clamp, select

#: the carry a staged step's prepare hands to finish starts with the validity of
#: measurement and reference, the reference and the reported error (:meth:`FrontEnd.carry_head`)
CARRY_HEAD = 4


@dataclass(frozen=True)
class FrontEndResult:
    """One sample of the front end: what the law gets, and the state entries it has updated."""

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

    @property
    def p_used_bar(self) -> ca.SX:
        """The pressure estimate of this sample (the measurement at ``meas_gain`` 1)."""
        return self.head[2]


@dataclass(frozen=True)
class FrontEnd:
    """The front end of every robust controller, for given limits, estimator and base models.

    It knows its calibration fields and relations (the law's fields go between the bank's
    and the guards'), its state entries, its outputs and status bits, its initial state,
    and evaluates one sample symbolically (:meth:`evaluate`).
    """

    limits: Limits
    option: EstimatorOption
    bases: tuple[HammersteinModel, ...]
    #: (field, default) of front-end fields an architecture tunes its own way
    defaults: tuple[tuple[str, float], ...] = ()

    status_bits = STATUS_BITS
    outputs = OUTPUTS
    outputs_from_state = OUTPUTS_FROM_STATE
    init_only = INIT_ONLY
    contract_only = CONTRACT_ONLY

    @classmethod
    def create(cls, limits: Limits | None = None, estimator: str = "ng",
               bases: Sequence[HammersteinModel] | None = None,
               defaults: Mapping[str, float] | None = None) -> FrontEnd:
        """The front end with ``estimator`` (``ng``, ``ug``, ``kf``, ``ff``).

        ``limits`` default to the single model's, ``bases`` to the thesis's two models;
        ``defaults`` sets the default of front-end fields by name (an architecture's own
        tuning, e.g. ``{"bank_nominal_others": 1.0}``).

        Raises
        ------
        K2GenError
            For an unknown estimator; for a name of ``defaults`` that is no front-end
            field, a value outside its range, or defaults that break a relation between
            the fields.

        """
        if estimator not in ESTIMATORS:
            raise K2GenError("estimator", f"one of {sorted(ESTIMATORS)}", estimator)
        out = cls(limits or SINGLE_MODEL.limits, ESTIMATORS[estimator],
                  tuple(bases or DEFAULT_BASES), tuple(sorted((defaults or {}).items())))
        out.calibration(())  # a name or value of ``defaults`` that does not fit raises here
        return out

    @property
    def hypotheses(self) -> tuple[Hypothesis, ...]:
        """The bank's hypotheses by index: base model, delay and current lag."""
        out = []
        for h in range(self.layout.n):
            b, d, li = self.layout.split(h)
            out.append(Hypothesis(self.bases[b].name, self.layout.delays[d],
                                  f"lag_pole_{li + 1}"))
        return tuple(out)

    @property
    def layout(self) -> vb.Hypotheses:
        """The valve bank's hypotheses."""
        return layout_for(self.bases)

    @property
    def state(self) -> tuple[Signal, ...]:
        """The front end's state entries, in order (a law's own follow them)."""
        return state_signals(self.layout, self.option, self.bases)

    def calibration(self, law: tuple[CalibField, ...]
                    ) -> tuple[tuple[CalibField, ...], tuple[CrossCheck, ...]]:
        """The calibration fields with the ``law``'s, and the relations between them."""
        return calibration_table(self.limits, self.option, self.bases, law,
                                 dict(self.defaults))

    def evaluate(self, xs: list[ca.SX], c: dict[str, ca.SX], p_meas: ca.SX, p_ref: ca.SX,
                 calib_ok: ca.SX) -> FrontEndResult:
        """Guards, bank, estimator, bias and prediction for one sample.

        ``xs`` are the front end's state entries (:attr:`state`), ``c`` the calibration.
        """
        layout, option, limits = self.layout, self.option, self.limits
        head, cov_entries, bank = _split_state(xs, layout, option)
        offset, factor, p_prev, bias, r_prev, prev_valid, _ = head
        meas_ok = measurement_ok(p_meas, c["p_meas_min_bar"], c["p_meas_max_bar"])
        r, ref_ok = guarded_reference(p_ref, r_prev, limits.p_max_bar)
        lag_poles = [c[f"lag_pole_{li + 1}"] for li in range(layout.n_lags)]
        model = vb.Model(_regions(c, self.bases), 1.0 / c["blend_width_bar"], lag_poles,
                         offset, factor, bias)
        sel = vb.update(layout, bank, model, p_meas, meas_ok, p_prev, prev_valid,
                        c["select_memory"], c["switch_ratio"], c["meas_gain"],
                        c["bank_nominal_others"])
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
        return FrontEndResult(meas_ok, ref_ok, r, model_new, pred, sel.lag_pole,
                              reported_error, new_head, cov_new, sel.state)

    def initial_state(self, c: dict[str, ca.SX]) -> ca.SX:
        """No correction, no bias, the most cautious hypothesis, everything at rest."""
        layout = self.layout
        head = [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, float(layout.n - 1)]
        zeros = [0.0] * (layout.n_past + layout.n_currents + layout.n)
        return ca.vertcat(*head, *self.option.initial_state(c), *zeros)

    @staticmethod
    def gate(u_ma: ca.SX, r_bar: ca.SX, c: dict[str, ca.SX], calib_ok: ca.SX) -> ca.SX:
        """The current sent: the law's ``u_ma``, or 0 mA for an open clutch or no calibration.

        A reference at or below ``r_open_bar`` means "clutch open"; ``calib_ok`` is 0 only
        while no valid calibration has been seen since init (the C contract goes on with the
        last valid one otherwise), and closes the valve too.
        """
        return ca.if_else(both(calib_ok, c["r_open_bar"] < r_bar), u_ma, 0.0)

    @staticmethod
    def status(meas_ok: ca.SX, ref_ok: ca.SX, calib_ok: ca.SX,
               solver_ok: ca.SX | None = None) -> ca.SX:
        """Bit i set when check i failed (1 meas, 2 ref, 4 calib, 256 solver), each 0/1.

        The solver's bit is the first of a law's own (``LAW_STATUS_BIT``, bit 8).
        """
        solver_bit = float(1 << LAW_STATUS_BIT)
        if solver_ok is None:
            return 7.0 - meas_ok - 2.0 * ref_ok - 4.0 * calib_ok
        return (7.0 + solver_bit - meas_ok - 2.0 * ref_ok - 4.0 * calib_ok
                - solver_bit * solver_ok)

    def next_state(self, fe: FrontEndResult, u_ma: ca.SX) -> list[ca.SX]:
        """The front end's state after the sample, with ``u_ma`` sent.

        With an invalid calibration nothing was learned (correction, bias and covariance
        kept, except that a change of the bank's base restarts the correction);
        pressure, reference, validity and the bank keep tracking the inputs.
        """
        return _with_delay_line(self.carried_state(fe), fe.bank.u_past, u_ma,
                                len(fe.head) + len(fe.estimator))

    @staticmethod
    def carry_head(fe: FrontEndResult) -> list[ca.SX]:
        """What a staged step's finish needs of the sample (``CARRY_HEAD`` entries)."""
        return [fe.meas_ok, fe.ref_ok, fe.r_bar, fe.error_bar]

    @staticmethod
    def carried_state(fe: FrontEndResult) -> list[ca.SX]:
        """The state after the sample except the delay line, which finish adds.

        What prepare hands to finish, which sends the current (:meth:`state_after`).
        """
        return [*fe.head, *fe.estimator, *fe.bank.currents, *fe.bank.errors]

    def past_currents(self, xs: list[ca.SX]) -> list[ca.SX]:
        """The delay line in the state ``xs``: the currents sent 1, 2, ... samples ago."""
        n_head = len(HEAD) + len(self.option.state)
        return xs[n_head:n_head + self.layout.n_past]

    def state_after(self, xs: list[ca.SX], carried: list[ca.SX], u_ma: ca.SX) -> list[ca.SX]:
        """The state after the sample from :meth:`carried_state`, ``u_ma`` sent."""
        return _with_delay_line(carried, self.past_currents(xs), u_ma,
                                len(HEAD) + len(self.option.state))


def _split_state(xs: list[ca.SX], layout: vb.Hypotheses, option: EstimatorOption
                 ) -> tuple[list[ca.SX], list[ca.SX], vb.BankState]:
    """HEAD entries, covariance entries and the bank's state."""
    k = len(HEAD)
    head, xs = xs[:k], xs[k:]
    n_cov = len(option.state)
    cov, xs = xs[:n_cov], xs[n_cov:]
    past, xs = xs[:layout.n_past], xs[layout.n_past:]
    currents, xs = xs[:layout.n_currents], xs[layout.n_currents:]
    return head, cov, vb.BankState(past, currents, xs[:layout.n], head[6])


def _with_delay_line(carried: list[ca.SX], u_past: list[ca.SX], u_ma: ca.SX,
                     n_head: int) -> list[ca.SX]:
    """The state in its order, with ``u_ma`` sent.

    The ``n_head`` head and estimator entries, the delay line, the bank's currents and errors.
    """
    return [*carried[:n_head], *vb.shifted(u_past, u_ma), *carried[n_head:]]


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
    reg = regression(loc.pole, loc.gain, p_prev, w_acting, sel.p_observed - bias, limits)
    cov = Covariance(*cov_entries) if option.has_covariance else None
    d_pole, d_gain_n, cov_upd = option.update(reg, cov, c)
    learn = both(learning, ca.fabs(sel.error_bar) > c["est_deadband_bar"])
    limit = c["pole_offset_max"]
    offset_new = clamp(offset + d_pole, -limit, limit)
    # the gain correction is relative: the same factor for every region and base
    d_gain = d_gain_n * (limits.p_max_bar / limits.u_max_ma)
    factor_new = clamp(factor * (1.0 + d_gain / loc.gain), c["gain_factor_min"],
                       c["gain_factor_max"])
    offset_new = select(learn, offset_new, offset)
    factor_new = select(learn, factor_new, factor)
    # a correction learnt on another base means nothing on this one: the base now in use
    # starts from its identified model, as the bank judged it
    return (select(sel.base_changed, 0.0, offset_new),
            select(sel.base_changed, 1.0, factor_new),
            option.next_state(cov_upd, cov_entries, learn, c))
