"""The four estimators of the thesis as controller options: calibration, state, update."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import casadi as ca

from k2gen.controllers.spec import CalibField, CrossCheck, Signal
from k2gen.symbolic import estimators as est
from k2gen.symbolic.logic import clamp, select

Update = Callable[[est.Regression, est.Covariance | None, Mapping[str, ca.SX]],
                  tuple[ca.SX, ca.SX, est.Covariance | None]]

#: a covariance's diagonal is never negative (the bounded update keeps it in
#: [cov_min, cov_max]): a state that holds one is restarted
COVARIANCE_STATE = (
    Signal("cov_11", "-", "estimator covariance, pole (full-scale units)", lo=0.0),
    Signal("cov_12", "-", "estimator covariance, pole x gain"),
    Signal("cov_22", "-", "estimator covariance, gain", lo=0.0),
)


def _covariance_fields(init: float, lo: float, hi: float) -> tuple[CalibField, ...]:
    f = CalibField
    return (
        f("cov_init", init, 0.0, 1e6, "-", "initial covariance (times identity)", lo_open=True),
        f("cov_min", lo, 0.0, 1e6, "-", "covariance floor: no collapse to zero", lo_open=True),
        f("cov_max", hi, 0.0, 1e6, "-", "covariance ceiling: no wind-up under weak excitation",
          lo_open=True),
    )


_COVARIANCE_CHECKS = (
    CrossCheck("cov_min", "cov_max"),
    CrossCheck("cov_min", "cov_init", strict=False),
    CrossCheck("cov_init", "cov_max", strict=False),
)


@dataclass(frozen=True)
class EstimatorOption:
    """One estimator: its calibration fields, whether it carries a covariance, its update."""

    key: str
    title: str
    fields: tuple[CalibField, ...]
    cross_checks: tuple[CrossCheck, ...]
    has_covariance: bool
    update: Update

    @property
    def state(self) -> tuple[Signal, ...]:
        """State entries the estimator adds to the controller's."""
        return COVARIANCE_STATE if self.has_covariance else ()

    def initial_state(self, c: Mapping[str, ca.SX]) -> list[ca.SX]:
        """The covariance to start from (``cov_init`` x identity, in its bounds), if any."""
        if not self.has_covariance:
            return []
        p0 = clamp(c["cov_init"], c["cov_min"], c["cov_max"])
        return [p0, 0.0, p0]

    def next_state(self, updated: est.Covariance | None, old: list[ca.SX], learn: ca.SX,
                   c: Mapping[str, ca.SX]) -> list[ca.SX]:
        """The covariance entries after a sample: the bounded update where ``learn``."""
        if updated is None:
            return []
        bounded = est.bound_covariance(updated, c["cov_min"], c["cov_max"])
        return [select(learn, new, o) for new, o in
                zip((bounded.p11, bounded.p12, bounded.p22), old, strict=True)]


def _ng(reg, _cov, c):
    return (*est.normalized_gradient(reg, c["gamma"], c["eps_norm"]), None)


def _ug(reg, _cov, c):
    return (*est.unnormalized_gradient(reg, c["gamma"]), None)


def _kf(reg, cov, c):
    return est.kalman_filter(reg, cov, c["r1_pole"], c["r1_gain"], c["r2"])


def _ff(reg, cov, c):
    return est.forgetting_factor(reg, cov, c["lambda_ff"])


F = CalibField
ESTIMATORS = {
    "ng": EstimatorOption(
        "ng", "normalized gradient (4.14)",
        (F("gamma", 0.05, 0.0, 1.0, "-", "adaptation gain (4.14)", lo_open=True),
         F("eps_norm", 1e-2, 0.0, 1.0, "-",
           "regularisation of (4.14): below a regressor norm of about sqrt(eps) (0.1 of "
           "full scale) the update fades instead of amplifying noise", lo_open=True)),
        (), False, _ng),
    "ug": EstimatorOption(
        "ug", "unnormalized gradient (section 4.2.1)",
        (F("gamma", 0.15, 0.0, 1.0, "-", "adaptation gain, Q = gamma", lo_open=True),),
        (), False, _ug),
    "kf": EstimatorOption(
        "kf", "Kalman filter (4.15)-(4.16)",
        (F("r1_pole", 1e-6, 0.0, 1.0, "-", "process noise of the pole, R1 (full scale)"),
         F("r1_gain", 1e-6, 0.0, 1.0, "-", "process noise of the gain, R1 (full scale)"),
         F("r2", 1.0, 0.0, 1e6, "-", "measurement noise R2 (the thesis keeps R2 = 1)",
           lo_open=True),
         # with R2 = 1 the covariance sets the step size (docs/robustness.md)
         *_covariance_fields(2.0, 1e-4, 10.0)),
        _COVARIANCE_CHECKS, True, _kf),
    "ff": EstimatorOption(
        "ff", "forgetting factor (4.17)-(4.18)",
        (F("lambda_ff", 0.995, 0.9, 1.0, "-", "forgetting factor lambda (usually 0.98-0.995)"),
         *_covariance_fields(0.5, 1e-4, 5.0)),
        _COVARIANCE_CHECKS, True, _ff),
}
