"""Robust by default (issue 14): the corners of docs/requirements.md §7's envelope and a fixed-seed
campaign per shipped controller (300 plants in ``make test``, 3000 in ``make check``), with
its default calibration, in the campaign's default engine (k2gen.campaign.engine).

Every shipped controller (k2_ampc, its siblings, k2_cmpc, k2_alqr and k2_mmpc, all behind
the valve bank) must meet the criterion on at least 98 % of the runs and on every corner
(docs/robustness.md has the 10,000-plant numbers).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from k2gen.actuator.envelope import sample_envelope
from k2gen.campaign.corners import corner_samples
from k2gen.campaign.engine import run_chunk
from k2gen.controllers import catalogue
from tests.campaign.test_activity import QUIET, REQUIRED_QUIET

ROBUST = catalogue.shipped_names()
REQUIRED_PASS = 0.98
#: envelope plants per controller: a few hundred in ``make test``, thousands in ``make check``
SAMPLES = [300, pytest.param(3000, marks=pytest.mark.slow)]
SEED = 14


def _reachable(rows: list[dict]) -> list[dict]:
    return [r for r in rows if r["reachable"]]


@functools.cache
def _campaign(prefix: str, samples: int) -> tuple[dict, ...]:
    """The reachable runs of the fixed-seed campaign, run once for every test of it."""
    return tuple(_reachable(run_chunk(prefix, sample_envelope(samples, SEED))))


def _describe(r: dict) -> str:
    return (f"{r['base']} delay {r['delay_samples']} lag {r['current_lag_s'] * 1e3:g} ms "
            f"gain x{r['gain_factor']} tau x{r['time_constant_factor']} at "
            f"{r['level_pct']} %: overshoot {r['overshoot_pct']:.1f} %, rise "
            f"{r['rise_ms']:g} ms, settle {r['settle_ms']:g} ms")


def test_the_corner_set_is_the_issue_s() -> None:
    corners = corner_samples()
    assert len(corners) == 32
    keys = {(c.base, c.pert.delay_samples, c.pert.current_lag_s, c.pert.gain_factor,
             c.pert.time_constant_factor) for c in corners}
    assert len(keys) == 32
    assert {c.pert.noise_sigma_bar for c in corners} == {0.05}


@pytest.mark.parametrize("prefix", ROBUST)
def test_every_corner_meets_the_criterion(prefix: str) -> None:
    rows = _reachable(run_chunk(prefix, corner_samples()))
    failed = [_describe(r) for r in rows if not r["passed"]]
    assert len(rows) >= 80 and not failed, failed


@pytest.mark.parametrize("samples", SAMPLES)
@pytest.mark.parametrize("prefix", ROBUST)
def test_at_least_98_percent_of_a_fixed_seed_campaign(prefix: str, samples: int) -> None:
    rate = float(np.mean([r["passed"] for r in _campaign(prefix, samples)]))
    assert rate >= REQUIRED_PASS, f"{prefix}: {100 * rate:.2f} %"


@pytest.mark.parametrize("prefix", QUIET)
def test_nearly_every_envelope_plant_is_quiet(prefix: str) -> None:
    # docs/requirements.md §9 on the same campaign (tests/campaign/test_activity.py has
    # the holds)
    rate = float(np.mean([r["activity_ok"] for r in _campaign(prefix, 300)]))
    assert rate >= REQUIRED_QUIET, f"{prefix}: {100 * rate:.1f} %"
