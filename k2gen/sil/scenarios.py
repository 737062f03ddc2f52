"""The reference trajectories of docs/requirements.md §4, sampled at Ts."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from k2gen.actuator.model import LIMITS, Limits
from k2gen.errors import K2GenError


@dataclass(frozen=True)
class StepSegment:
    """A constant stretch of the reference that starts with a jump: where step metrics apply."""

    start: int
    stop: int
    from_bar: float
    to_bar: float


@dataclass(frozen=True)
class Scenario:
    """A reference trajectory and the step segments inside it."""

    name: str
    r_bar: np.ndarray
    steps: tuple[StepSegment, ...]
    ts_s: float

    @property
    def t_s(self) -> np.ndarray:
        """Sample times, s."""
        return np.arange(len(self.r_bar)) * self.ts_s


def _samples(duration_s: float, ts_s: float) -> int:
    return int(round(duration_s / ts_s))


def _segments(r: np.ndarray) -> tuple[StepSegment, ...]:
    jumps = np.flatnonzero(np.abs(np.diff(r)) > 0) + 1
    bounds = [*jumps.tolist(), len(r)]
    out = []
    for start, stop in zip(bounds[:-1], bounds[1:], strict=True):
        if np.all(r[start:stop] == r[start]):
            out.append(StepSegment(start, stop, float(r[start - 1]), float(r[start])))
    return tuple(out)


def step(level_frac: float, limits: Limits = LIMITS, hold_s: float = 1.0,
         lead_s: float = 0.01) -> Scenario:
    """From 0 to ``level_frac * P_max``, held ``hold_s`` (one run per level, for metrics)."""
    if not 0.0 < level_frac <= 1.0:
        raise K2GenError("level_frac", "0 < level_frac <= 1", level_frac)
    ts = limits.ts_s
    r = np.concatenate([np.zeros(_samples(lead_s, ts)),
                        np.full(_samples(hold_s, ts), level_frac * limits.p_max_bar)])
    return Scenario(f"step {level_frac * 100:g} %", r, _segments(r), ts)


def step_sequence(limits: Limits = LIMITS) -> Scenario:
    """0 -> 25 -> 50 -> 75 -> 0 % P_max, each held 1 s (for plots)."""
    ts = limits.ts_s
    hold = _samples(1.0, ts)
    r = np.concatenate([np.zeros(_samples(0.01, ts)),
                        *(np.full(hold, lv * limits.p_max_bar) for lv in (0.25, 0.5, 0.75, 0.0))])
    return Scenario("steps", r, _segments(r), ts)


def ramp(limits: Limits = LIMITS, rise_s: float = 1.0, name: str = "ramp") -> Scenario:
    """0 -> 75 % P_max in ``rise_s``, hold 0.5 s, back to 0 in ``rise_s``, then 0.3 s at 0."""
    ts = limits.ts_s
    top = 0.75 * limits.p_max_bar
    n_rise = _samples(rise_s, ts)
    up = np.linspace(0.0, top, n_rise + 1)[1:]
    r = np.concatenate([np.zeros(_samples(0.01, ts)), up, np.full(_samples(0.5, ts), top),
                        up[::-1][1:], np.zeros(_samples(0.3, ts) + 1)])
    return Scenario(name, r, (), ts)


def fast_ramp(limits: Limits = LIMITS) -> Scenario:
    """0 -> 75 % P_max in 100 ms, hold 0.5 s, back to 0 in 100 ms."""
    return ramp(limits, rise_s=0.1, name="fast ramp")


def stairs(limits: Limits = LIMITS) -> Scenario:
    """0 -> 75 % P_max in six stairs of 12.5 %, 300 ms each, then down the same way."""
    ts = limits.ts_s
    n = _samples(0.3, ts)
    ups = [k * 0.125 * limits.p_max_bar for k in range(1, 7)]
    levels = [0.0, *ups, *ups[-2::-1], 0.0]
    r = np.concatenate([np.full(_samples(0.01, ts) if i == 0 else n, lv)
                        for i, lv in enumerate(levels)])
    return Scenario("stairs", r, _segments(r), ts)


STEP_LEVELS = (0.25, 0.5, 0.75)


def all_scenarios(limits: Limits = LIMITS) -> list[Scenario]:
    """The four scenarios of docs/requirements.md §4; the steps one run per level and a sequence."""
    return [*(step(f, limits) for f in STEP_LEVELS), step_sequence(limits), ramp(limits),
            stairs(limits), fast_ramp(limits)]
