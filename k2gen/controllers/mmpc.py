"""k2_mmpc: the thesis's multi-MPC (chapter 3) behind the valve bank, one fixed-step C step.

The thesis's bank is 11 MPC controllers, each on one fixed region model of the three-region
valve, handed over by a switch on the pressure and the reference. On the actuator envelope
of docs/requirements.md §7 fixed models do not hold: the bank met the requirements on 26 %
of the campaign's runs (``docs/robustness.md``), overshooting wherever the valve was the single
model, had a delay, a lag or a drifted gain. Here every controller predicts with the model
that the front end of k2_ampc finds each sample (:mod:`k2gen.controllers.front_end`: the
valve bank's base model, delay and current lag, the estimator's correction, the output bias,
the prediction through the delay). The model being shared, a hand-over is bumpless by
construction; what the thesis's switch (:mod:`k2gen.controllers.mmpc_table`, with its
hysteresis) still schedules is each controller's slew bound, the thesis's own difference
between its controllers (their ``dw_min``); the weights and the reference trajectory are
k2_cmpc's, shared. Controller 11 is the release (the valve closed at or below
``r_open_bar``). The active controller's QP is k2_cmpc's
(:func:`k2gen.controllers.qp_stage.sample_qp`), solved exactly by the same dual
active-set steps (at most a fixed number, QP_INCOMPLETE when they run out). In C the step
is ``prepare`` (front end, switch, QP), ``iterate`` and ``finish``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca

from k2gen.actuator.model import THREE_REGION_MODEL, HammersteinModel
from k2gen.controllers import mmpc_table as table
from k2gen.controllers import qp_stage
from k2gen.controllers.assemble import assemble
from k2gen.controllers.front_end import FrontEnd, FrontEndResult
from k2gen.controllers.law import LawResult, Prepared
from k2gen.controllers.spec import CalibField, ControllerSpec, Signal, StatusBit
from k2gen.symbolic import valve_bank as vb
from k2gen.symbolic.logic import negate, select

#: the controllers with a QP (11 is the release)
QP_NUMBERS = tuple(range(1, 11))
RELEASE = 11
#: what each controller schedules, with k2_cmpc's field of the same meaning: one field, so
#: that the ten controllers' fields (read, range-checked and picked every sample) keep the
#: step within 6.5 % of k2_cmpc's instructions: 3.9 % on x86 (docs/bench.md, asserted by
#: tests/ecu/test_c_contract.py), 5.1 % on the Cortex-M7 and 6.40 % on the M4F
#: (docs/ecu-report.md), the M4F 6 instructions within it
TUNED = ("dw_max_ma",)
#: k2_cmpc's law fields the ten controllers share: every one they do not tune each
SHARED = tuple(f.name for f in qp_stage.law_fields() if f.name not in TUNED)
#: the longest time since a switch the output counts, s (then it stays there)
SINCE_SWITCH_MAX_S = 3600.0
HORIZONS = qp_stage.DEFAULT_HORIZONS
#: ``pick(value_of)``: ``value_of(k)`` of the active QP controller ``k`` (see :func:`switch`)
Pick = Callable[[Callable[[int], ca.SX]], ca.SX]

SUMMARY = (
    "The thesis's multi-MPC (ch. 3, docs/requirements.md §5.2) behind the valve bank of "
    "k2_ampc: the bank "
    "picks the base model, delay and current lag that predict the last samples best, the "
    "normalized-gradient estimate corrects its pole and gain and an output bias gives the "
    "integral action. On top runs the thesis's switch over one tuning, calibratable per "
    "controller: its pressure and reference thresholds (with hysteresis) pick one of 10 "
    "controllers on k2_cmpc's QP over Hp = {hp}, Hc = {hc}, each with its own slew bound "
    "(k2_cmpc's by default), the weights and the reference trajectory shared, solved exactly "
    "by at most {n} dual active-set steps; controller 11 releases the clutch. The model is "
    "shared, so a hand-over is bumpless. docs/mmpc.md has the thesis's bank beside it."
)


def controller_fields() -> tuple[CalibField, ...]:
    """Each controller's slew bound, then the QP's shared settings and the switch's.

    Returns
    -------
    tuple of CalibField
        ``dw_max_ma_1`` .. ``dw_max_ma_10`` (mA per sample, k2_cmpc's range and default),
        k2_cmpc's fields of :data:`SHARED`, then the hysteresis ``p_hyst_bar`` and
        ``r_hyst_bar`` (bar).

    """
    law = {f.name: f for f in qp_stage.law_fields()}
    fields = []
    for k in QP_NUMBERS:
        for key in TUNED:
            base = law[key]
            fields.append(CalibField(f"{key}_{k}", base.default, base.lo, base.hi, base.unit,
                                     f"controller {k}: {base.doc}", lo_open=base.lo_open,
                                     hi_open=base.hi_open))
    return (
        *fields, *(law[key] for key in SHARED),
        CalibField("p_hyst_bar", table.P_HYSTERESIS_BAR, 0.0, 2.0, "bar",
                   "hysteresis of the switch's pressure thresholds"),
        CalibField("r_hyst_bar", table.R_HYSTERESIS_BAR, 0.0, 2.0, "bar",
                   "hysteresis of the switch's reference thresholds"),
    )


def switch_signals(valve: table.Valve) -> tuple[Signal, ...]:
    """The switch's state: its two latch counts, the active controller, its age."""
    n_p, n_r = len(valve.region_bounds_bar), len(valve.r_thresholds_bar)
    bounds = ", ".join(f"{t:g}" for t in valve.region_bounds_bar)
    refs = ", ".join(f"{t:g}" for t in valve.r_thresholds_bar)
    return (Signal("p_index", "-", f"switch: pressure thresholds latched above ({bounds} "
                   "bar): the model group", 0.0, float(n_p)),
            Signal("r_index", "-", f"switch: reference thresholds latched above ({refs} "
                   "bar)", 0.0, float(n_r)),
            Signal("active", "-", "active controller, 1..11", 1.0, float(RELEASE)),
            Signal("since_switch_s", "s", "time since the last switch", 0.0,
                   SINCE_SWITCH_MAX_S))


def latched_count(value: ca.SX, thresholds: tuple[float, ...], band: ca.SX,
                  previous: ca.SX) -> ca.SX:
    """How many of the increasing ``thresholds`` the hysteretic latches hold above.

    The count of :func:`k2gen.controllers.mmpc_table.latch` over the thresholds, with one
    number for all of them: a latch is surely set at ``value - band >= t`` and surely
    clear at ``value + band < t``, and a latch of a higher threshold is never set without
    the lower ones (it sets later and clears sooner), so the count is the previous one
    clamped between the sure ones.

    Parameters
    ----------
    value : SX
        The compared signal (bar), finite: the guarded pressure or reference (a NaN would
        clear every latch, where :func:`~k2gen.controllers.mmpc_table.latch` keeps them).
    thresholds : tuple of float
        Increasing thresholds, bar.
    band : SX
        The hysteresis, bar (>= 0, a calibration field).
    previous : SX
        The count of the last sample, 0 .. ``len(thresholds)``.

    Returns
    -------
    SX
        The new count, 0 .. ``len(thresholds)``.

    """
    below, above = value - band, value + band
    surely = sum((below >= t for t in thresholds), ca.SX(0))
    possibly = sum((above >= t for t in thresholds), ca.SX(0))
    return ca.fmax(surely, ca.fmin(possibly, previous))


def switch(counts: list[ca.SX], c: dict[str, ca.SX], p_bar: ca.SX, r_bar: ca.SX,
           valve: table.Valve) -> tuple[list[ca.SX], Pick, ca.SX]:
    """New latch counts, the pick of a per-controller value, the active controller's number.

    As :func:`k2gen.controllers.mmpc_table.select_controller`: the pressure latches pick
    the group, the reference latches the member; the release (11) when ``r`` is at or
    below ``r_open_bar``, when the group's controller still sets the QP (its move is not
    sent).

    Parameters
    ----------
    counts : list of SX
        The last sample's latch counts, pressure then reference (:func:`latched_count`).
    c : dict of SX
        The calibration: ``p_hyst_bar``, ``r_hyst_bar``, ``r_open_bar`` (bar).
    p_bar, r_bar : SX
        The pressure the front end uses and the reference, bar.
    valve : Valve
        The switch's thresholds.

    Returns
    -------
    counts : list of SX
        The new latch counts.
    pick : Pick
        ``pick(value_of)`` is ``value_of(k)`` of the QP controller ``k``: a chain of
        selections, each on one latch, since a latch is never set without the ones below.
    number : SX
        The active controller, 1 .. 11.

    """
    group = latched_count(p_bar, valve.region_bounds_bar, c["p_hyst_bar"], counts[0])
    r_count = latched_count(r_bar, valve.r_thresholds_bar, c["r_hyst_bar"], counts[1])
    p_max = valve.model.limits.p_max_bar
    # per group: whether the reference is latched above each of its own thresholds
    above = {model_k: [r_count > valve.r_thresholds_bar.index(t * p_max) for t in thresholds]
             for model_k, (thresholds, _) in table.GROUPS.items()}

    # the groups in order: group k is picked once the pressure count has reached it
    groups_passed = [group >= model_k for model_k in list(table.GROUPS)[1:]]

    def pick(value_of: Callable[[int], ca.SX]) -> ca.SX:
        return vb.by_thresholds(groups_passed, [
            vb.by_thresholds(above[model_k], [value_of(k) for k in members])
            for model_k, (_, members) in table.GROUPS.items()])

    number = select(r_bar <= c["r_open_bar"], float(RELEASE), pick(float))
    return [group, r_count], pick, number


def _picked(pick: Pick, c: dict[str, ca.SX]) -> dict[str, ca.SX]:
    """The active controller's slew bound under k2_cmpc's name, and the shared settings."""
    out = {key: pick(lambda k, key=key: c[f"{key}_{k}"]) for key in TUNED}
    return {**out, **{key: c[key] for key in SHARED}}


@dataclass(frozen=True)
class MultiMpcLaw:
    """The thesis's switch schedules the slew bound of k2_cmpc's QP; 11 is the release."""

    valve: table.Valve
    outputs: tuple[Signal, ...] = (
        Signal("active", "-", "number of the active controller, 1..11 (thesis numbering, "
               "11 the release)"),
        Signal("since_switch_s", "s", "time since the active controller last changed"))
    outputs_from_state: tuple[tuple[str, str], ...] = (("active", "active"),
                                                       ("since_switch_s", "since_switch_s"))
    real: str = "double"
    status_bits: tuple[StatusBit, ...] = qp_stage.STATUS_BITS
    n_iter: int = qp_stage.N_ITERATIONS
    summary: str = SUMMARY.format(hp=HORIZONS.hp, hc=HORIZONS.hc, n=qp_stage.N_ITERATIONS)

    @property
    def fields(self) -> tuple[CalibField, ...]:
        """Each controller's slew bound, the QP's shared settings, the switch's hysteresis."""
        return controller_fields()

    @property
    def state(self) -> tuple[Signal, ...]:
        """The switch's latch counts, the active controller and its age."""
        return switch_signals(self.valve)

    @property
    def n_counts(self) -> int:
        """Latch counts in the switch's state (pressure, reference)."""
        return len(self.state) - 2

    def initial_state(self, c: dict[str, ca.SX]) -> list:
        """Every latch low, the release active, no time since."""
        return [ca.DM.zeros(self.n_counts), float(RELEASE), 0.0]

    def prepare(self, fe: FrontEndResult, c: dict[str, ca.SX], x_law: list[ca.SX]
                ) -> Prepared:
        """The switch, then the active controller's QP and the solver's start."""
        counts, pick, number = switch(x_law[:self.n_counts], c, fe.p_used_bar, fe.r_bar,
                                      self.valve)
        tuned = _picked(pick, c)
        return qp_stage.solver_start(fe, tuned, HORIZONS, self.valve.model.limits, self.real,
                                     carry=(*counts, number))

    def iteration(self, name: str, prepared: Prepared, real: str) -> ca.Function:
        """One dual active-set step."""
        return qp_stage.iteration(name, prepared, real)

    def finish(self, carry: ca.SX, it: ca.SX, c: dict[str, ca.SX], calib_ok: ca.SX,
               x_law: list[ca.SX], u_hold_ma: ca.SX) -> LawResult:
        """The first move, the switch's state (frozen by an invalid calibration)."""
        n, k = HORIZONS.n, self.n_counts
        limits = self.valve.model.limits
        solver_ok, u, incomplete = qp_stage.applied_move(it, carry[:n + 2], u_hold_ma,
                                                         limits.u_max_ma, self.real)
        switched = ca.vertsplit(carry[n + 2:])
        kept = [select(calib_ok, new, old) for new, old in zip(switched, x_law[:k + 1],
                                                               strict=True)]
        active_old, since = x_law[k], x_law[k + 1]
        since_next = select(negate(kept[-1] == active_old), 0.0,
                            ca.fmin(since + limits.ts_s, SINCE_SWITCH_MAX_S))
        return LawResult(u, solver_ok, [*kept, since_next],
                         flags=qp_stage.INCOMPLETE_FLAG * incomplete)


def make_spec(prefix: str = "k2_mmpc", real: str = "double",
              model: HammersteinModel | None = None) -> ControllerSpec:
    """The spec of k2_mmpc (``real="float"``: its twin).

    ``model`` (three regions; the thesis's by default) gives the switch's pressure
    thresholds, the limits and, when given, the valve bank's one base model; by default
    the bank has the thesis's two (:data:`k2gen.controllers.front_end_fields.DEFAULT_BASES`).
    """
    valve = table.Valve(model or THREE_REGION_MODEL)
    front = FrontEnd.create(valve.model.limits, qp_stage.ESTIMATOR.key,
                            (model,) if model is not None else None)
    return assemble(front, MultiMpcLaw(valve, real=real), prefix, real)
