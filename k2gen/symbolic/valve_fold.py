"""Where the valve model folds: a region boundary no current holds on a sharp valve.

At a boundary ``p_b`` between region ``j`` and the one above, each region's static map
needs the current ``u_dz + p_b (1 - pole) / gain`` to hold ``p_b``. Where the upper region
needs less than the lower one, a current in between moves the pressure away from the
boundary on either side: a valve whose regions switch sharply cannot be held there by any
current, only by a fast loop (docs/hydraulics.md, the three-region model at 21 bar). The
model's own blend hides this, so it is read from the identified regions themselves.
"""

from __future__ import annotations

import casadi as ca

from k2gen.actuator.model import FirstOrderRegion
from k2gen.symbolic.logic import both
from k2gen.symbolic.valve_bank import Region, Which


def hold_current_ma(region: Region | FirstOrderRegion, p_bar: ca.SX | float) -> ca.SX | float:
    """The current that holds ``p_bar`` on ``region``'s static map, mA.

    The same arithmetic for the generated law (``Region``, symbolic) and for a study of a
    plant (``FirstOrderRegion``, numbers: :mod:`k2gen.studies.hydraulics_fold`).

    Examples
    --------
    >>> r = FirstOrderRegion(u_dz_ma=400.0, pole=0.95, gain_bar_per_ma=0.005,
    ...                      p_upper_bar=float("inf"))
    >>> round(hold_current_ma(r, 20.0), 6)
    600.0

    """
    return region.u_dz_ma + (1.0 - region.pole) * p_bar / region.gain_bar_per_ma


def near_fold(bases: tuple[tuple[Region, ...], ...], hypothesis: Which, p_bar: ca.SX,
              band_bar: ca.SX) -> ca.SX:
    """1 when ``p_bar`` is within ``band_bar`` of a folding boundary of the base in use.

    ``bases`` are the identified regions (no estimator correction: the fold is the valve's),
    ``hypothesis`` the bank's hypothesis in use, which names the base.

    Examples
    --------
    >>> low = Region(ca.SX(367.69), ca.SX(0.9711), ca.SX(0.001635), ca.SX(21.0))
    >>> high = Region(ca.SX(421.179), ca.SX(0.9513), ca.SX(0.003533), None)
    >>> one = Which([], [], [])
    >>> [float(near_fold(((low, high),), one, ca.SX(p), ca.SX(1.5))) for p in (20.0, 23.0)]
    [1.0, 0.0]

    """
    per_base = []
    for regions in bases:
        near = ca.SX(0.0)
        for lower, upper in zip(regions[:-1], regions[1:], strict=True):
            boundary = lower.p_upper_bar
            folds = hold_current_ma(upper, boundary) < hold_current_ma(lower, boundary)
            close = ca.fabs(p_bar - boundary) < band_bar
            near = ca.fmax(near, both(folds, close))
        per_base.append(near)
    return hypothesis.of_base(per_base)
