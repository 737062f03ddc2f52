"""k2_cmpc: constrained horizon MPC behind the valve bank, its QP solved on the ECU (SPEC 5.1).

The front end of k2_ampc (:mod:`k2gen.controllers.front_end`: guards, the valve bank, the
normalized-gradient correction, the output bias and the prediction through the delay)
gives, every sample, the first-order model of the hypothesis in use at the predicted
pressure, its current lag and the pressure when the next move starts to act. From there
the condensed QP of :mod:`k2gen.symbolic.qp` (current range, slew-rate and soft overshoot
constraints, the move weight) puts the predicted pressure on a first-order reference
trajectory over the horizon; the output bias in the model is its integral action. The QP
is solved by a fixed number of interior-point iterations (:mod:`k2gen.symbolic.ipm`)
warm-started from the previous solution. Its decision is the valve current itself: the
model is linear in the current, its dead zone a constant drive, so there is no dead-zone
inverse after it. In C the step is three CasADi functions: ``prepare`` (front end, QP),
``iterate`` (one solver iteration, called a fixed number of times in a loop) and
``finish`` (first move, state).
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca

from k2gen.actuator.model import SINGLE_MODEL, HammersteinModel, Limits
from k2gen.controllers.estimator_options import ESTIMATORS
from k2gen.controllers.front_end import (
    DEFAULT_BASES,
    INIT_ONLY,
    OUTPUTS,
    OUTPUTS_FROM_STATE,
    STATUS_BITS,
    FrontEnd,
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
from k2gen.controllers.spec import (
    CalibField,
    ControllerSpec,
    CrossCheck,
    Signal,
    SolverStages,
    StatusBit,
)
from k2gen.symbolic import valve_bank as vb
from k2gen.symbolic.ipm import (
    IpmSettings,
    inequality_form,
    ipm_start,
    iteration_function,
    pack_qp,
)
from k2gen.symbolic.logic import both, clamp, in_range, select
from k2gen.symbolic.qp import Actuator, Horizons, QpWeights, condensed_qp
from k2gen.symbolic.qp_scaling import Qp

DEFAULT_HORIZONS = Horizons(hp=20, hc=2, lagged_outputs=True)
CLOSED_VALVE_MA = 0.5
#: interior-point iterations per sample, warm-started (docs/cmpc.md has the accuracy
#: against DAQP; :data:`k2gen.symbolic.ipm.START_MU` why the start needs no more)
N_ITERATIONS = 12
#: float32 copes with these floors (tried: 1e-6 / 1e-5 cost 400 mA near active-set changes)
IPM_SETTINGS = {"double": IpmSettings(mu_floor=1e-10, positive_floor=1e-14),
                "float": IpmSettings(mu_floor=1e-8, positive_floor=1e-8)}
#: the carry prepare hands to finish, before the QP's column scales and the front end's
#: state: validity of measurement and reference, the reference, the reported error
CARRY_HEAD = 4
ESTIMATOR = ESTIMATORS["ng"]
#: the front end's status bits and the solver's
QP_STATUS_BITS = (*STATUS_BITS, StatusBit(3, "SOLVER_FAILED", "the QP solver produced a "
                                          "non-finite iterate: the last move is held and the "
                                          "next sample starts cold"))

SUMMARY = (
    "Constrained horizon MPC (SPEC 5.1) behind the valve bank of k2_ampc: the bank picks "
    "the base model, delay and current lag that predict the last samples best, the "
    "normalized-gradient estimate corrects its pole and gain, an output bias gives the "
    "integral action and the pressure is predicted through the delay; then every sample "
    "the condensed QP over Hp = {hp}, Hc = {hc} with current range, slew-rate and soft "
    "overshoot constraints puts the predicted pressure on a first-order reference "
    "trajectory, solved by {n} interior-point iterations warm-started from the previous "
    "solution. The overshoot ceiling is a constraint on the predicted pressure. "
    "docs/robustness.md has the campaign that chose this design."
)


def law_fields() -> tuple[CalibField, ...]:
    """Weights, reference trajectory and constraint settings of the QP."""
    f = CalibField
    return (
        f("q_p", 1e8, 0.0, 1e12, "1/bar^2", "pressure tracking weight Q_p", lo_open=True),
        f("r_dw", 1e4, 0.0, 1e12, "1/mA^2", "weight of the change of the current per sample"),
        f("ref_pole", 0.7, 0.0, 1.0, "-", "pole of the reference trajectory per sample "
          "(0: the reference itself at every step)", hi_open=True),
        f("rho_slack", 1e10, 0.0, 1e16, "1/bar^2", "penalty of the output-constraint slack",
          lo_open=True),
        f("overshoot_frac", 0.04, 0.0, 1.0, "-", "pressure ceiling above the reference "
          "(inside the 5 % settling band, so that riding it counts as settled)"),
        f("dw_max_ma", 100.0, 0.0, 1000.0, "mA", "slew-rate bound per sample", lo_open=True),
    )


def build_stages(prefix: str, limits: Limits, horizons: Horizons, real: str,
                 bases: Sequence[HammersteinModel]
                 ) -> tuple[tuple[CalibField, ...], tuple[CrossCheck, ...],
                            tuple[Signal, ...], SolverStages, ca.Function]:
    """Calibration, relations, state, the prepare/iterate/finish stages and init."""
    fields, checks = calibration_table(limits, ESTIMATOR, bases, law_fields())
    layout = layout_for(bases)
    n = horizons.n
    state = (*state_signals(layout, ESTIMATOR, bases),
             *(Signal(f"qp_warm_{i}", "-", f"previous QP solution, entry {i}")
               for i in range(n)))
    c = {f.name: ca.SX.sym(f.name) for f in fields}
    step_names = [f.name for f in fields if f.name not in INIT_ONLY]
    x = ca.SX.sym("x", len(state))
    xs = ca.vertsplit(x)
    calib_ok, p_meas, p_ref = ca.SX.sym("calib_ok"), ca.SX.sym("p_meas"), ca.SX.sym("p_ref")
    step_inputs = [x, *[c[k] for k in step_names], calib_ok, p_meas, p_ref]
    step_input_names = ["x", *step_names, "calib_ok", "p_meas", "p_ref"]

    qp_vec, carry, it0, G = _prepare_outputs(xs, c, calib_ok, p_meas, p_ref, limits,
                                             horizons, bases)
    # dense: the iterations read every entry, structural zeros included
    prepare = ca.Function(f"{prefix}_prepare", step_inputs,
                          [ca.densify(qp_vec), ca.densify(carry), ca.densify(it0)],
                          step_input_names, ["qp", "carry", "iterate"])
    iterate = iteration_function(f"{prefix}_iterate", G, qp_vec.shape[0], n, IPM_SETTINGS[real])

    carry_in = ca.SX.sym("carry", carry.shape[0])
    it_in = ca.SX.sym("it", iterate.size1_in(1))
    finish_names = ["r_open_bar", "dw_max_ma"]
    x_next, u, status, error = _finish_outputs(xs, carry_in, it_in, c, calib_ok, limits,
                                               layout, n)
    finish = ca.Function(f"{prefix}_finish",
                         [x, carry_in, it_in, *[c[k] for k in finish_names], calib_ok],
                         [x_next, u, status, error],
                         ["x", "carry", "it", *finish_names, "calib_ok"],
                         ["x_next", "u", "status", "pred_error"])
    x0 = ca.vertcat(initial_state(layout, ESTIMATOR, c), ca.DM.zeros(n))
    init = ca.Function(f"{prefix}_casadi_init", [c[f.name] for f in fields], [x0],
                       [f.name for f in fields], ["x0"])
    stages = SolverStages(prepare, iterate, N_ITERATIONS, finish, finish_names)
    return fields, checks, state, stages, init


def sample_qp(loc: vb.Local, lag_pole: ca.SX, bias_bar: ca.SX, p_bar: ca.SX,
              current_ma: ca.SX, u_prev_ma: ca.SX, r_bar: ca.SX, c: dict[str, ca.SX],
              horizons: Horizons, limits: Limits, u_ceiling_ma: ca.SX | None = None) -> Qp:
    """The QP of one sample from the predicted pressure ``p_bar`` and current.

    From there the next move acts at once through the lag ``lag_pole``; the model's dead
    zone and the output bias are a constant drive of the model in the current ``loc``.
    ``c`` holds the fields of :func:`law_fields`; ``u_ceiling_ma`` is the largest current
    (U_max by default).
    """
    actuator = Actuator(lag_pole, current_ma)
    weights = QpWeights(c["q_p"], 0.0, 0.0, c["r_dw"], c["rho_slack"], c["overshoot_frac"],
                        c["dw_max_ma"])
    ceiling = limits.u_max_ma if u_ceiling_ma is None else u_ceiling_ma
    return condensed_qp(loc.pole, loc.gain, p_bar, u_prev_ma, 0.0, r_bar, ceiling,
                        weights, horizons, limits, actuator,
                        drive_bar=bias_bar - loc.gain * loc.u_dz, ref_decay=c["ref_pole"])


def solver_start(fe: FrontEnd, c: dict[str, ca.SX], warm: list[ca.SX], horizons: Horizons,
                 limits: Limits, u_ceiling_ma: ca.SX | None = None
                 ) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """The QP behind the front end ``fe``, packed for the solver, and its warm start.

    Returns the packed QP, the column scales, the solver's starting point and ``G``.
    """
    qp = sample_qp(fe.pred.local, fe.lag_pole, fe.model.bias_bar, fe.pred.p_bar,
                   fe.pred.current_ma, fe.bank.u_past[0], fe.r_bar, c, horizons, limits,
                   u_ceiling_ma)
    G, h = inequality_form(qp.A, qp.lower, qp.upper, *horizons.inequality_rows())
    it0 = ipm_start(G, h, qp.scale(ca.vertcat(*warm)))
    return pack_qp(qp.H, qp.g, G, h), qp.col_scale, it0, G


def applied_move(raw: ca.SX, u_hold_ma: ca.SX, r_bar: ca.SX, r_open_bar: ca.SX,
                 calib_ok: ca.SX, u_max_ma: float) -> tuple[ca.SX, list[ca.SX], ca.SX]:
    """Whether the solver held, its solution (zeros if not) and the current to send.

    ``raw`` is the solution in full-scale units; ``u_hold_ma`` the move held when the
    solver broke down.
    """
    n = raw.shape[0]
    # a solver breakdown (a non-finite iterate) must neither reach the valve nor stay in the
    # warm start: the last move is held and the next sample starts cold
    solver_ok = ca.SX(1.0)
    for i in range(n):
        solver_ok = both(solver_ok, in_range(raw[i], -1e6, 1e6))
    solution = [select(solver_ok, raw[i], 0.0) for i in range(n)]
    u0 = clamp(select(solver_ok, solution[0] * u_max_ma, u_hold_ma), 0.0, u_max_ma)
    # the solver lands on a closed valve only to within its accuracy: below half a mA
    # is that residue
    u0 = ca.if_else(u0 > CLOSED_VALVE_MA, u0, 0.0)
    # a reference at or below r_open_bar means "clutch open"; an invalid calibration
    # closes the valve too
    u = ca.if_else(both(calib_ok, r_open_bar < r_bar), u0, 0.0)
    return solver_ok, solution, u


def _prepare_outputs(xs: list[ca.SX], c: dict[str, ca.SX], calib_ok: ca.SX, p_meas: ca.SX,
                     p_ref: ca.SX, limits: Limits, horizons: Horizons,
                     bases: Sequence[HammersteinModel]
                     ) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """Front end, the QP from the predicted state, the solver's start.

    Returns the packed QP, the carry to finish, the solver's starting point and ``G``.
    """
    n = horizons.n
    fe = front_end(xs[:-n], c, p_meas, p_ref, calib_ok, limits, ESTIMATOR, bases)
    qp_vec, col_scale, it0, G = solver_start(fe, c, xs[-n:], horizons, limits)
    carry = ca.vertcat(fe.meas_ok, fe.ref_ok, fe.r_bar, fe.error_bar, col_scale,
                       *carried_state(fe))
    return qp_vec, carry, it0, G


def _finish_outputs(xs: list[ca.SX], carry_in: ca.SX, it_in: ca.SX, c: dict[str, ca.SX],
                    calib_ok: ca.SX, limits: Limits, layout: vb.Hypotheses, n: int
                    ) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """First move, clutch open, next state."""
    meas_ok, ref_ok, r, error = ca.vertsplit(carry_in[:CARRY_HEAD])
    raw = it_in[:n] * carry_in[CARRY_HEAD:CARRY_HEAD + n]  # back to full-scale units
    carried = ca.vertsplit(carry_in[CARRY_HEAD + n:])
    u_past = past_currents(xs, layout, ESTIMATOR)
    solver_ok, solution, u = applied_move(raw, u_past[0], r, c["r_open_bar"], calib_ok,
                                          limits.u_max_ma)
    warm = [select(calib_ok, solution[i], xs[-n + i]) for i in range(n)]
    x_next = ca.vertcat(*state_after(xs, carried, u, layout, ESTIMATOR), *warm)
    status = status_word(meas_ok, ref_ok, calib_ok, solver_ok)
    return x_next, u, status, error


def make_spec(prefix: str = "k2_cmpc", real: str = "double", horizons: Horizons | None = None,
              limits: Limits | None = None,
              bases: Sequence[HammersteinModel] | None = None) -> ControllerSpec:
    """The spec of k2_cmpc (``real="float"``: its twin) for the given horizons.

    ``bases`` are the base models of the valve bank (by default the thesis's two).
    """
    limits = limits or SINGLE_MODEL.limits
    horizons = horizons or DEFAULT_HORIZONS
    bases = tuple(bases or DEFAULT_BASES)
    fields, checks, state, stages, init = build_stages(prefix, limits, horizons, real, bases)
    return ControllerSpec(
        prefix=prefix, real=real, limits=limits, calib=fields, cross_checks=checks,
        state=state, outputs=OUTPUTS,
        status_bits=QP_STATUS_BITS,
        step=stages.composed_step(prefix), init=init,
        summary=SUMMARY.format(hp=horizons.hp, hc=horizons.hc, n=N_ITERATIONS),
        outputs_from_state=OUTPUTS_FROM_STATE,
        init_only=tuple(n for n in INIT_ONLY if n in {f.name for f in fields}),
        solver=stages,
    )
