"""Recursive estimators of the first-order model ``p(k) = pole*p(k-1) + gain*w(k-1)``.

The regressor is scaled to full-scale units (``p / P_max``, ``w / U_max``) so that both
parameters learn at comparable rates: in physical units the current (hundreds of mA)
would dominate the norm and the pole would hardly move.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from k2gen.model import Limits
from k2gen.symbolic.logic import both, clamp, select


@dataclass(frozen=True)
class ModelEstimate:
    """Symbolic estimate of the first-order model and the one-step prediction error."""

    pole: ca.SX
    gain_bar_per_ma: ca.SX
    error_bar: ca.SX


@dataclass(frozen=True)
class ProjectionBox:
    """Bounds the estimate is projected into after every update (calibration inputs)."""

    pole_min: ca.SX
    pole_max: ca.SX
    gain_min_bar_per_ma: ca.SX
    gain_max_bar_per_ma: ca.SX


def normalized_gradient(
    pole: ca.SX,
    gain_bar_per_ma: ca.SX,
    p_prev_bar: ca.SX,
    w_prev_ma: ca.SX,
    p_now_bar: ca.SX,
    may_learn: ca.SX,
    gamma: ca.SX,
    eps_norm: ca.SX,
    deadband_bar: ca.SX,
    box: ProjectionBox,
    limits: Limits,
) -> ModelEstimate:
    """Normalized-gradient update (thesis 4.12, 4.14) with projection and a dead band.

    ``theta += gamma * psi * e / (psi'psi + eps)``, then each parameter is clamped
    into ``box``. Nothing is learned when ``may_learn`` is 0 (a rejected
    measurement now or at the previous sample) or when ``|e|`` is within the dead
    band (sensor noise alone must not move the estimate: no drift, no bursting).
    """
    p_scale, w_scale = limits.p_max_bar, limits.u_max_ma
    psi_p = p_prev_bar / p_scale
    psi_w = w_prev_ma / w_scale
    gain_n = gain_bar_per_ma * (w_scale / p_scale)
    error_n = p_now_bar / p_scale - (pole * psi_p + gain_n * psi_w)
    learn = both(may_learn, ca.fabs(error_n) * p_scale > deadband_bar)
    step = gamma * error_n / (psi_p * psi_p + psi_w * psi_w + eps_norm)
    pole_new = clamp(pole + step * psi_p, box.pole_min, box.pole_max)
    gain_new = clamp(gain_bar_per_ma + step * psi_w * (p_scale / w_scale),
                     box.gain_min_bar_per_ma, box.gain_max_bar_per_ma)
    # a select, not a 0/1 factor: the C compiler then skips the update when not learning
    return ModelEstimate(
        pole=select(learn, pole_new, pole),
        gain_bar_per_ma=select(learn, gain_new, gain_bar_per_ma),
        error_bar=may_learn * (error_n * p_scale),
    )
