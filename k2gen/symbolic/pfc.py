"""The move of a one-move predictive law with a coincidence horizon (Richalet's PFC).

MPC with one move held over the horizon and the cost at a single coincidence point
``H`` samples after the move starts to act: the predicted pressure there must lie on a
first-order reference trajectory from the predicted pressure now,

    p(k+H) = r - lambda^H (r - p_pred).

The model is the first-order one of the bank, frozen at the predicted pressure, with the
current lag in front: with the move ``u`` held,

    i(j+1) = c i(j) + (1 - c) u,     p(j+1) = a p(j) + g (i(j+1) - z) + bias,

so ``p(k+H)`` is affine in ``u``: a free part (``u = 0``) plus ``u`` times the forced step
response, and the move is one division. Then the saturation to ``[0, U_max]``. The
model is linear below the dead zone too, so a pressure above the trajectory drives the
move below it, down to 0 mA when it must fall fast: no separate closing rule, and the
command stays continuous in the measurement (a jump from the dead zone to 0 mA would
make float32 and float64 part ways on rounding). With ``H = 1`` and no lag this is the dead-beat
one-step law; a horizon of a few samples and ``lambda`` near 0.7 keep it fast where the
valve saturates anyway and gentle where a delay or a lag the bank did not quite catch
would make a dead-beat move overshoot.
"""

from __future__ import annotations

import casadi as ca

from k2gen.symbolic.logic import clamp
from k2gen.symbolic.valve_bank import Local


def coincidence_move(loc: Local, lag_pole: ca.SX, bias_bar: ca.SX, p_bar: ca.SX,
                     current_ma: ca.SX, r_bar: ca.SX, decay_h: ca.SX, horizon: int,
                     u_prev_ma: ca.SX, move_weight: ca.SX, u_max_ma: float) -> ca.SX:
    """The valve current, mA: the move that puts ``p(k+H)`` on the reference trajectory.

    ``decay_h`` is ``lambda^H``, from the calibration. ``move_weight`` (bar^2/mA^2)
    penalises the change from ``u_prev_ma``: the minimum of
    ``(target - p(k+H))^2 + move_weight (u - u_prev)^2``, so sensor noise reaches the
    valve attenuated where the model's gain is small (0 gives the exact coincidence).
    """
    free_p, free_i, forced_p, forced_i = p_bar, current_ma, 0.0, 0.0
    c = lag_pole
    for _ in range(horizon):
        free_i = c * free_i
        forced_i = c * forced_i + (1.0 - c)
        free_p = loc.pole * free_p + loc.gain * (free_i - loc.u_dz) + bias_bar
        forced_p = loc.pole * forced_p + loc.gain * forced_i
    target = r_bar - decay_h * (r_bar - p_bar)
    u_free = (forced_p * (target - free_p) + move_weight * u_prev_ma) / (
        forced_p * forced_p + move_weight)
    return clamp(u_free, 0.0, u_max_ma)
