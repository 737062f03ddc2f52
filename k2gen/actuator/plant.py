"""Reference plants in numpy: the Hammerstein models with the perturbations of a real valve."""

from __future__ import annotations

import math
import numbers
from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np

from k2gen.actuator.hydraulics import (
    HYDRAULIC_LIMITS,
    KISS_P_BAR,
    check_hydraulic,
    dump_pole_gain,
    filter_pole,
    leak_sample,
    line_matrices,
)
from k2gen.actuator.model import FirstOrderRegion, HammersteinModel
from k2gen.errors import K2GenError


@dataclass(frozen=True)
class Perturbations:
    """What makes a real actuator differ from its model; all off by default.

    Attributes
    ----------
    noise_sigma_bar : float
        Standard deviation of white measurement noise, bar.
    quant_step_bar : float
        Sensor quantization step, bar (0: none).
    delay_samples : int
        Transport delay between the command and the valve, samples.
    current_lag_s : float
        Time constant of the first-order lag of the solenoid current, s.
    hysteresis_ma : float
        Width of the hysteresis (play) band on the current, mA.
    time_constant_factor, gain_factor, dead_zone_factor : float
        Drift of the plant against its model: time constant, steady-state gain and
        dead zone are multiplied by these.
    blend_width_bar : float
        Width over which the valve's parameters change from one region to the next, bar
        (0: at the boundary; real valves change gain smoothly).
    drift_time_constant_frac, drift_gain_frac : float
        Slow drift within a run (heating): time constant and steady gain move linearly by
        these fractions over the first ``DRIFT_S`` of the run, then stay.
    fill_volume_ma_s : float
        Fill phase (kiss point, docs/requirements.md §8): the pressure stays at or below
        ``KISS_P_BAR`` until the integral of the current above the dead zone has reached
        this, mA*s (0: the clutch starts filled).
    dump_ratio : float
        A falling pressure's time constant over the rising one's (1: the same).
    flow_limit_bar_per_s : float
        Largest rate of the pressure at the valve, bar/s (``inf``: unlimited).
    line_freq_hz, line_damping : float
        The second-order oil line between valve and clutch: natural frequency, Hz
        (0: no line) and damping ratio.
    sensor_filter_s : float
        Time constant of the sensor's first-order filter, s (0: none).
    leak_drop_frac, leak_time_s : float
        The leak change: from ``leak_time_s`` on, the steady gain is multiplied by
        ``1 - leak_drop_frac`` (0: no leak change).
    seed : int
        Seed of the noise generator, so that every run is repeatable.

    """

    noise_sigma_bar: float = 0.0
    quant_step_bar: float = 0.0
    delay_samples: int = 0
    current_lag_s: float = 0.0
    hysteresis_ma: float = 0.0
    time_constant_factor: float = 1.0
    gain_factor: float = 1.0
    dead_zone_factor: float = 1.0
    blend_width_bar: float = 0.0
    drift_time_constant_frac: float = 0.0
    drift_gain_frac: float = 0.0
    fill_volume_ma_s: float = 0.0
    dump_ratio: float = 1.0
    flow_limit_bar_per_s: float = math.inf
    line_freq_hz: float = 0.0
    line_damping: float = 0.5
    sensor_filter_s: float = 0.0
    leak_drop_frac: float = 0.0
    leak_time_s: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("noise_sigma_bar", "quant_step_bar", "current_lag_s", "hysteresis_ma",
                     "blend_width_bar"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise K2GenError(name, "a finite number >= 0", value)
        for name in ("time_constant_factor", "gain_factor", "dead_zone_factor"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.1 <= value <= 10.0):
                raise K2GenError(name, "0.1 <= factor <= 10", value)
        for name in ("drift_time_constant_frac", "drift_gain_frac"):
            value = getattr(self, name)
            if not (math.isfinite(value) and -0.5 <= value <= 0.5):
                raise K2GenError(name, "-0.5 <= fraction <= 0.5", value)
        if not (isinstance(self.delay_samples, int) and 0 <= self.delay_samples <= 1000):
            raise K2GenError("delay_samples", "an integer 0..1000", self.delay_samples)
        # numpy's generator takes any integer >= 0; a campaign's row holds a numpy integer
        if (isinstance(self.seed, bool) or not isinstance(self.seed, numbers.Integral)
                or not 0 <= self.seed < 2**64):
            raise K2GenError("seed", "an integer 0 .. 2**64 - 1", self.seed)
        for name, _, _ in HYDRAULIC_LIMITS:
            check_hydraulic(name, getattr(self, name))

    @property
    def hydraulics(self) -> bool:
        """True when any effect of docs/requirements.md §8 is on."""
        return bool(self.fill_volume_ma_s or self.dump_ratio != 1.0
                    or math.isfinite(self.flow_limit_bar_per_s) or self.line_freq_hz
                    or self.sensor_filter_s or self.leak_drop_frac)




def with_model_hydraulics(model: HammersteinModel, pert: Perturbations) -> Perturbations:
    """``pert`` with the model file's own hydraulics where ``pert`` leaves a field at its default.

    A model file's ``[hydraulics]`` are the valve's; a perturbation that sets a field (an
    envelope's draw, a corner) replaces that field.
    """
    if not model.hydraulics:
        return pert
    default = Perturbations()
    own = {k: v for k, v in model.hydraulics
           if getattr(pert, k) == getattr(default, k)}
    return replace(pert, **own) if own else pert


#: the drift within a run reaches its full fraction after this long, s (docs/requirements.md §7)
DRIFT_S = 1.5


def scaled_region(reg: FirstOrderRegion, time_constant_factor: float, gain_factor: float,
                  dead_zone_factor: float, ts_s: float) -> FirstOrderRegion:
    """The region with its time constant, steady gain and dead zone multiplied."""
    tau_s = -ts_s / math.log(reg.pole) * time_constant_factor
    pole = math.exp(-ts_s / tau_s)
    steady_gain = reg.gain_bar_per_ma / (1.0 - reg.pole) * gain_factor
    return replace(reg, pole=pole, gain_bar_per_ma=steady_gain * (1.0 - pole),
                   u_dz_ma=reg.u_dz_ma * dead_zone_factor)


def drifted_region(reg: FirstOrderRegion, pert: Perturbations, ts_s: float) -> FirstOrderRegion:
    """The region with the drift factors of ``pert`` applied (at the start of a run)."""
    return scaled_region(reg, pert.time_constant_factor, pert.gain_factor,
                         pert.dead_zone_factor, ts_s)


def blended(regions: list[FirstOrderRegion], p_bar: float, width_bar: float
            ) -> tuple[float, float, float]:
    """Pole, gain and dead zone at ``p_bar``.

    They change linearly over ``width_bar`` around each boundary; with ``width_bar`` 0 they
    are those of the region that holds, as the model says.
    """
    if not width_bar:
        for reg in regions:
            if p_bar < reg.p_upper_bar:
                return reg.pole, reg.gain_bar_per_ma, reg.u_dz_ma
        reg = regions[-1]
        return reg.pole, reg.gain_bar_per_ma, reg.u_dz_ma
    first = regions[0]
    pole, gain, dz = first.pole, first.gain_bar_per_ma, first.u_dz_ma
    for lower, upper in zip(regions[:-1], regions[1:], strict=True):
        share = min(max((p_bar - lower.p_upper_bar) / width_bar + 0.5, 0.0), 1.0)
        pole += share * (upper.pole - lower.pole)
        gain += share * (upper.gain_bar_per_ma - lower.gain_bar_per_ma)
        dz += share * (upper.u_dz_ma - lower.u_dz_ma)
    return pole, gain, dz


@dataclass
class Plant:
    """A Hammerstein plant with perturbations, stepped once per sampling period.

    Parameters
    ----------
    model : HammersteinModel
        The nominal model.
    pert : Perturbations
        Perturbations, all off by default.

    Examples
    --------
    >>> from k2gen.actuator.model import SINGLE_MODEL
    >>> plant = Plant(SINGLE_MODEL)
    >>> p_meas = plant.measure()
    >>> plant.step(1000.0)
    >>> round(plant.p_bar, 4)
    0.2547

    """

    model: HammersteinModel
    pert: Perturbations = field(default_factory=Perturbations)

    def __post_init__(self) -> None:
        ts_s = self.model.limits.ts_s
        self.pert = with_model_hydraulics(self.model, self.pert)
        self._regions = [drifted_region(r, self.pert, ts_s) for r in self.model.regions]
        self._rng = np.random.default_rng(self.pert.seed)
        lag_s = self.pert.current_lag_s
        self._lag_pole = math.exp(-ts_s / lag_s) if lag_s else 0.0
        # the model's own delay and lag (docs/model-file.md §1) come before the perturbation's
        self._delay = self.model.delay_samples + self.pert.delay_samples
        self._model_lag_pole = self.model.lag_pole
        self._drifting = bool(self.pert.drift_time_constant_frac or self.pert.drift_gain_frac)
        pert = self.pert
        self._line = (line_matrices(pert.line_freq_hz, pert.line_damping, ts_s)
                      if pert.line_freq_hz else None)
        self._filter_pole = filter_pole(pert.sensor_filter_s, ts_s)
        self._leak_k = leak_sample(pert.leak_time_s, ts_s) if pert.leak_drop_frac else None
        self._dp_max_bar = pert.flow_limit_bar_per_s * ts_s
        self.reset()

    def reset(self, p0_bar: float = 0.0) -> None:
        """Start again from pressure ``p0_bar`` with the valve closed."""
        self.p_bar = float(p0_bar)
        self.p_valve_bar = self.p_bar  # the pressure at the valve, before the line
        self._dp_line = 0.0  # the line's second state: the clutch pressure's rate, bar/s
        self.p_sensor_bar = self.p_bar  # after the sensor filter
        # the clutch starts open (fill ahead) unless it starts above the kiss point
        self.fill_left_ma_s = self.pert.fill_volume_ma_s if self.p_bar <= KISS_P_BAR else 0.0
        self._queue: deque[float] = deque([0.0] * self._delay)
        self._i_model_ma = 0.0
        self._i_lagged_ma = 0.0
        self._i_valve_ma = 0.0
        self._k = 0
        self._rng = np.random.default_rng(self.pert.seed)

    def _regions_now(self) -> list[FirstOrderRegion]:
        """The regions at this sample: with the drift within the run, when there is one."""
        if not self._drifting:
            return self._regions
        ts_s, pert = self.model.limits.ts_s, self.pert
        frac = min(self._k * ts_s, DRIFT_S) / DRIFT_S
        tcf = pert.time_constant_factor * (1.0 + pert.drift_time_constant_frac * frac)
        gf = pert.gain_factor * (1.0 + pert.drift_gain_frac * frac)
        return [scaled_region(r, tcf, gf, pert.dead_zone_factor, ts_s)
                for r in self.model.regions]

    def measure(self) -> float:
        """The sensor reading of the present pressure, bar (filter, noise, quantization)."""
        p = self.p_sensor_bar if self._filter_pole else self.p_bar
        if self.pert.noise_sigma_bar:
            p += self.pert.noise_sigma_bar * float(self._rng.standard_normal())
        if self.pert.quant_step_bar:
            p = self.pert.quant_step_bar * round(p / self.pert.quant_step_bar)
        return p

    def step(self, u_ma: float) -> None:
        """Apply the command ``u_ma`` for one sampling period."""
        u_max = self.model.limits.u_max_ma
        u = min(max(float(u_ma), 0.0), u_max)  # the driver stage cannot do more
        if self._delay:
            self._queue.append(u)
            u = self._queue.popleft()
        if self._model_lag_pole:
            self._i_model_ma = (self._model_lag_pole * self._i_model_ma
                                + (1.0 - self._model_lag_pole) * u)
            u = self._i_model_ma
        self._i_lagged_ma = self._lag_pole * self._i_lagged_ma + (1.0 - self._lag_pole) * u
        half_band = 0.5 * self.pert.hysteresis_ma
        # play operator: the valve follows only once the current leaves the band
        self._i_valve_ma = min(max(self._i_valve_ma, self._i_lagged_ma - half_band),
                               self._i_lagged_ma + half_band)
        pert, p_v = self.pert, self.p_valve_bar
        # the valve's regions by its own pressure (the clutch's, without a line)
        pole, gain, u_dz = blended(self._regions_now(), p_v, pert.blend_width_bar)
        if self._leak_k is not None and self._k >= self._leak_k:
            gain *= 1.0 - pert.leak_drop_frac
        w = max(0.0, self._i_valve_ma - u_dz)
        if pert.dump_ratio != 1.0 and gain * w < (1.0 - pole) * p_v:  # falling: dumping
            pole, gain = dump_pole_gain(pole, gain, pert.dump_ratio)
        p_next = pole * p_v + gain * w
        if self._dp_max_bar != math.inf:
            p_next = min(max(p_next, p_v - self._dp_max_bar), p_v + self._dp_max_bar)
        if self.fill_left_ma_s > 0.0:
            self.fill_left_ma_s -= w * self.model.limits.ts_s
            if self.fill_left_ma_s > 0.0:  # the piston still strokes: no pressure yet
                p_next = min(p_next, KISS_P_BAR)
        self.p_valve_bar = p_next
        if self._line is None:
            self.p_bar = p_next
        else:
            (a00, a01, a10, a11), (b0, b1) = self._line
            p, dp = self.p_bar, self._dp_line
            self.p_bar = a00 * p + a01 * dp + b0 * p_next
            self._dp_line = a10 * p + a11 * dp + b1 * p_next
        if self._filter_pole:
            fp = self._filter_pole
            self.p_sensor_bar = fp * self.p_sensor_bar + (1.0 - fp) * self.p_bar
        self._k += 1
