"""Closed loop of the generated C against the reference plants: docs/requirements.md §3 where
physically reachable, bit-exactness against the Python reference, float32 deviation.
``make test`` runs one controller per architecture (and real type), ``make check`` all."""

from __future__ import annotations

import numpy as np
import pytest

from k2gen.actuator.model import LIMITS, SINGLE_MODEL, THREE_REGION_MODEL, time_optimal_rise_s
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.controllers import catalogue
from k2gen.native.ffi import CController
from k2gen.sil.loop import run_closed_loop
from k2gen.sil.metrics import step_metrics
from k2gen.sil.scenarios import step
from k2gen.sil.suite import run_sil_suite
from tests.conftest import tiered

P_MAX, U_MAX = LIMITS.p_max_bar, LIMITS.u_max_ma
#: k2_mmpc has its own SIL checks (tests/sil/test_mmpc.py): its switch needs the
#: three-region valve's tables, and by default it sends k2_cmpc's commands
ADAPTIVE = [p for p in catalogue.shipped_names() if p != "k2_mmpc"]
#: float32 against float64 on the same inputs, compared on the current above the dead zone
#: (0 mA and u_dz both leave the valve shut). Rounding alone stays below one LSB of a
#: 12-bit current driver (U_max / 4096 = 0.24 mA; k2_ampc measures 0.008 mA). Where
#: rounding flips a dead-band or saturation decision by one sample, the estimate differs by
#: one update, which shows as at most a few tenths of a mA (0.57 mA worst, k2_ampc_ug on the
#: three-region plant); 1 mA = 0.1 % U_max bounds both, far inside a valve's hysteresis.
F32_BOUND_MA = 1.0


@pytest.fixture(scope="module", params=tiered(ADAPTIVE))
def suite(request):
    return run_sil_suite(request.param)


def _rows(suite, plant):
    return {r.level_pct: r for r in suite.step_rows if r.plant == plant}


def test_float64_c_equals_reference_in_every_run(suite) -> None:
    assert len(suite.bit_exact) == 21
    assert all(suite.bit_exact.values()), suite.bit_exact


def test_float32_twin_stays_within_one_driver_lsb(suite) -> None:
    worst = max(suite.f32_max_dw_ma.values())
    assert 0.0 < worst <= F32_BOUND_MA


@pytest.mark.parametrize("level", [25, 50])
def test_single_model_meets_the_requirements(suite, level: int) -> None:
    m = _rows(suite, "single")[level].metrics
    assert m.overshoot_pct <= 10.0
    assert m.rise_ms <= 120.0
    assert m.settle_ms <= 120.0
    assert m.ess_pct_pmax <= 0.1


def test_single_model_75_within_one_and_a_half_time_optimal(suite) -> None:
    row = _rows(suite, "single")[75]
    assert row.optimal_rise_ms == pytest.approx(173.0)
    assert row.metrics.rise_ms <= 1.5 * row.optimal_rise_ms
    assert row.metrics.overshoot_pct <= 10.0
    assert row.metrics.ess_pct_pmax <= 0.1


@pytest.mark.parametrize("prefix", tiered(ADAPTIVE))
@pytest.mark.parametrize("level", [25, 50, 75])
def test_three_region_plant_meets_every_requirement(prefix: str, level: int) -> None:
    sc = step(level / 100)
    traj = run_closed_loop(CController(prefix), Plant(THREE_REGION_MODEL), sc)
    m = step_metrics(traj.p_bar, sc.steps[0], sc.ts_s, P_MAX)
    assert m.overshoot_pct <= 10.0
    assert m.rise_ms <= 120.0
    assert m.settle_ms <= 120.0
    assert m.ess_pct_pmax <= 0.1
    assert np.all((traj.u_ma >= 0.0) & (traj.u_ma <= U_MAX))
    assert np.all((traj.p_bar >= 0.0) & (traj.p_bar <= P_MAX))


@pytest.mark.parametrize("prefix", tiered(ADAPTIVE))
@pytest.mark.parametrize("dead_zone_factor", [0.9, 1.1])
@pytest.mark.parametrize("level", [25, 50, 75])
def test_perturbed_plant_no_overshoot_no_offset(prefix: str, level: int,
                                                dead_zone_factor: float) -> None:
    pert = Perturbations(noise_sigma_bar=0.05, delay_samples=2, current_lag_s=3e-3,
                         dead_zone_factor=dead_zone_factor, seed=level)
    sc = step(level / 100)
    traj = run_closed_loop(CController(prefix), Plant(SINGLE_MODEL, pert), sc)
    m = step_metrics(traj.p_bar, sc.steps[0], sc.ts_s, P_MAX)
    assert m.overshoot_pct <= 10.0
    mean_error = np.mean(traj.r_bar[-200:] - traj.p_bar[-200:])
    assert abs(mean_error) <= 0.005 * P_MAX


@pytest.mark.parametrize("prefix", tiered([p + t for p in ADAPTIVE for t in ("", "_f32")]))
@pytest.mark.parametrize("model,level", [(SINGLE_MODEL, 0.5), (THREE_REGION_MODEL, 0.25)])
def test_sixty_seconds_with_noise_no_drift_no_bursting(prefix: str, model, level: float) -> None:
    ctrl = CController(prefix)
    cal = ctrl.calibration
    plant = Plant(model, Perturbations(noise_sigma_bar=0.05, seed=11))
    r = level * P_MAX
    n = int(60.0 / LIMITS.ts_s)
    settle = int(1.0 / LIMITS.ts_s)
    states = np.empty((n, len(ctrl.spec.state)))
    errors = np.empty(n)
    for k in range(n):
        u, _ = ctrl.step(plant.measure(), r)
        states[k] = ctrl.state
        errors[k] = plant.p_bar - r
        plant.step(u)
    assert np.all(np.isfinite(states))
    names = [s.name for s in ctrl.spec.state]
    real = np.float32 if prefix.endswith("_f32") else float
    # the valve bank's correction, in its box
    offset = states[:, names.index("pole_offset")]
    factor = states[:, names.index("gain_factor")]
    assert np.all(np.abs(offset) <= real(cal["pole_offset_max"]))
    assert np.all((factor >= real(cal["gain_factor_min"])) &
                  (factor <= real(cal["gain_factor_max"])))
    if "cov_min" in cal:  # the covariance: bounded, symmetric positive definite
        p11, p12, p22 = (states[:, names.index(n)] for n in ("cov_11", "cov_12", "cov_22"))
        for diag in (p11, p22):
            assert np.all((diag >= np.float32(cal["cov_min"])) & (diag <= cal["cov_max"]))
        assert np.all(p11 * p22 - p12 * p12 > 0.0)
    if "ric_s_pp" in names:  # the Riccati solution: positive definite, never reset
        s_pp, s_pq, s_qq = (states[:, names.index(n)] for n in ("ric_s_pp", "ric_s_pq",
                                                                  "ric_s_qq"))
        assert np.all((s_pp > 0.0) & (s_pp * s_qq - s_pq * s_pq > 0.0))
    assert np.max(np.abs(errors[settle:])) <= 0.02 * P_MAX


def test_time_optimal_rise_is_what_the_spec_says() -> None:
    got = [round(time_optimal_rise_s(m, f * P_MAX) * 1e3)
           for m in (SINGLE_MODEL, THREE_REGION_MODEL) for f in (0.25, 0.5, 0.75)]
    assert got == [37, 90, 173, 11, 25, 37]
