"""Identify recovers the plant it was logged from, within stated tolerances."""

from __future__ import annotations

import math

import numpy as np
import pytest

from k2gen.actuator.model import THREE_REGION_MODEL
from k2gen.identify.fit import IdentifySettings, identify
from k2gen.identify.logs import read_log
from tests.identify.conftest import DELAYED_TRUTH


def _tau_s(reg, ts_s):
    return -ts_s / math.log(reg.pole)


def _steady_gain(reg):
    return reg.gain_bar_per_ma / (1.0 - reg.pole)


def assert_recovers(model, truth, u_max_ma=1000.0):
    assert model.delay_samples == truth.delay_samples
    assert model.lag_s == pytest.approx(truth.lag_s, abs=1e-3)
    assert len(model.regions) == len(truth.regions)
    ts = truth.limits.ts_s
    for got, want in zip(model.regions, truth.regions, strict=True):
        assert got.u_dz_ma == pytest.approx(want.u_dz_ma, abs=0.01 * u_max_ma)
        assert _steady_gain(got) == pytest.approx(_steady_gain(want), rel=0.05)
        assert _tau_s(got, ts) == pytest.approx(_tau_s(want, ts), rel=0.05)


def test_fixed_bands_recover_delay_lag_and_every_region_from_mdf(bench_logs) -> None:
    steps, _ = bench_logs["delayed"]
    assert_recovers(identify(read_log(steps), IdentifySettings(bands=(5.25, 21.0))),
                    DELAYED_TRUTH)


@pytest.mark.slow  # the search over region boundaries: minutes on 2 cores
def test_automatic_regions_recover_the_truth_and_its_boundaries(bench_logs) -> None:
    steps, _ = bench_logs["delayed"]
    model = identify(read_log(steps), IdentifySettings(regions=3))
    assert_recovers(model, DELAYED_TRUTH)
    uppers = [r.p_upper_bar for r in model.regions[:-1]]
    assert uppers == pytest.approx([5.25, 21.0], abs=0.05 * 42.0)


def test_csv_log_identifies_as_the_same_log_in_mdf(bench_logs) -> None:
    steps_mdf, _ = bench_logs["three"]
    from_csv, from_mdf = (identify(read_log(p), IdentifySettings(bands=(5.25, 21.0)))
                          for p in (steps_mdf.with_suffix(".csv"), steps_mdf))
    assert_recovers(from_csv, THREE_REGION_MODEL)
    assert from_csv == from_mdf


def test_a_slower_sampling_period_is_identified_at_its_own_ts() -> None:
    from dataclasses import replace

    from k2gen.actuator.model import Limits
    from k2gen.actuator.plant import Perturbations, Plant, drifted_region
    from k2gen.identify.excitation import plant_log

    ts = 2e-3
    # the same valve sampled every 2 ms: poles squared, gains rescaled
    regions = tuple(drifted_region(replace(r, pole=r.pole ** 2,
                                           gain_bar_per_ma=r.gain_bar_per_ma * (1 + r.pole)),
                                   Perturbations(), ts) for r in THREE_REGION_MODEL.regions)
    truth = replace(THREE_REGION_MODEL, regions=regions, limits=Limits(ts_s=ts),
                    delay_samples=1)
    from tests.identify.conftest import excitation

    log = plant_log(Plant(truth, Perturbations(noise_sigma_bar=0.05, seed=7)), excitation(ts))
    assert log.ts_s == pytest.approx(ts)
    model = identify(log, IdentifySettings(bands=(5.25, 21.0)))
    assert model.limits.ts_s == pytest.approx(ts)
    assert_recovers(model, truth)


def test_simulator_equals_the_reference_plant(bench_logs) -> None:
    from k2gen.actuator.plant import Plant
    from k2gen.identify.excitation import plant_log
    from k2gen.identify.simulate import simulate_model
    from tests.identify.conftest import excitation

    u = excitation()
    log = plant_log(Plant(DELAYED_TRUTH), u)  # no noise: the log is the plant itself
    np.testing.assert_allclose(simulate_model(DELAYED_TRUTH, u), log.p_bar, rtol=0, atol=1e-12)
