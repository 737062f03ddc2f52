"""The corners of the envelopes every shipped controller must pass (issues 14 and 27).

§7's (:func:`corner_samples`): delay 0 and 3 samples, current lag 0 and 5 ms, gain
and time-constant scales 0.7 and 1.3, on each base model, with 0.05 bar of sensor noise (the
other perturbations off). §8's (:func:`hydraulic_corner_samples`): one hydraulic
effect at a time at each end of its range (:data:`HYDRAULIC_CORNERS`), on each base model,
with delay 0 and 3 samples and lag 0 and 5 ms, the same noise. Each corner has a noise seed
of its own, fixed, so the verdicts repeat.
"""

from __future__ import annotations

import itertools
from dataclasses import replace

from k2gen.actuator.envelope import BASE_MODELS, MAX_DELAY_SAMPLES, EnvelopeSample
from k2gen.actuator.model import MODELS, HammersteinModel
from k2gen.actuator.plant import Perturbations

CORNER_DELAYS = (0, MAX_DELAY_SAMPLES)
CORNER_LAGS_S = (0.0, 5e-3)
CORNER_SCALES = (0.7, 1.3)
CORNER_NOISE_BAR = 0.05
#: docs/requirements.md §8's corners: one effect each, at an end of its range. An end where the
#: effect is off (dump ratio 1, no flow limit, no filter, no leak) is §7's plant and
#: not repeated; the line has two ends in frequency and two in damping, the leak two in time.
HYDRAULIC_CORNERS = (
    ("fill 5 mA*s", {"fill_volume_ma_s": 5.0}),
    ("fill 40 mA*s", {"fill_volume_ma_s": 40.0}),
    ("dump x0.4", {"dump_ratio": 0.4}),
    ("flow 300 bar/s", {"flow_limit_bar_per_s": 300.0}),
    ("line 30 Hz z 0.3", {"line_freq_hz": 30.0, "line_damping": 0.3}),
    ("line 30 Hz z 0.7", {"line_freq_hz": 30.0, "line_damping": 0.7}),
    ("line 100 Hz z 0.3", {"line_freq_hz": 100.0, "line_damping": 0.3}),
    ("line 100 Hz z 0.7", {"line_freq_hz": 100.0, "line_damping": 0.7}),
    ("filter 5 ms", {"sensor_filter_s": 5e-3}),
    ("leak -20 % at 0.4 s", {"leak_drop_frac": 0.2, "leak_time_s": 0.4}),
    ("leak -20 % at 1.0 s", {"leak_drop_frac": 0.2, "leak_time_s": 1.0}),
)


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


def hydraulic_corner_samples(bases: dict[str, HammersteinModel] | None = None
                             ) -> list[EnvelopeSample]:
    """Every §8 corner on every base model, delay 0/3, lag 0/5 ms: 44 per base.

    Examples
    --------
    >>> corners = hydraulic_corner_samples()
    >>> len(corners), corners[0].pert.fill_volume_ma_s, corners[-1].pert.leak_time_s
    (88, 5.0, 1.0)

    """
    bases = bases or {name: MODELS[name] for name in BASE_MODELS}
    out = []
    combos = itertools.product(sorted(bases), HYDRAULIC_CORNERS, CORNER_DELAYS, CORNER_LAGS_S)
    for i, (base, (_, effect), delay, lag) in enumerate(combos):
        pert = Perturbations(noise_sigma_bar=CORNER_NOISE_BAR, delay_samples=delay,
                             current_lag_s=lag, seed=2000 + i, **effect)
        out.append(EnvelopeSample(i, base, pert, bases[base]))
    return out


def corner_name(sample: EnvelopeSample) -> str:
    """A corner's hydraulic effect by its name in :data:`HYDRAULIC_CORNERS` ("-": none)."""
    for name, effect in HYDRAULIC_CORNERS:
        if all(getattr(sample.pert, k) == v for k, v in effect.items()):
            return name
    return "-"



def under_seeds(sample: EnvelopeSample, seeds: list[int], first_index: int = 0
                ) -> list[EnvelopeSample]:
    """``sample``'s plant once per noise seed of ``seeds``, indexed from ``first_index``.

    A corner has one noise seed; the same plant under others says whether it passes by
    the luck of the draw (:mod:`k2gen.studies.corner_noise`, docs/hydraulics.md).
    """
    return [EnvelopeSample(first_index + k, sample.base, replace(sample.pert, seed=s),
                           sample.model) for k, s in enumerate(seeds)]
