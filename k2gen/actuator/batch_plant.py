"""B reference plants at once, in numpy: :class:`k2gen.actuator.plant.Plant` vectorised.

Each instance has its own model and perturbations and follows the same arithmetic, in the
same order, as a :class:`Plant`: a test holds every instance to its scalar twin within
1e-12 bar, sample for sample, on every perturbation of docs/requirements.md §7. Models with fewer
regions are padded with copies of their last region, which changes nothing: a copy is never
chosen below an unbounded boundary, and blends into itself.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from k2gen.actuator.model import HammersteinModel
from k2gen.actuator.plant import DRIFT_S, Perturbations
from k2gen.errors import K2GenError

#: noise samples drawn per instance at a time (the stream is the scalar plant's)
NOISE_BLOCK = 4096


class BatchPlant:
    """``len(plants)`` Hammerstein plants with perturbations, stepped together.

    Parameters
    ----------
    plants : sequence of (HammersteinModel, Perturbations)
        One entry per instance. All must share ``ts_s`` and ``u_max_ma``.

    """

    def __init__(self, plants: Sequence[tuple[HammersteinModel, Perturbations]]) -> None:
        if not plants:
            raise K2GenError("plants", "at least one", 0)
        self.models = [m for m, _ in plants]
        self.perts = [p for _, p in plants]
        limits = {(m.limits.ts_s, m.limits.u_max_ma) for m in self.models}
        if len(limits) != 1:
            raise K2GenError("plants", "one ts_s and one u_max_ma for the whole batch",
                             sorted(limits))
        self.ts_s, self.u_max_ma = limits.pop()
        self.n = len(plants)
        n_reg = max(len(m.regions) for m in self.models)
        # padded: a copy of the last region, unbounded, as often as needed
        regions = [list(m.regions) + [m.regions[-1]] * (n_reg - len(m.regions))
                   for m in self.models]
        self._pole0 = np.array([[r.pole for r in rs] for rs in regions])
        self._gain0 = np.array([[r.gain_bar_per_ma for r in rs] for rs in regions])
        self._dz0 = np.array([[r.u_dz_ma for r in rs] for rs in regions])
        self._upper = np.array([[r.p_upper_bar for r in rs] for rs in regions])
        self._tau0 = -self.ts_s / np.log(self._pole0)
        self._steady0 = self._gain0 / (1.0 - self._pole0)

        def col(name: str) -> np.ndarray:
            return np.array([float(getattr(p, name)) for p in self.perts])[:, None]

        self._tcf, self._gf, self._dzf = (col("time_constant_factor"), col("gain_factor"),
                                          col("dead_zone_factor"))
        self._drift_tau, self._drift_gain = (col("drift_time_constant_frac"),
                                             col("drift_gain_frac"))
        self._drifting = bool(np.any(self._drift_tau) or np.any(self._drift_gain))
        self._blend = col("blend_width_bar")[:, 0]
        self._sigma, self._quant = col("noise_sigma_bar")[:, 0], col("quant_step_bar")[:, 0]
        self._half_band = 0.5 * col("hysteresis_ma")[:, 0]
        lag = col("current_lag_s")[:, 0]
        with np.errstate(divide="ignore"):
            self._lag_pole = np.where(lag > 0.0, np.exp(-self.ts_s / np.where(lag > 0, lag, 1)),
                                      0.0)
        self._model_lag_pole = np.array([m.lag_pole for m in self.models])
        self._delay = np.array([m.delay_samples + p.delay_samples
                                for m, p in zip(self.models, self.perts, strict=True)])
        self._ring = int(self._delay.max()) + 1
        self._rows = np.arange(self.n)
        self.reset()

    def reset(self) -> None:
        """Every instance at 0 bar with the valve closed, its noise stream restarted."""
        self.p_bar = np.zeros(self.n)
        self._queue = np.zeros((self.n, self._ring))
        self._i_model = np.zeros(self.n)
        self._i_lagged = np.zeros(self.n)
        self._i_valve = np.zeros(self.n)
        self._k = 0
        self._rngs = [np.random.default_rng(p.seed) for p in self.perts]
        self._noise = np.zeros((self.n, 0))
        self._draws = 0  # measurements taken (each noisy instance draws one per measure)
        self._params = self._scaled(self._tcf, self._gf)

    def _scaled(self, tcf: np.ndarray, gf: np.ndarray) -> tuple[np.ndarray, ...]:
        pole = np.exp(-self.ts_s / (self._tau0 * tcf))
        return pole, self._steady0 * gf * (1.0 - pole), self._dz0 * self._dzf

    def measure(self) -> np.ndarray:
        """The sensor readings of the present pressures, bar (noise, then quantization)."""
        j = self._draws % NOISE_BLOCK
        if j == 0:
            self._noise = np.stack([rng.standard_normal(NOISE_BLOCK) if s else
                                    np.zeros(NOISE_BLOCK)
                                    for rng, s in zip(self._rngs, self._sigma, strict=True)])
        self._draws += 1
        p = np.where(self._sigma != 0.0, self.p_bar + self._sigma * self._noise[:, j],
                     self.p_bar)
        with np.errstate(divide="ignore", invalid="ignore"):
            quantized = self._quant * np.round(p / self._quant)
        return np.where(self._quant != 0.0, quantized, p)

    def _pole_gain_dz(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._drifting:
            frac = min(self._k * self.ts_s, DRIFT_S) / DRIFT_S
            pole, gain, dz = self._scaled(self._tcf * (1.0 + self._drift_tau * frac),
                                          self._gf * (1.0 + self._drift_gain * frac))
        else:
            pole, gain, dz = self._params
        p = self.p_bar[:, None]
        # the region that holds (the first whose upper bound is above p) ...
        index = np.argmax(p < self._upper, axis=1)
        chosen = [a[self._rows, index] for a in (pole, gain, dz)]
        # ... or, with a blend width, the linear blend across each boundary
        width = self._blend[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            share = np.clip((p - self._upper[:, :-1]) / width + 0.5, 0.0, 1.0)
        blended = []
        for a in (pole, gain, dz):
            value = a[:, 0].copy()
            for j in range(a.shape[1] - 1):
                value += share[:, j] * (a[:, j + 1] - a[:, j])
            blended.append(value)
        on = self._blend != 0.0
        return tuple(np.where(on, b, c) for b, c in zip(blended, chosen, strict=True))

    def step(self, u_ma: np.ndarray) -> None:
        """Apply the commands ``u_ma`` for one sampling period."""
        u = np.minimum(np.maximum(np.asarray(u_ma, dtype=float), 0.0), self.u_max_ma)
        self._queue[:, self._k % self._ring] = u
        u = self._queue[self._rows, (self._k - self._delay) % self._ring]
        mlp = self._model_lag_pole
        self._i_model = np.where(mlp != 0.0, mlp * self._i_model + (1.0 - mlp) * u, u)
        u = np.where(mlp != 0.0, self._i_model, u)
        self._i_lagged = self._lag_pole * self._i_lagged + (1.0 - self._lag_pole) * u
        self._i_valve = np.minimum(np.maximum(self._i_valve, self._i_lagged - self._half_band),
                                   self._i_lagged + self._half_band)
        pole, gain, dz = self._pole_gain_dz()
        w = np.maximum(0.0, self._i_valve - dz)
        self.p_bar = pole * self.p_bar + gain * w
        self._k += 1
