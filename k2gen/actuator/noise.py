"""The campaign's measurement noise: a counter-based stream of standard normal draws.

Draw ``d`` of the stream ``seed`` is a function of ``(seed, d)`` alone, so a plant's noise
does not depend on the batch or chunk it runs in, and the C plant
(``c_harness/batch/batch_plant.c``, ``k2p_normal``) draws the same bits: the words come from
splitmix64's finaliser over a counter, the normals from Marsaglia's polar method with a
logarithm of exact operations only (``frexp`` and an 11-term atanh series; ``sqrt`` is
rounded exactly by IEEE 754), so no libm difference can enter.

Pair ``m`` (draws ``2m`` and ``2m + 1``) takes attempt ``j`` from the counters
``2 (64 m + j)`` and ``+1``; the first attempt inside the unit disc gives the pair (all 64
rejected, probability about 1e-43: both draws are 0).
"""

from __future__ import annotations

import numpy as np

#: attempts of the polar method per pair (K2P_ATTEMPTS of batch_plant.h)
ATTEMPTS = 64
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1, _M2 = np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB)
_LN2 = 0.6931471805599453
_SQRT_HALF = 0.7071067811865476
#: the atanh series' coefficients 1/3 ... 1/23, highest first (Horner)
_SERIES = tuple(1.0 / k for k in range(23, 2, -2))


def _mix64(z: np.ndarray) -> np.ndarray:
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


def _uniform_pm1(key: np.ndarray, c: np.ndarray) -> np.ndarray:
    h = _mix64(key + c * _GOLDEN)
    return (h >> np.uint64(11)).astype(np.float64) * 2.0**-53 * 2.0 - 1.0


def series_log(s: np.ndarray) -> np.ndarray:
    """``ln(s)`` for ``0 < s < 1`` from exact operations (the C plant's ``series_log``).

    Examples
    --------
    >>> x = np.array([0.001, 0.3, 0.5, 0.999])
    >>> bool(np.max(np.abs(series_log(x) - np.log(x))) < 1e-15)
    True

    """
    m, e = np.frexp(s)
    low = m < _SQRT_HALF
    m = np.where(low, m * 2.0, m)
    e = np.where(low, e - 1, e)
    t = (m - 1.0) / (m + 1.0)
    z = t * t
    poly = np.full_like(t, _SERIES[0])
    for c in _SERIES[1:]:
        poly = poly * z + c
    return e.astype(np.float64) * _LN2 + (2.0 * t + 2.0 * t * z * poly)


def normals(seeds: np.ndarray, first: int, count: int) -> np.ndarray:
    """Draws ``first ... first + count - 1`` of each stream, shape ``(len(seeds), count)``.

    Examples
    --------
    >>> a = normals(np.array([7, 8]), 0, 6)
    >>> bool(np.array_equal(a[:, 3:], normals(np.array([7, 8]), 3, 3)))
    True

    """
    seeds = np.asarray(seeds).astype(np.uint64)[:, None]
    key = _mix64(seeds + _GOLDEN)
    m = np.arange(first // 2, (first + count - 1) // 2 + 1, dtype=np.uint64)[None, :]
    shape = (seeds.shape[0], m.shape[1])
    first_draw, second_draw = np.zeros(shape), np.zeros(shape)
    todo = np.ones(shape, dtype=bool)
    for j in range(ATTEMPTS):
        c = (m * np.uint64(ATTEMPTS) + np.uint64(j)) * np.uint64(2)
        x1, x2 = _uniform_pm1(key, c), _uniform_pm1(key, c + np.uint64(1))
        s = x1 * x1 + x2 * x2
        take = todo & (s < 1.0) & (s > 0.0)
        if np.any(take):
            ss = s[take]
            f = np.sqrt(-2.0 * series_log(ss) / ss)
            first_draw[take], second_draw[take] = x1[take] * f, x2[take] * f
            todo &= ~take
        if not np.any(todo):
            break
    both = np.stack([first_draw, second_draw], axis=2).reshape(shape[0], -1)
    offset = first - 2 * (first // 2)
    return both[:, offset:offset + count]
