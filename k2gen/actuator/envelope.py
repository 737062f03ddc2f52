"""The realistic actuator envelopes of docs/requirements.md §7 and §8, and samples of them.

Every shipped controller must meet the requirements over these envelopes. A sample is one
plant: a base model and one value of every perturbation. Samples come from a Latin
hypercube (``scipy.stats.qmc``), so that a few hundred already cover every range evenly,
and the same seed always gives the same plants.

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


def sample_envelope(n: int, seed: int, bases: dict[str, HammersteinModel] | None = None,
                    envelope: str = "standard") -> list[EnvelopeSample]:
    """``n`` plants of the envelope, the same for the same seed.

    One Latin-hypercube dimension picks the base model (the thesis's two, or ``bases``) and
    one the delay (0..3 samples), each in equal shares; the others the continuous ranges of
    ``envelope`` (:data:`ENVELOPES`). Each plant's noise has a seed of its own.

    Raises
    ------
    K2GenError
        When ``n`` is not a positive integer or ``envelope`` is not one of :data:`ENVELOPES`.

    Examples
    --------
    >>> [s.base for s in sample_envelope(4, seed=1)]
    ['single', 'single', 'three-region', 'three-region']

    """
    if isinstance(n, bool) or not isinstance(n, int) or n <= 0:
        raise K2GenError("samples", "an integer > 0", n)
    if envelope not in ENVELOPES:
        raise K2GenError("envelope", f"one of {sorted(ENVELOPES)}", envelope)
    ranges = ENVELOPES[envelope]
    from scipy.stats import qmc  # here: the CLI reads ENVELOPES without loading scipy

    bases = bases or {name: MODELS[name] for name in BASE_MODELS}
    names = sorted(bases)
    unit = qmc.LatinHypercube(d=2 + len(ranges), seed=seed).random(n)
    noise_seeds = np.random.default_rng(seed).integers(0, 2**31 - 1, size=n)
    samples = []
    for i, row in enumerate(unit):
        base = names[min(int(row[0] * len(names)), len(names) - 1)]
        delay = min(int(row[1] * (MAX_DELAY_SAMPLES + 1)), MAX_DELAY_SAMPLES)
        values = {name: draw(lo, hi, u) for (name, lo, hi), u in
                  zip(ranges, row[2:], strict=True)}
        pert = Perturbations(delay_samples=delay, seed=int(noise_seeds[i]), **values)
        samples.append(EnvelopeSample(i, base, pert, bases[base]))
    return samples
