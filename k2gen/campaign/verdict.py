"""The pass criteria of docs/requirements.md §7, §8 and §9, with each plant's time-optimal figures.

§7's (:func:`passes`, from :mod:`k2gen.sil.criterion`, which the SIL's verdict uses too:
overshoot, steady error, rise and settling against the plant's own time-optimal figures) is
the ``passed`` column of a campaign; §8 adds the hold's
stability (:func:`stable`) and the recovery from a leak change (:func:`leak_recovered`),
§9 the command activity (:func:`quiet`). Each is a column of its own.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from k2gen.actuator.batch_plant import BatchPlant
from k2gen.actuator.envelope import EnvelopeSample
from k2gen.actuator.plant import Perturbations
from k2gen.sil.criterion import (
    ESS_MAX_PCT_PMAX,
    OVERSHOOT_MAX_PCT,
    REACH_MARGIN,
    REQUIRED_MS,
    Limits,
    limits_from_response,
    passes,
)
from k2gen.sil.metrics import (
    LEAK_RECOVERY_S,
    HoldMetrics,
    du_limit_ma,
    hold_p2p_limit_bar,
)

RUN_S = 1.5
__all__ = ["ESS_MAX_PCT_PMAX", "OVERSHOOT_MAX_PCT", "REACH_MARGIN", "REQUIRED_MS", "RUN_S",
           "Limits", "leak_recovered", "limits_from_response", "passes", "quiet", "stable",
           "time_optimal"]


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
    return [[limits_from_response(p[:, i], level, ts_s) for level in levels_bar]
            for i in range(len(samples))]


def stable(hold: HoldMetrics, pert: Perturbations) -> bool:
    """docs/requirements.md §8: no limit cycle, the hold's peak-to-peak within the noise band."""
    return bool(hold.p2p_bar <= hold_p2p_limit_bar(pert.noise_sigma_bar, pert.quant_step_bar))


def quiet(hold: HoldMetrics, pert: Perturbations) -> bool:
    """docs/requirements.md §9: the hold's RMS command change within its limit at its noise."""
    return bool(hold.du_rms_ma <= du_limit_ma(pert.noise_sigma_bar))


def leak_recovered(recovery_ms: float) -> bool:
    """docs/requirements.md §8: back in the 5 % band within 120 ms of a leak change (NaN: none)."""
    return bool(math.isnan(recovery_ms) or recovery_ms <= LEAK_RECOVERY_S * 1e3)
