"""k2_mmpc: the thesis's multi-MPC (chapter 3) behind the valve bank, one fixed-step C step.

The thesis's bank is 11 MPC controllers, each on one fixed region model of the three-region
valve, handed over by a switch on the pressure and the reference. On the actuator envelope
of SPEC.md section 7 fixed models do not hold: the bank met the requirements on 26 % of the
campaign's runs (``docs/robustness.md``), overshooting wherever the valve was the single
model, had a delay, a lag or a drifted gain. Here every controller predicts with the model
that the front end of k2_ampc finds each sample (:mod:`k2gen.controllers.front_end`: the
valve bank's base model, delay and current lag, the estimator's correction, the output bias,
the prediction through the delay). The model being shared, a hand-over is bumpless by
construction; what the thesis's switch (:mod:`k2gen.controllers.mmpc_table`, with its
hysteresis) still schedules is each controller's tuning: pressure and move weights, the
reference trajectory, the slew bound and the current ceiling. Controller 11 is the release
(the valve closed at or below ``r_open_bar``). The active controller's QP is k2_cmpc's
(:func:`k2gen.controllers.qp_stage.sample_qp`), solved exactly by the same fixed number of
dual active-set steps. In C the step is ``prepare`` (front end, switch, QP), ``iterate``
and ``finish``.
"""

from __future__ import annotations

import casadi as ca

from k2gen.actuator.model import THREE_REGION_MODEL, HammersteinModel, Limits
from k2gen.controllers import mmpc_table as table
from k2gen.controllers import qp_stage
from k2gen.controllers.front_end import (
    DEFAULT_BASES,
    INIT_ONLY,
    OUTPUTS,
    OUTPUTS_FROM_STATE,
    calibration_table,
    carried_state,
    front_end,
    initial_state,
    layout_for,
    past_currents,
    state_after,
    state_signals,
    status_word,
)
from k2gen.controllers.spec import CalibField, ControllerSpec, Signal, SolverStages
from k2gen.symbolic import dual_active_set as das
from k2gen.symbolic.logic import both, negate, select

#: the controllers with a QP (11 is the release)
QP_NUMBERS = tuple(range(1, 11))
RELEASE = 11
#: what each controller schedules, with k2_cmpc's field of the same meaning
TUNED = ("q_p", "r_dw", "ref_pole", "dw_max_ma", "u_max_ma")
#: the longest time since a switch the output counts, s (then it stays there)
SINCE_SWITCH_MAX_S = 3600.0
ESTIMATOR = qp_stage.ESTIMATOR
HORIZONS = qp_stage.DEFAULT_HORIZONS

MMPC_OUTPUTS = (*OUTPUTS,
                Signal("active", "-", "number of the active controller, 1..11 (thesis "
                       "numbering, 11 the release)"),
                Signal("since_switch_s", "s", "time since the active controller last changed"))
MMPC_OUTPUTS_FROM_STATE = (*OUTPUTS_FROM_STATE, ("active", "active"),
                           ("since_switch_s", "since_switch_s"))

SUMMARY = (
    "The thesis's multi-MPC (ch. 3, SPEC 5.2) behind the valve bank of k2_ampc: the bank "
    "picks the base model, delay and current lag that predict the last samples best, the "
    "normalized-gradient estimate corrects its pole and gain and an output bias gives the "
    "integral action; the thesis's switch (pressure and reference thresholds with "
    "hysteresis) picks one of 10 controllers, whose weights, reference trajectory, slew "
    "bound and current ceiling set k2_cmpc's QP over Hp = {hp}, Hc = {hc}, solved exactly by "
    "{n} dual active-set steps; controller 11 releases the clutch. The model is shared, so "
    "a hand-over is bumpless. docs/mmpc.md has the thesis's bank beside it."
)


def controller_fields(limits: Limits) -> tuple[CalibField, ...]:
    """Each controller's tuning, then the QP's shared settings and the switch's."""
    law = {f.name: f for f in qp_stage.law_fields()}
    u_max = limits.u_max_ma
    ceiling = CalibField("u_max_ma", u_max, 0.0, u_max, "mA", "largest current",
                         lo_open=True)
    fields = []
    for k in QP_NUMBERS:
        for key in TUNED:
            base = ceiling if key == "u_max_ma" else law[key]
            fields.append(CalibField(f"{key}_{k}", base.default, base.lo, base.hi, base.unit,
                                     f"controller {k}: {base.doc}", lo_open=base.lo_open,
                                     hi_open=base.hi_open))
    return (
        *fields, law["rho_slack"], law["overshoot_frac"],
        CalibField("p_hyst_bar", table.P_HYSTERESIS_BAR, 0.0, 2.0, "bar",
                   "hysteresis of the switch's pressure thresholds"),
        CalibField("r_hyst_bar", table.R_HYSTERESIS_BAR, 0.0, 2.0, "bar",
                   "hysteresis of the switch's reference thresholds"),
    )


def switch_signals(valve: table.Valve) -> tuple[Signal, ...]:
    """The switch's state: one latch per threshold, the active controller, its age."""
    latches = [Signal(f"p_latch_{i}", "-", f"switch: above pressure threshold {t:g} bar")
               for i, t in enumerate(valve.region_bounds_bar)]
    latches += [Signal(f"r_latch_{i}", "-", f"switch: above reference threshold {t:g} bar")
                for i, t in enumerate(valve.r_thresholds_bar)]
    return (*latches, Signal("active", "-", "active controller, 1..11"),
            Signal("since_switch_s", "s", "time since the last switch"))


def _latch(value: ca.SX, threshold: float, band: ca.SX, previous: ca.SX) -> ca.SX:
    return select(value >= threshold + band, 1.0,
                  select(value < threshold - band, 0.0, previous))


def switch(latches: list[ca.SX], c: dict[str, ca.SX], p_bar: ca.SX, r_bar: ca.SX,
           valve: table.Valve) -> tuple[list[ca.SX], list[ca.SX], ca.SX]:
    """New latches, the QP controller as a one-hot over :data:`QP_NUMBERS`, the number.

    As :func:`k2gen.controllers.mmpc_table.select_controller`: the pressure latches pick
    the group, the reference latches the member; the release (11) when ``r`` is at or
    below ``r_open_bar``, when the group's controller still sets the QP (its move is not sent).
    """
    n_p = len(valve.region_bounds_bar)
    p_l = [_latch(p_bar, t, c["p_hyst_bar"], old)
           for t, old in zip(valve.region_bounds_bar, latches[:n_p], strict=True)]
    r_l = [_latch(r_bar, t, c["r_hyst_bar"], old)
           for t, old in zip(valve.r_thresholds_bar, latches[n_p:], strict=True)]
    group = sum(p_l, ca.SX(0))
    p_max = valve.model.limits.p_max_bar
    onehot = {}
    for model_k, (thresholds, members) in table.GROUPS.items():
        member = sum((r_l[valve.r_thresholds_bar.index(t * p_max)] for t in thresholds),
                     ca.SX(0))
        for pos, k in enumerate(members):
            onehot[k] = both(group == model_k, member == pos)
    weights = [onehot[k] for k in QP_NUMBERS]
    number = sum((w * k for w, k in zip(weights, QP_NUMBERS, strict=True)), ca.SX(0))
    number = select(r_bar <= c["r_open_bar"], float(RELEASE), number)
    return [*p_l, *r_l], weights, number


def _picked(weights: list[ca.SX], c: dict[str, ca.SX]) -> dict[str, ca.SX]:
    """The active controller's tuning under k2_cmpc's names, and the shared settings."""
    out = {key: sum((w * c[f"{key}_{k}"] for w, k in zip(weights, QP_NUMBERS, strict=True)),
                    ca.SX(0)) for key in TUNED}
    return {**out, "rho_slack": c["rho_slack"], "overshoot_frac": c["overshoot_frac"]}


class _Layout:
    """Where the front end's and the switch's parts of the state start."""

    def __init__(self, bases: tuple[HammersteinModel, ...], valve: table.Valve) -> None:
        self.bank = layout_for(bases)
        self.front = state_signals(self.bank, ESTIMATOR, bases)
        self.switch = switch_signals(valve)
        self.n_front, self.n_switch = len(self.front), len(self.switch)
        self.n_latches = self.n_switch - 2

    def parts(self, xs: list[ca.SX]) -> tuple[list[ca.SX], list[ca.SX]]:
        """Front end and switch entries of ``xs``."""
        return xs[:self.n_front], xs[self.n_front:]


def build_stages(prefix: str, valve: table.Valve, bases: tuple[HammersteinModel, ...],
                 real: str):
    """Calibration, relations, state, the prepare/iterate/finish stages and init."""
    limits = valve.model.limits
    fields, checks = calibration_table(limits, ESTIMATOR, bases, controller_fields(limits))
    layout = _Layout(bases, valve)
    state = (*layout.front, *layout.switch)
    c = {f.name: ca.SX.sym(f.name) for f in fields}
    step_names = [f.name for f in fields if f.name not in INIT_ONLY]
    x = ca.SX.sym("x", len(state))
    xs = ca.vertsplit(x)
    calib_ok, p_meas, p_ref = ca.SX.sym("calib_ok"), ca.SX.sym("p_meas"), ca.SX.sym("p_ref")
    qp_vec, carry, it0, G = _prepare(xs, c, calib_ok, p_meas, p_ref, valve, bases, layout)
    prepare = ca.Function(f"{prefix}_prepare",
                          [x, *[c[k] for k in step_names], calib_ok, p_meas, p_ref],
                          [ca.densify(qp_vec), ca.densify(carry), ca.densify(it0)],
                          ["x", *step_names, "calib_ok", "p_meas", "p_ref"],
                          ["qp", "carry", "iterate"])
    iterate = das.iteration_function(f"{prefix}_iterate", G, qp_vec.shape[0],
                                     qp_stage.SOLVER_SETTINGS[real])
    carry_in = ca.SX.sym("carry", carry.shape[0])
    it_in = ca.SX.sym("it", iterate.size1_in(1))
    finish_names = ["r_open_bar"]
    outs = _finish(xs, carry_in, it_in, c, calib_ok, limits, layout)
    finish = ca.Function(f"{prefix}_finish",
                         [x, carry_in, it_in, *[c[k] for k in finish_names], calib_ok],
                         list(outs), ["x", "carry", "it", *finish_names, "calib_ok"],
                         ["x_next", "u", "status", "pred_error"])
    x0 = ca.vertcat(initial_state(layout.bank, ESTIMATOR, c), ca.DM.zeros(layout.n_latches),
                    float(RELEASE), 0.0)
    init = ca.Function(f"{prefix}_casadi_init", [c[f.name] for f in fields], [x0],
                       [f.name for f in fields], ["x0"])
    stages = SolverStages(prepare, iterate, qp_stage.N_ITERATIONS, finish, finish_names)
    return fields, checks, state, stages, init


def _prepare(xs, c, calib_ok, p_meas, p_ref, valve: table.Valve, bases, layout: _Layout):
    """Front end, switch, the active controller's QP and the solver's start."""
    limits = valve.model.limits
    front, switch_state = layout.parts(xs)
    fe = front_end(front, c, p_meas, p_ref, calib_ok, limits, ESTIMATOR, bases)
    p_used = fe.head[2]
    latches, weights, number = switch(switch_state[:layout.n_latches], c, p_used, fe.r_bar,
                                      valve)
    law = _picked(weights, c)
    qp_vec, to_finish, it0, G = qp_stage.solver_start(fe, law, HORIZONS, limits, law["u_max_ma"])
    carry = ca.vertcat(*qp_stage.carry_head(fe, to_finish), *latches, number,
                       *carried_state(fe))
    return qp_vec, carry, it0, G


def _finish(xs, carry_in, it_in, c, calib_ok, limits: Limits, layout: _Layout):
    """First move, clutch open, the switch and the next state."""
    n = HORIZONS.n
    front, switch_state = layout.parts(xs)
    (meas_ok, ref_ok, r, error), to_finish, rest = qp_stage.split_carry(carry_in, n)
    latches, number = rest[:layout.n_latches], rest[layout.n_latches]
    carried = rest[layout.n_latches + 1:]
    u_past = past_currents(front, layout.bank, ESTIMATOR)
    solver_ok, u = qp_stage.applied_move(it_in[:n], to_finish, u_past[0], r,
                                         c["r_open_bar"], calib_ok, limits.u_max_ma)
    # an invalid calibration freezes the switch with the estimate
    kept = [select(calib_ok, new, old) for new, old in
            zip([*latches, number], switch_state[:layout.n_latches + 1], strict=True)]
    active_old, since = switch_state[layout.n_latches], switch_state[layout.n_latches + 1]
    since_next = select(negate(kept[-1] == active_old), 0.0,
                        ca.fmin(since + limits.ts_s, SINCE_SWITCH_MAX_S))
    x_next = ca.vertcat(*state_after(front, carried, u, layout.bank, ESTIMATOR), *kept,
                        since_next)
    return x_next, u, status_word(meas_ok, ref_ok, calib_ok, solver_ok), error


def make_spec(prefix: str = "k2_mmpc", real: str = "double",
              model: HammersteinModel | None = None) -> ControllerSpec:
    """The spec of k2_mmpc (``real="float"``: its twin).

    ``model`` (three regions; the thesis's by default) gives the switch's pressure
    thresholds, the limits and, when given, the valve bank's one base model; by default
    the bank has the thesis's two (:data:`DEFAULT_BASES`).
    """
    valve = table.Valve(model or THREE_REGION_MODEL)
    bases = (model,) if model is not None else tuple(DEFAULT_BASES)
    fields, checks, state, stages, init = build_stages(prefix, valve, bases, real)
    return ControllerSpec(
        prefix=prefix, real=real, limits=valve.model.limits, calib=fields,
        cross_checks=checks, state=state, outputs=MMPC_OUTPUTS,
        status_bits=qp_stage.QP_STATUS_BITS, step=stages.composed_step(prefix), init=init,
        summary=SUMMARY.format(hp=HORIZONS.hp, hc=HORIZONS.hc, n=qp_stage.N_ITERATIONS),
        outputs_from_state=MMPC_OUTPUTS_FROM_STATE,
        init_only=tuple(n for n in INIT_ONLY if n in {f.name for f in fields}),
        solver=stages,
    )
