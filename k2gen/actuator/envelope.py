"""The realistic actuator envelope of docs/requirements.md §7, and samples of it.

Every shipped controller must meet the requirements over this envelope. A sample is one
plant: a base model and one value of every perturbation. Samples come from a Latin
hypercube (``scipy.stats.qmc``), so that a few hundred already cover every range evenly,
and the same seed always gives the same plants.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import qmc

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
MAX_DELAY_SAMPLES = 3
BASE_MODELS = ("single", "three-region")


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
        out.update({name: float(getattr(self.pert, name)) for name, _, _ in RANGES})
        out["seed"] = self.pert.seed
        return out


def sample_envelope(n: int, seed: int,
                    bases: dict[str, HammersteinModel] | None = None) -> list[EnvelopeSample]:
    """``n`` plants of the envelope, the same for the same seed.

    One Latin-hypercube dimension picks the base model (the thesis's two, or ``bases``) and
    one the delay (0..3 samples), each in equal shares; the others the continuous ranges.
    Each plant's noise has a seed of its own.

    Raises
    ------
    K2GenError
        When ``n`` is not a positive integer.

    Examples
    --------
    >>> [s.base for s in sample_envelope(4, seed=1)]
    ['single', 'single', 'three-region', 'three-region']

    """
    if isinstance(n, bool) or not isinstance(n, int) or n <= 0:
        raise K2GenError("samples", "an integer > 0", n)
    bases = bases or {name: MODELS[name] for name in BASE_MODELS}
    names = sorted(bases)
    unit = qmc.LatinHypercube(d=2 + len(RANGES), seed=seed).random(n)
    noise_seeds = np.random.default_rng(seed).integers(0, 2**31 - 1, size=n)
    samples = []
    for i, row in enumerate(unit):
        base = names[min(int(row[0] * len(names)), len(names) - 1)]
        delay = min(int(row[1] * (MAX_DELAY_SAMPLES + 1)), MAX_DELAY_SAMPLES)
        values = {name: float(lo + (hi - lo) * u) for (name, lo, hi), u in
                  zip(RANGES, row[2:], strict=True)}
        pert = Perturbations(delay_samples=delay, seed=int(noise_seeds[i]), **values)
        samples.append(EnvelopeSample(i, base, pert, bases[base]))
    return samples
