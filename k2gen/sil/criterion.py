"""The pass criterion of one step (docs/requirements.md §3, §7): the SIL's and the campaign's.

A step passes when its overshoot, steady-state error, rise and settling are within their
bounds, the rise and settling bounds widened to what *that* plant can do at best
(:class:`Limits`, from the plant at U_max from rest). :func:`passes` is the verdict,
:func:`failure_reason` says which bound a failing step missed. The campaign
(:mod:`k2gen.campaign.verdict`) judges with the same functions, on many plants at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from k2gen.actuator.plant import Plant
from k2gen.sil.metrics import StepMetrics

OVERSHOOT_MAX_PCT = 10.0
ESS_MAX_PCT_PMAX = 0.5
REQUIRED_MS = 120.0
#: a level the plant cannot hold with this margin at U_max is out of reach (reported only)
REACH_MARGIN = 1.05
#: how long a plant is driven at U_max to find its limits, s
LIMIT_RUN_S = 1.5


@dataclass(frozen=True)
class Limits:
    """What one plant can do at one level, at best (U_max from rest)."""

    optimal_rise_ms: float
    optimal_t90_ms: float
    reachable: bool

    @property
    def rise_limit_ms(self) -> float:
        """The rise the criterion allows: max(120 ms, 1.5 x the time-optimal rise)."""
        return max(REQUIRED_MS, 1.5 * self.optimal_rise_ms)

    @property
    def settle_limit_ms(self) -> float:
        """The settling the criterion allows: max(120 ms, 2 x the time to 90 % at U_max)."""
        return max(REQUIRED_MS, 2.0 * self.optimal_t90_ms)


def limits_from_response(p_bar, level_bar: float, ts_s: float) -> Limits:
    """The :class:`Limits` at ``level_bar`` from a pressure response at U_max from rest."""
    p_bar = np.asarray(p_bar, dtype=float)
    i10 = np.flatnonzero(p_bar >= 0.1 * level_bar)
    i90 = np.flatnonzero(p_bar >= 0.9 * level_bar)
    rise = (i90[0] - i10[0]) * ts_s * 1e3 if len(i90) else math.inf
    t90 = i90[0] * ts_s * 1e3 if len(i90) else math.inf
    return Limits(float(rise), float(t90), bool(p_bar[-1] >= REACH_MARGIN * level_bar))


def plant_limits(plant: Plant, level_bar: float) -> Limits:
    """The :class:`Limits` of ``plant`` (its true pressure, every effect included) at a level."""
    plant.reset()
    u_max, ts = plant.model.limits.u_max_ma, plant.model.limits.ts_s
    p = [plant.p_bar]
    for _ in range(int(round(LIMIT_RUN_S / ts))):
        plant.step(u_max)
        p.append(plant.p_bar)
    plant.reset()
    return limits_from_response(p, level_bar, ts)


def passes(m: StepMetrics, limits: Limits) -> bool:
    """docs/requirements.md §7: overshoot, steady-state error, rise and settling vs the plant."""
    return bool(m.overshoot_pct <= OVERSHOOT_MAX_PCT and m.ess_pct_pmax <= ESS_MAX_PCT_PMAX
                and m.rise_ms <= limits.rise_limit_ms
                and m.settle_ms <= limits.settle_limit_ms)


def failure_reason(m: StepMetrics, limits: Limits) -> str:
    """Why a step fails :func:`passes`, every bound it misses ("" when it passes).

    Examples
    --------
    >>> m = StepMetrics(0.0, 10.0, 12.0, 90.0, 300.0, 0.1)
    >>> failure_reason(m, Limits(40.0, 100.0, True))
    'overshoot 12.0 % > 10 %; settling 300 ms > 200 ms'

    """
    out = []
    if not m.overshoot_pct <= OVERSHOOT_MAX_PCT:
        out.append(f"overshoot {m.overshoot_pct:.1f} % > {OVERSHOOT_MAX_PCT:g} %")
    if not m.ess_pct_pmax <= ESS_MAX_PCT_PMAX:
        out.append(f"steady error {m.ess_pct_pmax:.3f} % P_max > {ESS_MAX_PCT_PMAX:g} %")
    if not m.rise_ms <= limits.rise_limit_ms:
        out.append("never reaches 90 %" if math.isnan(m.rise_ms)
                   else f"rise {m.rise_ms:.0f} ms > {limits.rise_limit_ms:.0f} ms")
    if not m.settle_ms <= limits.settle_limit_ms:
        out.append("never settles in the 5 % band" if math.isnan(m.settle_ms)
                   else f"settling {m.settle_ms:.0f} ms > {limits.settle_limit_ms:.0f} ms")
    return "; ".join(out)
