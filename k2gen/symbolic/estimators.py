"""Recursive estimators of the first-order model ``p(k) = pole*p(k-1) + gain*w(k-1)``.

All four of the thesis (section 4.2) share the structure (4.12),
``theta(k) = theta(k-1) + Q(k) psi(k) e(k)``, and differ in ``Q``. The regressor is scaled to
full-scale units (``p / P_max``, ``w / U_max``) so that both parameters learn at comparable
rates: in physical units the current (hundreds of mA) would dominate and the pole would hardly
move. Each update returns the correction of ``theta = (pole, gain_n)`` in those units;
:func:`apply_correction` turns it back into physical units and projects it.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from k2gen.actuator.model import Limits
from k2gen.symbolic.logic import clamp

#: the off-diagonal covariance is kept within this fraction of sqrt(p11 p22): the 2x2
#: matrix then stays positive definite whatever the rounding (det >= (1 - RHO^2) p11 p22)
CORRELATION_LIMIT = 0.99


@dataclass(frozen=True)
class Regression:
    """One sample's regressor and one-step prediction error, in full-scale units."""

    psi_p: ca.SX
    psi_w: ca.SX
    error_n: ca.SX


def regression(pole: ca.SX, gain_bar_per_ma: ca.SX, p_prev_bar: ca.SX, w_prev_ma: ca.SX,
               p_now_bar: ca.SX, limits: Limits) -> Regression:
    """Regressor ``psi = (p(k-1)/P_max, w(k-1)/U_max)`` and ``e = y - psi' theta``."""
    p_scale, w_scale = limits.p_max_bar, limits.u_max_ma
    psi_p = p_prev_bar / p_scale
    psi_w = w_prev_ma / w_scale
    gain_n = gain_bar_per_ma * (w_scale / p_scale)
    return Regression(psi_p, psi_w, p_now_bar / p_scale - (pole * psi_p + gain_n * psi_w))


@dataclass(frozen=True)
class Covariance:
    """Symmetric 2x2 covariance ``[[p11, p12], [p12, p22]]``, stored as its three entries."""

    p11: ca.SX
    p12: ca.SX
    p22: ca.SX

    def times(self, reg: Regression) -> tuple[ca.SX, ca.SX]:
        """``P psi``."""
        return (self.p11 * reg.psi_p + self.p12 * reg.psi_w,
                self.p12 * reg.psi_p + self.p22 * reg.psi_w)

    def minus_outer(self, v1: ca.SX, v2: ca.SX, scale: ca.SX) -> Covariance:
        """``P - v v' / scale``: symmetric by construction (three entries, not four)."""
        return Covariance(self.p11 - v1 * v1 / scale, self.p12 - v1 * v2 / scale,
                          self.p22 - v2 * v2 / scale)


def bound_covariance(cov: Covariance, p_min: ca.SX, p_max: ca.SX) -> Covariance:
    """Keep the covariance positive definite and bounded: no blow-up, no collapse.

    The diagonal is clamped into ``[p_min, p_max]`` (weak excitation cannot wind it up,
    strong excitation cannot drive it to zero) and the correlation below
    :data:`CORRELATION_LIMIT`, which makes the matrix positive definite in any precision.
    """
    p11 = clamp(cov.p11, p_min, p_max)
    p22 = clamp(cov.p22, p_min, p_max)
    limit = CORRELATION_LIMIT * ca.sqrt(p11 * p22)
    return Covariance(p11, clamp(cov.p12, -limit, limit), p22)


def normalized_gradient(reg: Regression, gamma: ca.SX, eps_norm: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(4.14): ``Q = gamma / (psi'psi + eps)``."""
    step = gamma * reg.error_n / (reg.psi_p * reg.psi_p + reg.psi_w * reg.psi_w + eps_norm)
    return step * reg.psi_p, step * reg.psi_w


def unnormalized_gradient(reg: Regression, gamma: ca.SX) -> tuple[ca.SX, ca.SX]:
    """``Q = gamma`` (section 4.2.1)."""
    step = gamma * reg.error_n
    return step * reg.psi_p, step * reg.psi_w


def kalman_filter(reg: Regression, cov: Covariance, r1_pole: ca.SX, r1_gain: ca.SX,
                  r2: ca.SX) -> tuple[ca.SX, ca.SX, Covariance]:
    """(4.15)-(4.16): ``Q = P / (R2 + psi'P psi)``, ``P += R1 - P psi psi'P / (R2 + psi'P psi)``.

    ``R1 = diag(r1_pole, r1_gain)`` in full-scale units.
    """
    v1, v2 = cov.times(reg)
    scale = r2 + reg.psi_p * v1 + reg.psi_w * v2
    updated = cov.minus_outer(v1, v2, scale)
    updated = Covariance(updated.p11 + r1_pole, updated.p12, updated.p22 + r1_gain)
    return v1 / scale * reg.error_n, v2 / scale * reg.error_n, updated


def forgetting_factor(reg: Regression, cov: Covariance, lam: ca.SX
                      ) -> tuple[ca.SX, ca.SX, Covariance]:
    """(4.17)-(4.18): ``P = (P - P psi psi'P / (lambda + psi'P psi)) / lambda``, ``Q = P(k)``.

    ``P(k) psi`` equals ``P(k-1) psi / (lambda + psi'P psi)``, which is what is computed:
    one division fewer and no loss of the symmetric form.
    """
    v1, v2 = cov.times(reg)
    scale = lam + reg.psi_p * v1 + reg.psi_w * v2
    shrunk = cov.minus_outer(v1, v2, scale)
    updated = Covariance(shrunk.p11 / lam, shrunk.p12 / lam, shrunk.p22 / lam)
    return v1 / scale * reg.error_n, v2 / scale * reg.error_n, updated


@dataclass(frozen=True)
class ProjectionBox:
    """Bounds the estimate is projected into after every update (calibration inputs)."""

    pole_min: ca.SX
    pole_max: ca.SX
    gain_min_bar_per_ma: ca.SX
    gain_max_bar_per_ma: ca.SX


def apply_correction(pole: ca.SX, gain_bar_per_ma: ca.SX, d_pole: ca.SX, d_gain_n: ca.SX,
                     box: ProjectionBox | None, limits: Limits) -> tuple[ca.SX, ca.SX]:
    """The corrected estimate in physical units, projected into ``box``.

    ``box=None`` leaves it unprojected: for the estimator study only.
    """
    pole_new = pole + d_pole
    gain_new = gain_bar_per_ma + d_gain_n * (limits.p_max_bar / limits.u_max_ma)
    if box is None:
        return pole_new, gain_new
    return (clamp(pole_new, box.pole_min, box.pole_max),
            clamp(gain_new, box.gain_min_bar_per_ma, box.gain_max_bar_per_ma))
