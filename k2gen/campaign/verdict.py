"""The pass criteria of docs/requirements.md §7, §8 and §9, with each plant's time-optimal figures.

§7's (:func:`passes`: overshoot, steady error, rise and settling against the plant's
own time-optimal figures) is the ``passed`` column of a campaign; §8 adds the hold's
stability (:func:`stable`) and the recovery from a leak change (:func:`leak_recovered`),
§9 the command activity (:func:`quiet`). Each is a column of its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from k2gen.actuator.batch_plant import BatchPlant
from k2gen.actuator.envelope import EnvelopeSample
from k2gen.actuator.plant import Perturbations
from k2gen.sil.metrics import (
    LEAK_RECOVERY_S,
    HoldMetrics,
    StepMetrics,
    du_limit_ma,
    hold_p2p_limit_bar,
)

RUN_S = 1.5
OVERSHOOT_MAX_PCT = 10.0
ESS_MAX_PCT_PMAX = 0.5
REQUIRED_MS = 120.0
#: a level the plant cannot hold with this margin at U_max is out of reach (reported only)
REACH_MARGIN = 1.05


@dataclass(frozen=True)
class Limits:
    """What one perturbed plant can do at one level, at best (U_max from rest)."""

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


def time_optimal(samples: list[EnvelopeSample], levels_bar: list[float], ts_s: float
                 ) -> list[list[Limits]]:
    """Per sample and level: the plant at U_max from rest.

    The same plant as the closed loop's (delay, lag, drift and §8's hydraulics
    included: the fill, the flow limit, the line, the leak), read without its sensor.
    """
    quiet = [(s.model, replace(s.pert, noise_sigma_bar=0.0, quant_step_bar=0.0))
             for s in samples]
    plant = BatchPlant(quiet)
    n = int(round(RUN_S / ts_s))
    p = np.empty((n + 1, len(samples)))
    p[0] = plant.p_bar
    u = np.full(len(samples), plant.u_max_ma)
    for k in range(n):
        plant.step(u)
        p[k + 1] = plant.p_bar
    out = []
    for i in range(len(samples)):
        row = []
        for level in levels_bar:
            i10 = np.flatnonzero(p[:, i] >= 0.1 * level)
            i90 = np.flatnonzero(p[:, i] >= 0.9 * level)
            rise = (i90[0] - i10[0]) * ts_s * 1e3 if len(i90) else math.inf
            t90 = i90[0] * ts_s * 1e3 if len(i90) else math.inf
            row.append(Limits(rise, t90, bool(p[-1, i] >= REACH_MARGIN * level)))
        out.append(row)
    return out


def passes(m: StepMetrics, limits: Limits) -> bool:
    """docs/requirements.md §7: overshoot, steady-state error, rise and settling vs the plant."""
    return bool(m.overshoot_pct <= OVERSHOOT_MAX_PCT and m.ess_pct_pmax <= ESS_MAX_PCT_PMAX
                and m.rise_ms <= limits.rise_limit_ms
                and m.settle_ms <= limits.settle_limit_ms)


def stable(hold: HoldMetrics, pert: Perturbations) -> bool:
    """docs/requirements.md §8: no limit cycle, the hold's peak-to-peak within the noise band."""
    return bool(hold.p2p_bar <= hold_p2p_limit_bar(pert.noise_sigma_bar, pert.quant_step_bar))


def quiet(hold: HoldMetrics, pert: Perturbations) -> bool:
    """docs/requirements.md §9: the hold's RMS command change within its limit at its noise."""
    return bool(hold.du_rms_ma <= du_limit_ma(pert.noise_sigma_bar))


def leak_recovered(recovery_ms: float) -> bool:
    """docs/requirements.md §8: back in the 5 % band within 120 ms of a leak change (NaN: none)."""
    return bool(math.isnan(recovery_ms) or recovery_ms <= LEAK_RECOVERY_S * 1e3)
