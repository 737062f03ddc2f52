"""The input guards of the C contract: plausible measurement, clamped reference."""

from __future__ import annotations

import casadi as ca

from k2gen.symbolic.logic import in_range, select


def measurement_ok(p_meas: ca.SX, p_min_bar: ca.SX, p_max_bar: ca.SX) -> ca.SX:
    """1 when the measurement is finite and plausible, else 0 (status bit 0).

    A NaN fails both comparisons and an infinity fails one of them, so no
    separate finiteness test is needed.
    """
    return in_range(p_meas, p_min_bar, p_max_bar)


def guarded_reference(p_ref: ca.SX, r_prev_bar: ca.SX, p_max_bar: float) -> tuple[ca.SX, ca.SX]:
    """The reference the law may use, and 1 when it passed unchanged (else status bit 1).

    In [0, P_max] it passes unchanged; above (``+Inf`` too) it is clamped to P_max,
    below (``-Inf`` too) to 0; a NaN keeps the last reference used.
    """
    ok = in_range(p_ref, 0.0, p_max_bar)
    out_of_range = select(p_ref > p_max_bar, p_max_bar, select(p_ref < 0.0, 0.0, r_prev_bar))
    return select(ok, p_ref, out_of_range), ok
