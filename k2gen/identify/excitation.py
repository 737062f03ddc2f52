"""Current profiles for identification on a test bench, and logs made from reference plants.

The thesis identified its models from CRF's data: current steps and a slow ramp (section
3.1). ``random_staircase`` adds levels drawn at random, so that every pressure region is
crossed in both directions with different step sizes.
"""

from __future__ import annotations

import numpy as np

from k2gen.actuator.plant import Plant
from k2gen.identify.logs import ActuatorLog, log_from_arrays


def current_steps(ts_s: float, u_max_ma: float = 1000.0, hold_s: float = 0.5) -> np.ndarray:
    """Steps of the current from 0 up to ``u_max`` and back, each held ``hold_s``, mA."""
    fractions = [0.0, 0.45, 0.0, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 0.55, 0.0, 0.65, 0.42, 0.85,
                 0.0]
    return np.repeat(np.asarray(fractions) * u_max_ma, int(round(hold_s / ts_s)))


def current_ramp(ts_s: float, u_max_ma: float = 1000.0, ramp_s: float = 4.0) -> np.ndarray:
    """A slow ramp of the current from 0 to ``u_max`` and back, mA."""
    n = int(round(ramp_s / ts_s))
    return np.concatenate([np.linspace(0.0, u_max_ma, n), np.linspace(u_max_ma, 0.0, n)])


def random_staircase(ts_s: float, u_max_ma: float = 1000.0, n_levels: int = 24,
                     seed: int = 0) -> np.ndarray:
    """Random current levels between 30 % and 100 % of ``u_max``, each 0.15-0.4 s, mA."""
    rng = np.random.default_rng(seed)
    levels = rng.uniform(0.3, 1.0, n_levels) * u_max_ma
    levels[::4] = 0.0  # back to rest now and then: the decay shows the pole without input
    holds = rng.uniform(0.15, 0.4, n_levels)
    return np.concatenate([np.full(int(round(h / ts_s)), lv) for lv, h in zip(levels, holds,
                                                                              strict=True)])


def plant_log(plant: Plant, u_ma: np.ndarray, source: str = "plant") -> ActuatorLog:
    """Run ``plant`` open loop on ``u_ma`` and log it as a bench would (measured pressure)."""
    plant.reset()
    p_meas = np.empty(len(u_ma))
    for k, u in enumerate(u_ma):
        p_meas[k] = plant.measure()
        plant.step(float(u))
    ts_s = plant.model.limits.ts_s
    return log_from_arrays(source, np.arange(len(u_ma)) * ts_s, u_ma, p_meas,
                           plant.model.limits.u_max_ma)


