"""Where holds cycle on the standard envelope: the three-region model's fold at 21 bar.

The thesis's three-region model schedules its regions on the pressure. At a boundary the
two regions' static maps need different currents to hold the same pressure; where the
upper region needs less, no current holds the boundary itself when the regions switch
sharply (a plant's ``blend_width_bar`` near 0): the pressure leaves it on either side, and
a hold there becomes a relaxation cycle that only a fast (noisy) loop keeps small. This
module measures where the campaign's unstable holds are and prints the fold's numbers,
and, for a plant whose regions blend over a width, how fast the pressure leaves the fold
under the current that holds it there (:func:`hold_pole`).
"""

from __future__ import annotations

import functools
import math
from collections import Counter

from k2gen.actuator.model import THREE_REGION_MODEL, FirstOrderRegion, HammersteinModel
from k2gen.actuator.plant import blended, scaled_region
from k2gen.errors import K2GenError
from k2gen.symbolic.valve_fold import hold_current_ma

#: the plant blend widths the unstable holds at the fold are split by, bar
BLEND_EDGES_BAR = (0.5, 1.0)
#: the plant blend widths of the table of the hold's own pole, bar
POLE_WIDTHS_BAR = (0.05, 0.1, 0.25, 0.5, 1.0, 1.5, 2.0)


def _boundaries(model: HammersteinModel) -> list[tuple[float, float, float]]:
    """Each boundary of ``model``: its pressure, the hold current below and above it."""
    regions = model.regions
    return [(lower.p_upper_bar, hold_current_ma(lower, lower.p_upper_bar),
             hold_current_ma(upper, lower.p_upper_bar))
            for lower, upper in zip(regions[:-1], regions[1:], strict=True)]


def fold_sentences() -> list[str]:
    """Each boundary of the three-region model: the hold current on either side."""
    p_max = THREE_REGION_MODEL.limits.p_max_bar
    return [f"at {p:g} bar ({100 * p / p_max:.0f} % P_max) the lower region holds it with "
            f"{below:.0f} mA, the upper one with {above:.0f} mA"
            for p, below, above in _boundaries(THREE_REGION_MODEL)]


def fold_bar(model: HammersteinModel = THREE_REGION_MODEL) -> float:
    """The first boundary of ``model`` where the upper region holds it with less current.

    Examples
    --------
    >>> fold_bar()
    21.0

    """
    for p, below, above in _boundaries(model):
        if above < below:
            return p
    raise K2GenError("model", "a model whose regions fold at a boundary", model.name)


def hold_pole(regions: tuple[FirstOrderRegion, ...], p_bar: float, width_bar: float
              ) -> tuple[float, float]:
    """The hold of ``p_bar`` on a plant whose regions blend over ``width_bar``: current, pole.

    The current is the one that holds ``p_bar``; the pole, per sample, is that of the
    pressure around the hold with that current constant: ``p(k+1) = f(p(k))`` with the
    plant's own blend (:func:`k2gen.actuator.plant.blended`), ``f'`` at the hold by a
    central difference within the blend. A pole above 1 makes the hold an unstable
    equilibrium: while the pressure is within the blend (``width_bar / 2`` of a boundary)
    it moves away by that factor every sample, and only feedback faster than that holds it.
    ``width_bar`` must be above 0 (a sharp switch has no derivative at the boundary).

    Examples
    --------
    >>> r = FirstOrderRegion(u_dz_ma=400.0, pole=0.95, gain_bar_per_ma=0.005,
    ...                      p_upper_bar=float("inf"))
    >>> [round(v, 6) for v in hold_pole((r,), 20.0, 1.0)]
    [600.0, 0.95]

    """
    if not width_bar > 0.0:
        raise K2GenError("width_bar", "> 0 bar", width_bar)
    pole, gain, dz = blended(list(regions), p_bar, width_bar)
    u_ma = hold_current_ma(FirstOrderRegion(u_dz_ma=dz, pole=pole, gain_bar_per_ma=gain),
                           p_bar)

    def next_p(p: float) -> float:
        a, g, z = blended(list(regions), p, width_bar)
        return a * p + g * (u_ma - z)

    h = width_bar / 20.0
    return u_ma, (next_p(p_bar + h) - next_p(p_bar - h)) / (2.0 * h)


def stable_from_bar(model: HammersteinModel = THREE_REGION_MODEL) -> float:
    """The smallest blend width at which the hold of ``model``'s fold is stable, bar.

    By bisection on :func:`hold_pole` between 0.01 and 10 bar, to 1e-3 bar.

    Examples
    --------
    >>> round(stable_from_bar(), 2)
    1.15

    """
    p_bar, lo, hi = fold_bar(model), 0.01, 10.0
    while hi - lo > 1e-3:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if abs(hold_pole(model.regions, p_bar, mid)[1]) > 1.0 else (lo, mid)
    return hi


@functools.cache
def fold_level_pct(model: HammersteinModel = THREE_REGION_MODEL) -> int:
    """The campaign level whose hold sits on ``model``'s fold, % P_max.

    Examples
    --------
    >>> fold_level_pct()
    50

    """
    return round(100.0 * fold_bar(model) / model.limits.p_max_bar)


def at_fold(row: dict, model: HammersteinModel = THREE_REGION_MODEL) -> bool:
    """Whether a campaign row holds on ``model``'s fold: its base, at :func:`fold_level_pct`."""
    return row["base"] == model.name and row["level_pct"] == fold_level_pct(model)


@functools.cache
def fold_divergence_per_s(time_constant_factor: float, gain_factor: float,
                          dead_zone_factor: float, blend_width_bar: float,
                          model: HammersteinModel = THREE_REGION_MODEL) -> float:
    """How fast an envelope plant's pressure leaves the fold at a constant current, 1/s.

    Parameters
    ----------
    time_constant_factor, gain_factor, dead_zone_factor : float
        The plant's scale of every region, as :func:`plant_hold_unstable` takes them.
    blend_width_bar : float
        The plant's blend of its regions, bar.
    model : HammersteinModel
        The base model the plant perturbs.

    Returns
    -------
    float
        ``ln |pole| / Ts`` of :func:`hold_pole` on the plant's own regions at
        :func:`fold_bar`, linearized within the blend: positive for an unstable hold (the
        inverse of its e-fold time), negative for a stable one, infinite for a sharp switch
        (``blend_width_bar`` 0), which no current holds.

    Examples
    --------
    >>> round(fold_divergence_per_s(1.0, 1.0, 1.0, 0.25))
    130
    >>> fold_divergence_per_s(1.0, 1.0, 1.0, 2.0) < 0.0
    True

    """
    if not blend_width_bar > 0.0:
        return math.inf
    ts = model.limits.ts_s
    regions = tuple(scaled_region(r, time_constant_factor, gain_factor, dead_zone_factor, ts)
                    for r in model.regions)
    pole = abs(hold_pole(regions, fold_bar(model), blend_width_bar)[1])
    return math.log(pole) / ts if pole > 0.0 else -math.inf  # a pole of 0: gone in a sample


@functools.cache
def plant_hold_unstable(time_constant_factor: float, gain_factor: float,
                        dead_zone_factor: float, blend_width_bar: float,
                        model: HammersteinModel = THREE_REGION_MODEL) -> bool:
    """Whether an envelope plant of ``model`` cannot hold the fold's pressure still.

    Parameters
    ----------
    time_constant_factor, gain_factor, dead_zone_factor : float
        The plant's scale of every region (docs/requirements.md §7), at the start of its run
        (its slow drift and its hysteresis aside).
    blend_width_bar : float
        The plant's blend of its regions; 0 is a sharp switch, which no current holds.
    model : HammersteinModel
        The base model the plant perturbs.

    Returns
    -------
    bool
        True when :func:`hold_pole` of the plant's own regions is above 1 at
        :func:`fold_bar`: an unstable equilibrium of the plant, held only by feedback.

    Examples
    --------
    >>> plant_hold_unstable(1.0, 1.0, 1.0, 0.5), plant_hold_unstable(1.0, 1.0, 1.0, 2.0)
    (True, False)

    """
    return fold_divergence_per_s(time_constant_factor, gain_factor, dead_zone_factor,
                                 blend_width_bar, model) > 0.0


def hold_pole_lines(model: HammersteinModel = THREE_REGION_MODEL) -> list[str]:
    """The hold at ``model``'s fold per plant blend width: current, pole, e-fold time."""
    p_bar, ts_s = fold_bar(model), model.limits.ts_s
    lines = ["| plant blend width bar | current that holds it mA | pole per sample "
             "| the pressure leaves it by e in (within the blend) |",
             "|---|---|---|---|"]
    for width in POLE_WIDTHS_BAR:
        u_ma, pole = hold_pole(model.regions, p_bar, width)
        leaves = (f"{ts_s / math.log(abs(pole)) * 1e3:.3g} ms" if abs(pole) > 1.0
                  else "- (stable)")
        lines.append(f"| {width:g} | {u_ma:.1f} | {pole:.4f} | {leaves} |")
    return lines


def _band(width_bar: float) -> str:
    lo = 0.0
    for edge in BLEND_EDGES_BAR:
        if width_bar < edge:
            return f"{lo:g}-{edge:g} bar"
        lo = edge
    return f">= {lo:g} bar"


def fold_lines(rows_by_prefix: dict[str, list[dict]]) -> list[str]:
    """Unstable holds of the standard runs by base and level, and at 50 % by blend width."""
    keys = sorted({(r["base"], r["level_pct"]) for rows in rows_by_prefix.values()
                   for r in rows})
    bands = [_band(w) for w in (0.0, *BLEND_EDGES_BAR)]
    lines = ["| controller | " + " | ".join(f"{b} {lv} %" for b, lv in keys)
             + f" | {THREE_REGION_MODEL.name} {fold_level_pct()} %, plant blend "
             + " / ".join(bands) + " |",
             "|---|" + "---|" * (len(keys) + 1)]
    for prefix, rows in rows_by_prefix.items():
        reach = [r for r in rows if r["reachable"]]
        total = Counter((r["base"], r["level_pct"]) for r in reach)
        bad = Counter((r["base"], r["level_pct"]) for r in reach if not r["stable"])
        held_at_fold = [r for r in reach if at_fold(r)]
        by_band = [[r for r in held_at_fold if _band(r["blend_width_bar"]) == b]
                   for b in bands]
        cells = [f"{bad[k]}/{total[k]}" for k in keys]
        fold = " / ".join(f"{sum(not r['stable'] for r in rs)}/{len(rs)}" for rs in by_band)
        lines.append(f"| {prefix} | " + " | ".join(cells) + f" | {fold} |")
    return lines
