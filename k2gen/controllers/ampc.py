"""k2_ampc and its siblings: adaptive predictive control with one of the four estimators."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi as ca

from k2gen.actuator.model import HammersteinModel, Limits
from k2gen.controllers.assemble import assemble
from k2gen.controllers.front_end import FrontEnd, FrontEndResult
from k2gen.controllers.front_end_fields import OTHERS_NOMINAL
from k2gen.controllers.law import LawResult
from k2gen.controllers.spec import CalibField, ControllerSpec, Signal, StatusBit
from k2gen.symbolic.pfc import coincidence_move
from k2gen.symbolic.valve_bank import gain_share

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


#: the law's fields that have a default per estimator (:data:`LAW_DEFAULTS`)
TUNED_FIELDS = ("ref_pole", "ref_pole_gain_ref", "move_weight")
#: ``TUNED_FIELDS`` (-, bar/mA, bar^2/mA^2) with the trajectory slowed below a valve gain of
#: 2e-3 bar/mA and a heavier move weight: the current stays within §9 on every hold of
#: docs/hydraulics.md, and every corner of §7 still passes with the normalized gradient and
#: the forgetting factor
QUIET_LAW = (0.75, 2e-3, 2e-6)
#: ``TUNED_FIELDS`` before issue 27: the same trajectory at every gain. With the
#: unnormalized gradient and the Kalman filter :data:`QUIET_LAW` fails corners of §7
#: (docs/hydraulics.md, their lines), so they keep this
LAW_BEFORE = (0.7, 0.0, 3e-7)
LAW_DEFAULTS = {"ng": QUIET_LAW, "ff": QUIET_LAW, "ug": LAW_BEFORE, "kf": LAW_BEFORE}
#: front-end fields with a default of their own, per estimator: with the normalized gradient
#: and the forgetting factor the bank judges the base model not in use by its identified
#: model alone, which passes more of the hydraulics envelope and of §8's corners, fails none
#: of §7's corners and passes about as many standard runs (docs/hydraulics.md,
#: docs/robustness.md); with the unnormalized gradient it loses a §8 corner, with the Kalman
#: filter standard runs (the rule of docs/hydraulics.md's table), so they keep the front
#: end's default
FRONT_END_DEFAULTS = {"ng": OTHERS_NOMINAL, "ff": OTHERS_NOMINAL, "ug": {}, "kf": {}}


def law_calibration(values: tuple[float, float, float]) -> dict[str, float]:
    """``TUNED_FIELDS`` at ``values`` as a calibration override (a study's or a test's)."""
    return dict(zip(TUNED_FIELDS, values, strict=True))


def law_fields(estimator: str = "ng") -> tuple[CalibField, ...]:
    """The law's calibration: the reference trajectory and the move weight.

    Their defaults depend on the ``estimator`` (:data:`LAW_DEFAULTS`).
    """
    f = CalibField
    ref_pole, gain_ref, move_weight = LAW_DEFAULTS[estimator]
    return (
        f("ref_pole", ref_pole, 0.0, 1.0, "-", "pole of the reference trajectory per sample "
          "at valve gains from ref_pole_gain_ref up (0: dead-beat at the coincidence "
          "point)", hi_open=True),
        f("ref_pole_gain_ref", gain_ref, 0.0, 1.0, "bar/mA", "at a valve gain g below it "
          "the trajectory's pole is 1 - (1 - ref_pole) g / ref_pole_gain_ref (0: ref_pole "
          "at every gain)"),
        f("move_weight", move_weight, 0.0, 1.0, "bar^2/mA^2", "weight of the change of the "
          "current against the coincidence error (0: exact coincidence)"),
    )


@dataclass(frozen=True)
class CoincidenceLaw:
    """One move held over ``HORIZON`` samples puts the predicted pressure on the trajectory."""

    limits: Limits
    summary: str
    fields: tuple[CalibField, ...] = field(default_factory=law_fields)
    state: tuple[Signal, ...] = ()
    outputs: tuple[Signal, ...] = (
        Signal("p_pred", "bar", "pressure predicted for when the move starts to act"),)
    outputs_from_state: tuple[tuple[str, str], ...] = ()
    status_bits: tuple[StatusBit, ...] = ()

    def initial_state(self, c: dict[str, ca.SX]) -> list:
        """No state of its own."""
        return []

    def move(self, fe: FrontEndResult, c: dict[str, ca.SX], x_law: list[ca.SX]) -> LawResult:
        """The coincidence move, the dead-zone inverse included; ``p_pred`` beside it."""
        # a valve of little gain would turn sensor noise into 1 / g times more current:
        # its trajectory closes the error more slowly instead
        share = gain_share(fe.pred.local.gain, c["ref_pole_gain_ref"])
        decay = (1.0 - (1.0 - c["ref_pole"]) * share) ** HORIZON
        u = coincidence_move(fe.pred.local, fe.lag_pole, fe.model.bias_bar, fe.pred.p_bar,
                             fe.pred.current_ma, fe.r_bar, decay, HORIZON, fe.bank.u_past[0],
                             c["move_weight"], self.limits.u_max_ma)
        return LawResult(u, outputs=[fe.pred.p_bar])


def summary(front: FrontEnd) -> str:
    """The header's paragraph for the estimator of ``front``."""
    option = front.option
    if option.key == "ng":
        return SUMMARY_NG.format(horizon=HORIZON)
    return SUMMARY_OTHER.format(
        horizon=HORIZON, title=option.title,
        cov=", with a covariance kept symmetric, positive definite and within "
            "[cov_min, cov_max]" if option.has_covariance else "")


def make_spec(prefix: str = "k2_ampc", real: str = "double", estimator: str = "ng",
              limits: Limits | None = None,
              bases: Sequence[HammersteinModel] | None = None) -> ControllerSpec:
    """The spec of an adaptive predictive controller.

    ``real`` is ``"double"`` or ``"float"`` (the twin), ``estimator`` one of ``ng``, ``ug``,
    ``kf``, ``ff``; ``bases`` the base models of the valve bank (by default the thesis's
    single and three-region models).
    """
    front = FrontEnd.create(limits, estimator, bases, FRONT_END_DEFAULTS.get(estimator))
    law = CoincidenceLaw(front.limits, summary(front), fields=law_fields(estimator))
    return assemble(front, law, prefix, real)
