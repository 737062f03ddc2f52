"""The static dead zone of the valve and its inverse (docs/requirements.md §2, thesis fig. 18)."""

from __future__ import annotations

import casadi as ca

from k2gen.symbolic.logic import select


def dead_zone(u_ma: ca.SX, u_dz_ma: ca.SX) -> ca.SX:
    """``w = max(0, u - u_dz)``: the part of the current that builds pressure, mA."""
    return ca.fmax(u_ma - u_dz_ma, 0.0)


def dead_zone_inverse(w_ma: ca.SX, u_dz_ma: ca.SX, u_max_ma: float) -> ca.SX:
    """Current that makes the valve deliver ``w``, mA, within [0, U_max].

    ``w <= 0`` closes the valve (0 mA) rather than holding it at the dead zone: a
    dead zone calibrated too high would otherwise leave a residual pressure.
    """
    return select(w_ma > 0.0, ca.fmin(w_ma + u_dz_ma, u_max_ma), 0.0)
