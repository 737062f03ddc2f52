"""The envelopes: the standard one's draws unchanged, the hydraulic one reproducible and whole."""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest

from k2gen.actuator.envelope import (
    ENVELOPES,
    HYDRAULIC_RANGES,
    RANGES,
    sample_envelope,
)
from k2gen.errors import K2GenError

#: SHA-256 of the standard envelope's draws (seed 11, 200 plants) before §8 was added:
#: ``--envelope standard`` must keep giving the same plants for the same seed
STANDARD_SEED_11_SHA256 = "62c91518fc32b55969cd1228126912eca0435107f03c1d24a3d363f5ac6e188f"


def _draws(samples) -> list[tuple]:
    return [(s.base, s.pert.delay_samples, s.pert.seed, *(getattr(s.pert, n) for n, _, _ in RANGES))
            for s in samples]


def test_the_standard_envelope_draws_what_it_drew_before_section_10() -> None:
    rows = _draws(sample_envelope(200, seed=11))
    assert hashlib.sha256(repr(rows).encode()).hexdigest() == STANDARD_SEED_11_SHA256
    assert not any(s.pert.hydraulics for s in sample_envelope(200, seed=11))
    assert _draws(sample_envelope(200, seed=11, envelope="standard")) == rows


def test_the_hydraulics_envelope_is_reproducible_and_covers_every_range() -> None:
    a = sample_envelope(400, seed=5, envelope="hydraulics")
    b = sample_envelope(400, seed=5, envelope="hydraulics")
    assert [s.pert for s in a] == [s.pert for s in b]
    assert [s.pert for s in a] != [s.pert for s in sample_envelope(400, 6, envelope="hydraulics")]
    for name, lo, hi in RANGES + HYDRAULIC_RANGES:
        values = np.array([getattr(s.pert, name) for s in a])
        assert np.all((values >= lo) & (values <= hi)), name
        if math.isinf(hi):  # drawn in the reciprocal: every tenth of (0, 1/lo] is hit
            counts, _ = np.histogram(lo / values, bins=10, range=(0.0, 1.0))
        else:
            counts, _ = np.histogram(values, bins=10, range=(lo, hi))
        assert np.all(counts == 40), name  # a Latin hypercube: equal shares
    assert all(s.pert.hydraulics for s in a)
    assert {s.base for s in a} == {"single", "three-region"}
    assert {s.pert.delay_samples for s in a} == {0, 1, 2, 3}


def test_chunks_are_slices_of_one_draw() -> None:
    # a campaign's chunk i is samples[i*c:(i+1)*c] of one draw: the same plant whatever the
    # chunking, and every row names its sample
    whole = sample_envelope(96, seed=7, envelope="hydraulics")
    for chunk in (32, 48):
        parts = [whole[i:i + chunk] for i in range(0, 96, chunk)]
        assert [s.pert for p in parts for s in p] == [s.pert for s in whole]
    rows = [s.row() for s in whole]
    assert [r["sample"] for r in rows] == list(range(96))
    assert set(rows[0]) >= {name for name, _, _ in HYDRAULIC_RANGES}


def test_an_unknown_envelope_is_refused() -> None:
    with pytest.raises(K2GenError, match="envelope"):
        sample_envelope(4, seed=1, envelope="hydraulic")
    assert sorted(ENVELOPES) == ["hydraulics", "standard"]
