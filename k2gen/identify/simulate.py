"""The model file's plant (docs/model-file.md §1) simulated over a whole current record, compiled.

Identification evaluates the simulation error thousands of times, so the loop is compiled
by numba. It is the same arithmetic, in the same order, as :class:`k2gen.actuator.plant.Plant`
without perturbations (a test holds the two equal to 1e-12 bar).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from k2gen.actuator.model import HammersteinModel


@njit(cache=True)
def _simulate(u_ma, p0_bar, delay, lag_pole, upper_bar, u_dz_ma, pole, gain):  # noqa: PLR0913
    n = u_ma.shape[0]
    p_out = np.empty(n)
    p = p0_bar
    i_ma = 0.0
    n_regions = upper_bar.shape[0]
    for k in range(n):
        p_out[k] = p
        u = u_ma[k - delay] if k >= delay else 0.0
        i_ma = lag_pole * i_ma + (1.0 - lag_pole) * u  # = u exactly when lag_pole is 0
        r = n_regions - 1
        for j in range(n_regions):
            if p < upper_bar[j]:
                r = j
                break
        w = i_ma - u_dz_ma[r]
        if w < 0.0:
            w = 0.0
        p = pole[r] * p + gain[r] * w
    return p_out


def simulate_arrays(u_ma: np.ndarray, p0_bar: float, delay_samples: int, lag_pole: float,
                    upper_bar: np.ndarray, u_dz_ma: np.ndarray, pole: np.ndarray,
                    gain: np.ndarray) -> np.ndarray:
    """Pressure ``p(k)`` for the currents ``u(k)``, from ``p(0) = p0_bar``, at rest before.

    ``p(k)`` is the pressure before ``u(k)`` acts, as a log records it.
    """
    return _simulate(np.ascontiguousarray(u_ma, dtype=np.float64), float(p0_bar),
                     int(delay_samples), float(lag_pole),
                     np.ascontiguousarray(upper_bar, dtype=np.float64),
                     np.ascontiguousarray(u_dz_ma, dtype=np.float64),
                     np.ascontiguousarray(pole, dtype=np.float64),
                     np.ascontiguousarray(gain, dtype=np.float64))


def simulate_model(model: HammersteinModel, u_ma: np.ndarray, p0_bar: float = 0.0) -> np.ndarray:
    """The pressure of ``model`` (its delay and lag included) for the current record ``u_ma``.

    Examples
    --------
    >>> from k2gen.actuator.model import SINGLE_MODEL
    >>> round(float(simulate_model(SINGLE_MODEL, np.full(3, 1000.0))[2]), 4)
    0.5078

    """
    regs = model.regions
    return simulate_arrays(u_ma, p0_bar, model.delay_samples, model.lag_pole,
                           np.array([r.p_upper_bar for r in regs]),
                           np.array([r.u_dz_ma for r in regs]),
                           np.array([r.pole for r in regs]),
                           np.array([r.gain_bar_per_ma for r in regs]))


def lag_pole_of(lag_s: float, ts_s: float) -> float:
    """``exp(-ts_s / lag_s)``, 0 for no lag."""
    return math.exp(-ts_s / lag_s) if lag_s > 0.0 else 0.0
