"""The corners of the envelope every shipped controller must pass (issue 14).

Delay 0 and 3 samples, current lag 0 and 5 ms, gain and time-constant scales 0.7 and 1.3,
on each base model, with 0.05 bar of sensor noise (docs/requirements.md §7's extremes; the other
perturbations off). Each corner has a noise seed of its own, fixed, so the verdicts repeat.
"""

from __future__ import annotations

import itertools

from k2gen.actuator.envelope import BASE_MODELS, MAX_DELAY_SAMPLES, EnvelopeSample
from k2gen.actuator.model import MODELS, HammersteinModel
from k2gen.actuator.plant import Perturbations

CORNER_DELAYS = (0, MAX_DELAY_SAMPLES)
CORNER_LAGS_S = (0.0, 5e-3)
CORNER_SCALES = (0.7, 1.3)
CORNER_NOISE_BAR = 0.05


def corner_samples(bases: dict[str, HammersteinModel] | None = None) -> list[EnvelopeSample]:
    """Every corner on every base model: 16 per base.

    Examples
    --------
    >>> corners = corner_samples()
    >>> len(corners), corners[-1].base, corners[-1].pert.delay_samples
    (32, 'three-region', 3)

    """
    bases = bases or {name: MODELS[name] for name in BASE_MODELS}
    out = []
    combos = itertools.product(sorted(bases), CORNER_DELAYS, CORNER_LAGS_S, CORNER_SCALES,
                               CORNER_SCALES)
    for i, (base, delay, lag, gain, tau) in enumerate(combos):
        pert = Perturbations(noise_sigma_bar=CORNER_NOISE_BAR, delay_samples=delay,
                             current_lag_s=lag, gain_factor=gain, time_constant_factor=tau,
                             seed=1000 + i)
        out.append(EnvelopeSample(i, base, pert, bases[base]))
    return out
