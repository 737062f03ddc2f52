"""B reference plants at once, in numpy: :class:`k2gen.actuator.plant.Plant` vectorised.

Each instance has its own model and perturbations and follows the same arithmetic, in the
same order, as a :class:`Plant`: a test holds every instance to its scalar twin within
1e-12 bar, sample for sample, on every perturbation of docs/requirements.md §7 and §8.
Models with fewer regions are padded with copies of their last region, which changes
nothing: a copy is never chosen below an unbounded boundary, and blends into itself.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from k2gen.actuator.hydraulics import (
    KISS_P_BAR,
    dump_pole_gain,
    filter_pole,
    leak_sample,
    line_matrices,
)
from k2gen.actuator.model import HammersteinModel
from k2gen.actuator.noise import normals
from k2gen.actuator.plant import DRIFT_S, Perturbations, with_model_hydraulics
from k2gen.errors import K2GenError

#: noise samples drawn per instance at a time
NOISE_BLOCK = 4096
#: where the measurement noise comes from: the scalar plant's numpy Generator stream (a
#: test holds the batch to :class:`Plant`), or the counter-based stream of
#: :mod:`k2gen.actuator.noise` that the C plant draws too (the campaign's)
NOISE_SOURCES = ("generator", "counter")


#: where a :class:`BatchPlant` may measure the pressure (its ``sensor_at``)
SENSOR_POINTS = ("clutch", "valve")


class BatchPlant:
    """``len(plants)`` Hammerstein plants with perturbations, stepped together.

    Parameters
    ----------
    plants : sequence of (HammersteinModel, Perturbations)
        One entry per instance. All must share ``ts_s`` and ``u_max_ma``.
    noise : str
        One of :data:`NOISE_SOURCES`.
    sensor_at : str
        One of :data:`SENSOR_POINTS`: where the pressure is measured. ``"clutch"`` is
        docs/requirements.md §8's chain (after the line); ``"valve"`` measures the valve's
        own pressure ahead of the line, through the same filter, noise and quantization,
        for a study of what the measurement's path costs the loop (the numpy plant's only:
        the C plant of :mod:`k2gen.native.plant` refuses it). The clutch pressure
        :attr:`p_bar` is the one the criterion judges either way.

    """

    def __init__(self, plants: Sequence[tuple[HammersteinModel, Perturbations]],
                 noise: str = "generator", sensor_at: str = "clutch") -> None:
        if not plants:
            raise K2GenError("plants", "at least one", 0)
        if noise not in NOISE_SOURCES:
            raise K2GenError("noise", f"one of {NOISE_SOURCES}", noise)
        if sensor_at not in SENSOR_POINTS:
            raise K2GenError("sensor_at", f"one of {SENSOR_POINTS}", sensor_at)
        self.noise = noise
        self.sensor_at = sensor_at
        self.models = [m for m, _ in plants]
        self.perts = [with_model_hydraulics(m, p) for m, p in plants]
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
        self._hydraulics(col)
        self.reset()

    def _hydraulics(self, col) -> None:
        """Per-instance constants of docs/requirements.md §8, each effect only where it is on."""
        perts, ts = self.perts, self.ts_s
        self._fill0 = col("fill_volume_ma_s")[:, 0]
        self._dump = col("dump_ratio")[:, 0]
        self._any_dump = bool(np.any(self._dump != 1.0))
        self._dp_max = col("flow_limit_bar_per_s")[:, 0] * ts
        self._any_flow = bool(np.any(np.isfinite(self._dp_max)))
        eye = ((1.0, 0.0, 0.0, 1.0), (0.0, 0.0))  # unused: instances without a line skip it
        lines = [line_matrices(p.line_freq_hz, p.line_damping, ts) if p.line_freq_hz else eye
                 for p in perts]
        self._line_on = np.array([bool(p.line_freq_hz) for p in perts])
        self._line_a = np.array([a for a, _ in lines])
        self._line_b = np.array([b for _, b in lines])
        self._filter_pole = np.array([filter_pole(p.sensor_filter_s, ts) for p in perts])
        self._filter_on = self._filter_pole != 0.0
        self._leak_k = np.array([leak_sample(p.leak_time_s, ts) if p.leak_drop_frac else -1
                                 for p in perts])
        self._leak_keep = 1.0 - col("leak_drop_frac")[:, 0]

    def reset(self) -> None:
        """Every instance at 0 bar with the valve closed, its noise stream restarted."""
        self.p_bar = np.zeros(self.n)
        self.p_valve_bar = np.zeros(self.n)
        self._dp_line = np.zeros(self.n)
        self.p_sensor_bar = np.zeros(self.n)
        self.fill_left_ma_s = self._fill0.copy()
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
        """The sensor readings of the present pressures, bar (filter, noise, quantization)."""
        j = self._draws % NOISE_BLOCK
        if j == 0 and self.noise == "counter":
            self._noise = normals(np.array([p.seed for p in self.perts]), self._draws,
                                  NOISE_BLOCK)
        elif j == 0:
            self._noise = np.stack([rng.standard_normal(NOISE_BLOCK) if s else
                                    np.zeros(NOISE_BLOCK)
                                    for rng, s in zip(self._rngs, self._sigma, strict=True)])
        self._draws += 1
        p_true = np.where(self._filter_on, self.p_sensor_bar, self._sensed())
        p = np.where(self._sigma != 0.0, p_true + self._sigma * self._noise[:, j], p_true)
        with np.errstate(divide="ignore", invalid="ignore"):
            quantized = self._quant * np.round(p / self._quant)
        return np.where(self._quant != 0.0, quantized, p)

    def _sensed(self) -> np.ndarray:
        """The pressure at the sensor's place (:data:`SENSOR_POINTS`), before its filter."""
        return self.p_valve_bar if self.sensor_at == "valve" else self.p_bar

    def _pole_gain_dz(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._drifting:
            frac = min(self._k * self.ts_s, DRIFT_S) / DRIFT_S
            pole, gain, dz = self._scaled(self._tcf * (1.0 + self._drift_tau * frac),
                                          self._gf * (1.0 + self._drift_gain * frac))
        else:
            pole, gain, dz = self._params
        p = self.p_valve_bar[:, None]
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
        leaking = self._k >= self._leak_k
        leaking &= self._leak_k >= 0
        gain = np.where(leaking, gain * self._leak_keep, gain)
        w = np.maximum(0.0, self._i_valve - dz)
        p_v = self.p_valve_bar
        if self._any_dump:
            dumping = (self._dump != 1.0) & (gain * w < (1.0 - pole) * p_v)
            pole_f, gain_f = dump_pole_gain(pole, gain, self._dump)
            pole, gain = np.where(dumping, pole_f, pole), np.where(dumping, gain_f, gain)
        p_next = pole * p_v + gain * w
        if self._any_flow:
            limited = np.minimum(np.maximum(p_next, p_v - self._dp_max), p_v + self._dp_max)
            p_next = np.where(np.isfinite(self._dp_max), limited, p_next)
        filling = self.fill_left_ma_s > 0.0
        if np.any(filling):
            left = np.where(filling, self.fill_left_ma_s - w * self.ts_s, self.fill_left_ma_s)
            self.fill_left_ma_s = left
            p_next = np.where(filling & (left > 0.0), np.minimum(p_next, KISS_P_BAR), p_next)
        self.p_valve_bar = p_next
        a, b = self._line_a, self._line_b
        p, dp = self.p_bar, self._dp_line
        self.p_bar = np.where(self._line_on, a[:, 0] * p + a[:, 1] * dp + b[:, 0] * p_next,
                              p_next)
        self._dp_line = np.where(self._line_on, a[:, 2] * p + a[:, 3] * dp + b[:, 1] * p_next,
                                 0.0)
        fp = self._filter_pole
        self.p_sensor_bar = np.where(self._filter_on,
                                     fp * self.p_sensor_bar + (1.0 - fp) * self._sensed(),
                                     0.0)
        self._k += 1

    def constants(self) -> dict[str, np.ndarray]:
        """Every instance's constants, as the C plant takes them (``k2p_params``).

        Arrays of one row per instance (regions padded), computed here once so that the
        C plant starts from the numpy plant's bits.
        """
        pole, gain, dz = self._params
        with np.errstate(divide="ignore", invalid="ignore"):
            dump_pole = pole ** (1.0 / self._dump[:, None])
        return {
            "upper": self._upper, "pole": pole, "gain": gain, "dz": dz,
            "dump_pole": dump_pole, "tau0": self._tau0, "steady0": self._steady0,
            "dz0": self._dz0, "delay": self._delay, "model_lag_pole": self._model_lag_pole,
            "lag_pole": self._lag_pole, "half_band_ma": self._half_band,
            "drifting": (self._drift_tau[:, 0] != 0.0) | (self._drift_gain[:, 0] != 0.0),
            "tcf": self._tcf[:, 0], "gf": self._gf[:, 0], "dzf": self._dzf[:, 0],
            "drift_tau": self._drift_tau[:, 0], "drift_gain": self._drift_gain[:, 0],
            "blend_bar": self._blend, "sigma_bar": self._sigma, "quant_bar": self._quant,
            "fill_ma_s": self._fill0, "dump_ratio": self._dump,
            "flow_on": np.isfinite(self._dp_max), "dp_max_bar": self._dp_max,
            "line_on": self._line_on, "line_a": self._line_a, "line_b": self._line_b,
            "filter_pole": self._filter_pole, "leak_k": self._leak_k,
            "leak_keep": self._leak_keep, "seed": np.array([p.seed for p in self.perts]),
        }
