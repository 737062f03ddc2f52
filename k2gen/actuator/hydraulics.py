"""The clutch's own hydraulics beyond the Hammerstein model (docs/requirements.md §8).

What the reference plant (:mod:`k2gen.actuator.plant`) and the batch plant
(:mod:`k2gen.actuator.batch_plant`) both need, written once so that they do the same
arithmetic: the kiss-point pressure of the fill phase, the falling pressure's pole and gain
for a dump ratio, and the exact zero-order-hold discretization of the oil line.

The signal chain, in order (one sampling period): current delay and lag -> valve (dead zone,
regions, dump ratio, leak change) -> flow limit -> fill -> line -> sensor filter -> noise
-> quantization. The choices the requirements leave open are in
docs/requirements-hydraulics-choices.md.
"""

from __future__ import annotations

import math

import numpy as np

from k2gen.errors import K2GenError

#: during the fill phase the pressure stays at or below this, bar (docs/requirements.md §8)
KISS_P_BAR = 0.3

#: (field, lowest, highest) a hydraulic effect may take in a plant or a model file (wider
#: than docs/requirements.md §8's envelope, which :mod:`k2gen.actuator.envelope` samples)
HYDRAULIC_LIMITS = (
    ("fill_volume_ma_s", 0.0, 1000.0),
    ("dump_ratio", 0.05, 20.0),
    ("flow_limit_bar_per_s", 0.0, math.inf),
    ("line_freq_hz", 0.0, 1000.0),
    ("line_damping", 0.05, 5.0),
    ("sensor_filter_s", 0.0, 1.0),
    ("leak_drop_frac", 0.0, 0.9),
    ("leak_time_s", 0.0, 1e6),
)
#: the effects a model file's optional ``[hydraulics]`` table may give: the valve's, line's
#: and sensor's own properties (a leak change is an event of a run, not of the valve)
_LIMIT_OF = {n: (lo, hi) for n, lo, hi in HYDRAULIC_LIMITS}
MODEL_FILE_KEYS = ("fill_volume_ma_s", "dump_ratio", "flow_limit_bar_per_s", "line_freq_hz",
                   "line_damping", "sensor_filter_s")


def check_hydraulic(name: str, value: object) -> float:
    """``value`` of the hydraulic field ``name``, refused outside :data:`HYDRAULIC_LIMITS`.

    Raises
    ------
    K2GenError
        Naming the field and its range (the flow limit must be > 0; ``inf`` is unlimited).

    """
    lo, hi = _LIMIT_OF[name]
    if isinstance(value, bool) or not isinstance(value, int | float) or not lo <= value <= hi:
        raise K2GenError(name, f"{lo:g} <= {name} <= {hi:g}", value)
    if name == "flow_limit_bar_per_s" and not value > 0.0:
        raise K2GenError(name, "> 0 bar/s (inf: unlimited)", value)
    return float(value)


def dump_pole_gain(pole: float | np.ndarray, gain: float | np.ndarray,
                   dump_ratio: float | np.ndarray) -> tuple:
    """Pole and input gain of a falling pressure: time constant x ``dump_ratio``, same steady gain.

    With ``tau = -Ts / ln(pole)``, a time constant ``ratio * tau`` has the pole
    ``pole ** (1 / ratio)``; the input gain keeps ``gain / (1 - pole)``.

    Examples
    --------
    >>> pole, gain = dump_pole_gain(0.9, 0.1, 0.5)
    >>> round(pole, 6), round(gain / (1 - pole), 6)
    (0.81, 1.0)

    """
    pole_f = pole ** (1.0 / dump_ratio)
    return pole_f, gain * (1.0 - pole_f) / (1.0 - pole)


def line_matrices(freq_hz: float, damping: float, ts_s: float
                  ) -> tuple[tuple[float, float, float, float], tuple[float, float]]:
    """The oil line ``wn^2 / (s^2 + 2 zeta wn s + wn^2)`` discretized exactly (ZOH) at ``ts_s``.

    The state is the clutch pressure and its rate, ``x = (p, dp/dt)``; the input is the
    pressure at the valve, held over the sampling period. Returns ``A`` row by row
    ``(a00, a01, a10, a11)`` and ``B`` ``(b0, b1)``; the line's steady gain is 1.

    Examples
    --------
    >>> a, b = line_matrices(50.0, 0.5, 1e-3)
    >>> x = np.linalg.solve(np.eye(2) - np.reshape(a, (2, 2)), b)  # the steady state
    >>> round(float(x[0]), 9), round(float(x[1]), 9)
    (1.0, 0.0)

    """
    from scipy.linalg import expm  # here: a plant without a line needs no scipy

    wn = 2.0 * math.pi * freq_hz
    block = np.zeros((3, 3))
    block[0, 1] = 1.0
    block[1, 0], block[1, 1], block[1, 2] = -wn * wn, -2.0 * damping * wn, wn * wn
    m = expm(block * ts_s)
    return ((float(m[0, 0]), float(m[0, 1]), float(m[1, 0]), float(m[1, 1])),
            (float(m[0, 2]), float(m[1, 2])))


def filter_pole(time_constant_s: float, ts_s: float) -> float:
    """``exp(-ts_s / time_constant_s)``, the sensor filter's discrete pole (0 when none)."""
    return math.exp(-ts_s / time_constant_s) if time_constant_s else 0.0


def leak_sample(leak_time_s: float, ts_s: float) -> int:
    """The first sample whose valve step has the dropped gain: ``round(leak_time_s / ts_s)``."""
    return int(round(leak_time_s / ts_s))
