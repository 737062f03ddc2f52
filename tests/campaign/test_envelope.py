"""The envelopes: the standard one's draws fixed, the hydraulic one reproducible and whole, any
slice of a draw drawn alone equal to the same slice of the whole."""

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
    sample_slice,
)
from k2gen.errors import K2GenError

#: SHA-256 of the standard envelope's draws (seed 11, 200 plants) since the counter-based
#: hypercube (issue 26; the scipy hypercube's before it was 62c91518...): ``--envelope
#: standard`` must keep giving the same plants for the same seed
STANDARD_SEED_11_SHA256 = "8b16db99f2b5b8c26b943b9abf44d540e2cf43654135d8cd182730dcb7e71210"


def _draws(samples) -> list[tuple]:
    return [(s.base, s.pert.delay_samples, s.pert.seed, *(getattr(s.pert, n) for n, _, _ in RANGES))
            for s in samples]


def test_the_standard_envelope_draws_the_same_plants_for_a_seed() -> None:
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


def test_a_slice_drawn_alone_is_that_slice_of_the_whole_draw() -> None:
    # what lets a worker draw only its chunk's plants: the same plants for any chunking
    for envelope in ("standard", "hydraulics"):
        whole = sample_envelope(100, seed=3, envelope=envelope)
        for start, stop in ((0, 1), (37, 64), (64, 100), (99, 100), (50, 50)):
            part = sample_slice(100, 3, start, stop, envelope=envelope)
            assert [(s.index, s.base, s.pert) for s in part] == \
                [(s.index, s.base, s.pert) for s in whole[start:stop]]
    assert len({s.pert.seed for s in sample_envelope(1000, seed=3)}) == 1000
    with pytest.raises(K2GenError, match="slice"):
        sample_slice(10, 3, 5, 11)


def test_an_unknown_envelope_is_refused() -> None:
    with pytest.raises(K2GenError, match="envelope"):
        sample_envelope(4, seed=1, envelope="hydraulic")
    assert sorted(ENVELOPES) == ["hydraulics", "standard"]
