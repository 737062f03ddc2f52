from __future__ import annotations

import math

import numpy as np
import pytest

from k2gen.actuator.model import (
    LIMITS,
    SINGLE_MODEL,
    THREE_REGION_MODEL,
    FirstOrderRegion,
    HammersteinModel,
    Limits,
)
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.errors import K2GenError


def test_steady_pressures_match_the_spec() -> None:
    reg = SINGLE_MODEL.regions[0]
    assert reg.steady_pressure_bar(LIMITS.u_max_ma) == pytest.approx(41.7, abs=0.05)
    assert THREE_REGION_MODEL.regions[-1].steady_pressure_bar(1000.0) == pytest.approx(42.0,
                                                                                       abs=0.05)


def test_region_is_chosen_by_pressure() -> None:
    assert THREE_REGION_MODEL.region(0.0).u_dz_ma == 337.0901
    assert THREE_REGION_MODEL.region(0.125 * 42.0).u_dz_ma == 367.69
    assert THREE_REGION_MODEL.region(21.0).u_dz_ma == 421.179


@pytest.mark.parametrize("kwargs,field", [({"u_max_ma": 0.0}, "u_max_ma"),
                                          ({"ts_s": math.nan}, "ts_s")])
def test_bad_limits_name_the_field(kwargs, field) -> None:
    with pytest.raises(K2GenError) as exc:
        Limits(**kwargs)
    assert exc.value.field == field


def test_unstable_pole_is_refused() -> None:
    with pytest.raises(K2GenError, match="pole"):
        FirstOrderRegion(u_dz_ma=300.0, pole=1.0, gain_bar_per_ma=1e-3)
    with pytest.raises(K2GenError, match="regions"):
        HammersteinModel("x", (FirstOrderRegion(300.0, 0.9, 1e-3, p_upper_bar=5.0),))


def test_plant_follows_the_model_exactly_without_perturbations() -> None:
    plant = Plant(SINGLE_MODEL)
    p = 0.0
    for u in (1000.0, 800.0, 300.0, 500.0):
        plant.step(u)
        p = 0.9939 * p + 4.1746e-4 * max(0.0, u - 389.9676)
        assert plant.p_bar == p


def test_delay_holds_the_command_back_by_d_samples() -> None:
    plant = Plant(SINGLE_MODEL, Perturbations(delay_samples=3))
    for _ in range(3):
        plant.step(1000.0)
        assert plant.p_bar == 0.0
    plant.step(1000.0)
    assert plant.p_bar > 0.0


def test_current_lag_and_hysteresis_slow_the_valve() -> None:
    fast = Plant(SINGLE_MODEL)
    lagged = Plant(SINGLE_MODEL, Perturbations(current_lag_s=3e-3))
    play = Plant(SINGLE_MODEL, Perturbations(hysteresis_ma=100.0))
    for plant in (fast, lagged, play):
        for _ in range(20):
            plant.step(800.0)
    assert lagged.p_bar < fast.p_bar
    assert play.p_bar < fast.p_bar
    # inside the band a small reversal does not move the valve
    before = play._i_valve_ma
    play.step(760.0)
    assert play._i_valve_ma == before


def test_noise_and_quantization_are_seeded_and_repeatable() -> None:
    pert = Perturbations(noise_sigma_bar=0.05, quant_step_bar=0.01, seed=4)
    a, b = Plant(SINGLE_MODEL, pert), Plant(SINGLE_MODEL, pert)
    ra = [a.measure() for _ in range(100)]
    rb = [b.measure() for _ in range(100)]
    assert ra == rb
    assert np.std(ra) == pytest.approx(0.05, rel=0.3)
    assert all(abs(v / 0.01 - round(v / 0.01)) < 1e-9 for v in ra)


def test_drift_factors_change_time_constant_gain_and_dead_zone() -> None:
    pert = Perturbations(time_constant_factor=2.0, gain_factor=1.5, dead_zone_factor=1.1)
    reg = Plant(SINGLE_MODEL, pert)._regions[0]
    nominal = SINGLE_MODEL.regions[0]
    tau = -1e-3 / math.log(nominal.pole)
    assert -1e-3 / math.log(reg.pole) == pytest.approx(2 * tau)
    assert reg.steady_pressure_bar(900.0) == pytest.approx(
        1.5 * nominal.gain_bar_per_ma / (1 - nominal.pole) * (900.0 - 1.1 * nominal.u_dz_ma))


@pytest.mark.parametrize("kwargs,field", [({"noise_sigma_bar": -1.0}, "noise_sigma_bar"),
                                          ({"delay_samples": -1}, "delay_samples"),
                                          ({"gain_factor": 0.0}, "gain_factor")])
def test_bad_perturbations_name_the_field(kwargs, field) -> None:
    with pytest.raises(K2GenError) as exc:
        Perturbations(**kwargs)
    assert exc.value.field == field
