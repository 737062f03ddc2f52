"""One-step MPC on the estimated model: the explicit saturated solution of (2.26).

With ``Hp = Hc = 1`` the cost is

    J(w) = Q_p (r - p1)^2 + Q_int q1^2 + R w^2,   p1 = pole*p + gain*w,
    q1 = q + Ts (r - p1),

where ``q`` is the integral of the measured error (2.30) and ``q1`` its predicted
value after the move (*defined here*: with the integral of (2.30) alone, a
one-sample horizon could not see ``w``). Setting dJ/dw = 0 gives

    w* = gain ((Q_p + Q_int Ts^2)(r - pole p) + Q_int Ts q)
         / (gain^2 (Q_p + Q_int Ts^2) + R),

then the saturation to [0, w_max]. The integral is frozen while the move is
saturated (conditional integration: no wind-up) and clamped to +-q_max.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from k2gen.symbolic.logic import clamp, in_range


@dataclass(frozen=True)
class OneStepMove:
    """The saturated move and whether the unsaturated optimum was inside the bounds."""

    w_ma: ca.SX
    unsaturated: ca.SX


def one_step_move(
    pole: ca.SX,
    gain_bar_per_ma: ca.SX,
    p_bar: ca.SX,
    r_bar: ca.SX,
    q_bar_s: ca.SX,
    q_p: ca.SX,
    q_int: ca.SX,
    r_w: ca.SX,
    w_max_ma: ca.SX,
    ts_s: float,
) -> OneStepMove:
    """Explicit saturated one-step MPC move on the virtual input ``w``, mA."""
    q_p_eff = q_p + q_int * (ts_s * ts_s)
    numerator = gain_bar_per_ma * (q_p_eff * (r_bar - pole * p_bar) + q_int * ts_s * q_bar_s)
    w_free = numerator / (gain_bar_per_ma * gain_bar_per_ma * q_p_eff + r_w)
    return OneStepMove(
        w_ma=clamp(w_free, 0.0, w_max_ma),
        unsaturated=in_range(w_free, 0.0, w_max_ma),
    )
