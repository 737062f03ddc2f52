"""k2_ampc and its siblings: adaptive predictive control with one of the four estimators."""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca

from k2gen.actuator.model import SINGLE_MODEL, HammersteinModel, Limits
from k2gen.controllers.estimator_options import ESTIMATORS, EstimatorOption
from k2gen.controllers.front_end import (
    DEFAULT_BASES,
    INIT_ONLY,
    OUTPUTS_FROM_STATE,
    STATUS_BITS,
    calibration_table,
    front_end,
    initial_state,
    layout_for,
    next_state,
    state_signals,
    status_word,
)
from k2gen.controllers.front_end import OUTPUTS as FRONT_OUTPUTS
from k2gen.controllers.spec import CalibField, ControllerSpec, Signal
from k2gen.symbolic.logic import both
from k2gen.symbolic.pfc import coincidence_move

SUMMARY_NG = (
    "Adaptive predictive control of the valve (thesis ch. 4, made robust): a bank of "
    "hypotheses (base model x transport delay 0-3 samples x current lag 0-5 ms) picks the "
    "one that predicts the last samples best; the normalized-gradient estimate (4.14) "
    "corrects its pole and gain, on the current that actually acted; an output bias gives "
    "the integral action; the pressure is predicted through the delay (a Smith predictor); "
    "then one move held over a coincidence horizon of {horizon} samples puts the predicted "
    "pressure on a first-order reference trajectory, the dead-zone inverse included. "
    "docs/robustness.md has the campaign that chose this design."
)

SUMMARY_OTHER = (
    "Adaptive predictive control as k2_ampc (valve bank, Smith predictor, output bias, one "
    "move over a coincidence horizon of {horizon} samples, dead-zone inverse, the same "
    "guards), with the {title} estimate of the model correction instead of the normalized "
    "gradient: projected into the same box{cov}."
)

#: coincidence horizon, samples after the move starts to act
HORIZON = 3


def law_fields() -> tuple[CalibField, ...]:
    """The law's calibration: the reference trajectory and the move weight."""
    f = CalibField
    return (
        f("ref_pole", 0.7, 0.0, 1.0, "-", "pole of the reference trajectory per sample "
          "(0: dead-beat at the coincidence point)", hi_open=True),
        f("move_weight", 3e-7, 0.0, 1.0, "bar^2/mA^2", "weight of the change of the "
          "current against the coincidence error (0: exact coincidence)"),
    )


def build_functions(prefix: str, limits: Limits, option: EstimatorOption,
                    bases: Sequence[HammersteinModel], fields: tuple[CalibField, ...],
                    n_state: int) -> tuple[ca.Function, ca.Function]:
    """The CasADi ``step`` and ``init`` functions over ``fields`` and ``n_state`` entries."""
    c = {f.name: ca.SX.sym(f.name) for f in fields}
    layout = layout_for(bases)
    x = ca.SX.sym("x", n_state)
    p_meas, p_ref = ca.SX.sym("p_meas"), ca.SX.sym("p_ref")
    calib_ok = ca.SX.sym("calib_ok")
    fe = front_end(ca.vertsplit(x), c, p_meas, p_ref, calib_ok, limits, option, bases)
    decay = c["ref_pole"] ** HORIZON
    u_law = coincidence_move(fe.pred.local, fe.lag_pole, fe.model.bias_bar, fe.pred.p_bar,
                             fe.pred.current_ma, fe.r_bar, decay, HORIZON,
                             fe.bank.u_past[0], c["move_weight"], limits.u_max_ma)
    # a reference at or below r_open_bar means "clutch open"; an invalid calibration
    # closes the valve too
    u = ca.if_else(both(calib_ok, c["r_open_bar"] < fe.r_bar), u_law, 0.0)
    x_next = ca.vertcat(*next_state(fe, u))
    status = status_word(fe.meas_ok, fe.ref_ok, calib_ok)
    step_names = [f.name for f in fields if f.name not in INIT_ONLY]
    step = ca.Function(f"{prefix}_casadi_step",
                       [x, *[c[n] for n in step_names], calib_ok, p_meas, p_ref],
                       [x_next, u, status, fe.error_bar, fe.pred.p_bar],
                       ["x", *step_names, "calib_ok", "p_meas", "p_ref"],
                       ["x_next", "u", "status", "pred_error", "p_pred"])
    init = ca.Function(f"{prefix}_casadi_init", [c[f.name] for f in fields],
                       [initial_state(layout, option, c)], [f.name for f in fields], ["x0"])
    return step, init


OUTPUTS = (*FRONT_OUTPUTS,
           Signal("p_pred", "bar", "pressure predicted for when the move starts to act"))


def make_spec(prefix: str = "k2_ampc", real: str = "double", estimator: str = "ng",
              limits: Limits | None = None,
              bases: Sequence[HammersteinModel] | None = None) -> ControllerSpec:
    """The spec of an adaptive predictive controller.

    ``real`` is ``"double"`` or ``"float"`` (the twin), ``estimator`` one of ``ng``, ``ug``,
    ``kf``, ``ff``; ``bases`` the base models of the valve bank (by default the thesis's
    single and three-region models).
    """
    limits = limits or SINGLE_MODEL.limits
    bases = tuple(bases or DEFAULT_BASES)
    option = ESTIMATORS[estimator]
    fields, checks = calibration_table(limits, option, bases, law_fields())
    state = state_signals(layout_for(bases), option, bases)
    step, init = build_functions(prefix, limits, option, bases, fields, len(state))
    summary = (SUMMARY_NG.format(horizon=HORIZON) if estimator == "ng" else
               SUMMARY_OTHER.format(
                   horizon=HORIZON, title=option.title,
                   cov=", with a covariance kept symmetric, positive definite and within "
                       "[cov_min, cov_max]" if option.has_covariance else ""))
    return ControllerSpec(
        prefix=prefix, real=real, limits=limits, calib=fields, cross_checks=checks,
        state=state, outputs=OUTPUTS,
        status_bits=STATUS_BITS, step=step, init=init, summary=summary,
        outputs_from_state=OUTPUTS_FROM_STATE,
        init_only=tuple(n for n in INIT_ONLY if n in {f.name for f in fields}),
    )
