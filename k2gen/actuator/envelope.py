"""The realistic actuator envelopes of docs/requirements.md §7 and §8, and samples of them.

Every shipped controller must meet the requirements over these envelopes. A sample is one
plant: a base model and one value of every perturbation. Samples come from a Latin
hypercube, so that a few hundred already cover every range evenly, and the same seed always
gives the same plants.

The hypercube is counter-based (:func:`unit_rows`): sample ``i`` of an ``n``-plant campaign
falls, in dimension ``d``, in the stratum ``perm_d(i)`` of ``n``, where ``perm_d`` is a keyed
bijection of ``0 .. n - 1`` (a Feistel network over the next power of four, walked until it
lands inside), and inside its stratum at a uniform of ``(seed, d, i)``. Any slice of the
campaign is drawn on its own (:func:`sample_slice`), in memory of the slice's size, and is
bit for bit the same slice of the whole draw: a worker draws only the plants of its chunks.

Two envelopes (:data:`ENVELOPES`): ``standard`` is §7 alone; ``hydraulics`` is
§8's effects (fill, dump, flow limit, line, sensor filter, leak change) drawn
together with §7's, every one over its whole range in every sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from k2gen.actuator.model import MODELS, HammersteinModel
from k2gen.actuator.plant import Perturbations
from k2gen.errors import K2GenError

#: (name, low, high) of every continuous perturbation, docs/requirements.md §7
RANGES = (
    ("current_lag_s", 0.0, 5e-3),
    ("time_constant_factor", 0.7, 1.3),
    ("gain_factor", 0.7, 1.3),
    ("dead_zone_factor", 0.9, 1.1),
    ("noise_sigma_bar", 0.0, 0.05),
    ("quant_step_bar", 0.0, 0.01),
    ("hysteresis_ma", 0.0, 10.0),
    ("blend_width_bar", 0.0, 2.0),
    ("drift_time_constant_frac", -0.15, 0.15),
    ("drift_gain_frac", -0.15, 0.15),
)
#: (name, low, high) of every effect of docs/requirements.md §8, drawn uniformly, except the
#: flow limit: its high end is "unlimited", so its reciprocal is drawn uniformly in
#: [0, 1 / low) (half the plants are limited below 2 x 300 bar/s)
HYDRAULIC_RANGES = (
    ("fill_volume_ma_s", 5.0, 40.0),
    ("dump_ratio", 0.4, 1.0),
    ("flow_limit_bar_per_s", 300.0, math.inf),
    ("line_freq_hz", 30.0, 100.0),
    ("line_damping", 0.3, 0.7),
    ("sensor_filter_s", 0.0, 5e-3),
    ("leak_drop_frac", 0.0, 0.2),
    ("leak_time_s", 0.4, 1.0),
)
MAX_DELAY_SAMPLES = 3
BASE_MODELS = ("single", "three-region")
#: the envelopes ``k2gen campaign --envelope`` offers: name -> the continuous ranges drawn
ENVELOPES = {"standard": RANGES, "hydraulics": RANGES + HYDRAULIC_RANGES}
#: every continuous parameter a sample's row carries (the defaults where an envelope has not
#: drawn it), so the tables of both envelopes have the same columns
ROW_FIELDS = tuple(name for name, _, _ in RANGES + HYDRAULIC_RANGES)


def draw(lo: float, hi: float, unit: float) -> float:
    """The value at ``unit`` in [0, 1) of a range: linear, or in the reciprocal when ``hi`` is inf.

    Examples
    --------
    >>> draw(0.7, 1.3, 0.5), draw(300.0, math.inf, 0.5), draw(300.0, math.inf, 0.0)
    (1.0, 600.0, 300.0)

    """
    if math.isinf(hi):
        return float(lo / (1.0 - unit))  # reciprocal uniform in (0, 1 / lo]
    return float(lo + (hi - lo) * unit)


@dataclass(frozen=True)
class EnvelopeSample:
    """One plant of the envelope: its index, base model and perturbations."""

    index: int
    base: str
    pert: Perturbations
    model: HammersteinModel

    def row(self) -> dict[str, float | int | str]:
        """Every parameter, by name: one row of the campaign's results."""
        out: dict[str, float | int | str] = {"sample": self.index, "base": self.base,
                                              "delay_samples": self.pert.delay_samples}
        out.update({name: float(getattr(self.pert, name)) for name in ROW_FIELDS})
        out["seed"] = self.pert.seed
        return out


#: rounds of the Feistel network of the strata permutations
FEISTEL_ROUNDS = 4
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1, _M2 = np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB)
#: noise seeds are drawn in [0, NOISE_SEED_END)
NOISE_SEED_END = 2**31 - 1


def _mix64(z: np.ndarray) -> np.ndarray:
    """splitmix64's finaliser (a bijection of 64-bit words with full avalanche)."""
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


def _key(*words: int) -> np.uint64:
    """One 64-bit key of a tuple of integers (chained through splitmix64's finaliser)."""
    h, full = 0, 2**64 - 1
    for w in words:
        z = (h + (w % 2**64) * int(_GOLDEN) + int(_GOLDEN)) & full
        z = ((z ^ (z >> 30)) * int(_M1)) & full
        z = ((z ^ (z >> 27)) * int(_M2)) & full
        h = z ^ (z >> 31)
    return np.uint64(h)


def _hash(key: np.ndarray, index: np.ndarray) -> np.ndarray:
    """64 bits of ``(key, index)`` for every index (``key`` broadcast against it)."""
    with np.errstate(over="ignore"):
        return _mix64(key ^ _mix64(index.astype(np.uint64) * _GOLDEN + _GOLDEN))


def _permute(index: np.ndarray, n: int, keys: np.ndarray) -> np.ndarray:
    """Keyed bijections of ``0 .. n - 1``, one per row of ``keys``, at ``index``.

    A balanced Feistel network on ``2 * half`` bits (at most four times ``n``), one round
    key per column of ``keys``, walked until it lands below ``n`` (cycle walking keeps it a
    bijection). Returns ``(len(keys), len(index))``.

    Examples
    --------
    >>> p = _permute(np.arange(10), 10, np.array([[1, 2, 3, 4]], dtype=np.uint64))
    >>> sorted(p[0].tolist()) == list(range(10))
    True

    """
    half = max(1, (max(n - 1, 1).bit_length() + 1) // 2)
    mask = np.uint64((1 << half) - 1)
    shift = np.uint64(half)
    x = np.broadcast_to(index.astype(np.uint64), (len(keys), len(index))).copy()
    row = np.broadcast_to(np.arange(len(keys))[:, None], x.shape)
    todo = np.ones(x.shape, dtype=bool)
    while np.any(todo):
        y, k = x[todo], keys[row[todo]]
        left, right = y >> shift, y & mask
        for r in range(keys.shape[1]):
            left, right = right, left ^ (_hash(k[:, r], right) & mask)
        x[todo] = (left << shift) | right
        todo &= x >= np.uint64(n)
    return x.astype(np.int64)


def unit_rows(n: int, seed: int, start: int, stop: int, dims: int) -> np.ndarray:
    """Rows ``start .. stop - 1`` of an ``n x dims`` Latin hypercube in [0, 1).

    Each row is a function of ``(n, seed, row)`` alone: any slice is the same slice of the
    whole hypercube, and every column has exactly one row in each of its ``n`` strata.

    Examples
    --------
    >>> whole = unit_rows(12, 3, 0, 12, 2)
    >>> bool(np.array_equal(unit_rows(12, 3, 5, 9, 2), whole[5:9]))
    True
    >>> sorted((whole[:, 1] * 12).astype(int).tolist()) == list(range(12))
    True

    """
    index = np.arange(start, stop, dtype=np.int64)
    rounds = np.array([[_key(int(_key(seed, d, 1)), r) for r in range(FEISTEL_ROUNDS)]
                       for d in range(dims)], dtype=np.uint64)
    strata = _permute(index, n, rounds)
    jitter_keys = np.array([_key(seed, d, 2) for d in range(dims)], dtype=np.uint64)[:, None]
    jitter = (_hash(jitter_keys, index[None, :]) >> np.uint64(11)).astype(np.float64) * 2.0**-53
    return ((strata + jitter) / n).T


def noise_seeds(seed: int, start: int, stop: int) -> np.ndarray:
    """The noise seeds of samples ``start .. stop - 1`` (a function of ``(seed, sample)``)."""
    index = np.arange(start, stop, dtype=np.int64)
    return (_hash(_key(seed, 0, 3), index) % np.uint64(NOISE_SEED_END)).astype(np.int64)


def sample_slice(n: int, seed: int, start: int, stop: int,
                 bases: dict[str, HammersteinModel] | None = None,
                 envelope: str = "standard") -> list[EnvelopeSample]:
    """Samples ``start .. stop - 1`` of :func:`sample_envelope` ``(n, seed, ...)``, drawn alone.

    Raises
    ------
    K2GenError
        When ``n`` is not a positive integer, the slice is not inside ``0 .. n``, or
        ``envelope`` is not one of :data:`ENVELOPES`.

    """
    if isinstance(n, bool) or not isinstance(n, int) or n <= 0:
        raise K2GenError("samples", "an integer > 0", n)
    if not (isinstance(start, int) and isinstance(stop, int) and 0 <= start <= stop <= n):
        raise K2GenError("slice", f"0 <= start <= stop <= {n}", (start, stop))
    if envelope not in ENVELOPES:
        raise K2GenError("envelope", f"one of {sorted(ENVELOPES)}", envelope)
    ranges = ENVELOPES[envelope]
    bases = bases or {name: MODELS[name] for name in BASE_MODELS}
    names = sorted(bases)
    unit = unit_rows(n, seed, start, stop, 2 + len(ranges))
    seeds = noise_seeds(seed, start, stop)
    samples = []
    for i, row in enumerate(unit):
        base = names[min(int(row[0] * len(names)), len(names) - 1)]
        delay = min(int(row[1] * (MAX_DELAY_SAMPLES + 1)), MAX_DELAY_SAMPLES)
        values = {name: draw(lo, hi, u) for (name, lo, hi), u in
                  zip(ranges, row[2:], strict=True)}
        pert = Perturbations(delay_samples=delay, seed=int(seeds[i]), **values)
        samples.append(EnvelopeSample(start + i, base, pert, bases[base]))
    return samples


def sample_envelope(n: int, seed: int, bases: dict[str, HammersteinModel] | None = None,
                    envelope: str = "standard") -> list[EnvelopeSample]:
    """``n`` plants of the envelope, the same for the same seed.

    One Latin-hypercube dimension picks the base model (the thesis's two, or ``bases``) and
    one the delay (0..3 samples), each in equal shares; the others the continuous ranges of
    ``envelope`` (:data:`ENVELOPES`). Each plant's noise has a seed of its own. The whole of
    :func:`sample_slice`: a campaign's chunk draws its slice alone.

    Raises
    ------
    K2GenError
        When ``n`` is not a positive integer or ``envelope`` is not one of :data:`ENVELOPES`.

    Examples
    --------
    >>> sorted({s.base for s in sample_envelope(4, seed=1)})
    ['single', 'three-region']

    """
    if isinstance(n, bool) or not isinstance(n, int) or n <= 0:
        raise K2GenError("samples", "an integer > 0", n)
    return sample_slice(n, seed, 0, n, bases, envelope)
