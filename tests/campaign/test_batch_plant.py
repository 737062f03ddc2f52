"""The vectorised plant equals the reference Plant, sample for sample, on every perturbation."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from k2gen.actuator.batch_plant import BatchPlant
from k2gen.actuator.envelope import sample_envelope
from k2gen.actuator.model import SINGLE_MODEL, THREE_REGION_MODEL
from k2gen.actuator.plant import Perturbations, Plant


def _commands(n_samples: int, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    levels = rng.uniform(0.0, 1000.0, size=(n_samples // 100 + 1, n))
    u = np.repeat(levels, 100, axis=0)[:n_samples]
    u[rng.random(u.shape) < 0.01] = 1500.0  # beyond U_max now and then: the driver clamps
    return u


@pytest.mark.parametrize("seed", [1, 2])
def test_every_envelope_sample_follows_its_reference_plant(seed: int) -> None:
    samples = sample_envelope(48, seed=seed)
    plants = [(s.model, s.pert) for s in samples]
    # the model's own delay and lag (a model file) too
    plants.append((replace(THREE_REGION_MODEL, delay_samples=2, lag_s=3e-3),
                   Perturbations(delay_samples=1, current_lag_s=1e-3, noise_sigma_bar=0.02,
                                 blend_width_bar=1.0, seed=5)))
    batch = BatchPlant(plants)
    singles = [Plant(m, p) for m, p in plants]
    u = _commands(2000, len(plants), seed)
    worst_meas = worst_p = 0.0
    for k in range(len(u)):
        meas = batch.measure()
        single_meas = np.array([s.measure() for s in singles])
        worst_meas = max(worst_meas, float(np.max(np.abs(meas - single_meas))))
        batch.step(u[k])
        for s, uk in zip(singles, u[k], strict=True):
            s.step(float(uk))
        worst_p = max(worst_p, float(np.max(np.abs(batch.p_bar -
                                                   np.array([s.p_bar for s in singles])))))
    assert worst_p <= 1e-12 and worst_meas <= 1e-12
    assert np.max(batch.p_bar) > 5.0  # the plants were driven, not left at rest


def test_blend_and_drift_change_the_plant() -> None:
    from k2gen.actuator.plant import blended

    regions = list(THREE_REGION_MODEL.regions)
    mid = blended(regions, 21.0, 2.0)  # on the boundary: half of each side
    assert mid[0] == pytest.approx(0.5 * (regions[1].pole + regions[2].pole))
    assert blended(regions, 19.9, 2.0)[0] == regions[1].pole
    assert blended(regions, 22.1, 2.0)[0] == regions[2].pole
    u = np.full(1500, 725.0)  # settles at 20.2 bar, inside the blend around 21 bar
    finals = {}
    for name, model, pert in (
            ("plain", THREE_REGION_MODEL, Perturbations()),
            ("blend", THREE_REGION_MODEL, Perturbations(blend_width_bar=2.0)),
            ("single", SINGLE_MODEL, Perturbations()),
            ("drift", SINGLE_MODEL, Perturbations(drift_gain_frac=0.15))):
        plant = Plant(model, pert)
        for uk in u:
            plant.step(uk)
        finals[name] = plant.p_bar
    assert abs(finals["blend"] - finals["plain"]) > 0.1
    # the gain has grown by 15 % at the end of the run; the pressure follows it with the
    # valve's lag (163 ms on the single model)
    assert finals["drift"] == pytest.approx(1.15 * finals["single"], rel=0.02)


def test_a_batch_needs_one_sampling_period() -> None:
    from k2gen.actuator.model import Limits
    from k2gen.errors import K2GenError

    other = replace(SINGLE_MODEL, limits=Limits(ts_s=2e-3))
    with pytest.raises(K2GenError, match="ts_s"):
        BatchPlant([(SINGLE_MODEL, Perturbations()), (other, Perturbations())])


#: one docs/requirements.md §8 effect each, at a hard end of its range, and all together
HYDRAULIC_EFFECTS = {
    "fill": Perturbations(fill_volume_ma_s=40.0),
    "dump": Perturbations(dump_ratio=0.4),
    "flow limit": Perturbations(flow_limit_bar_per_s=300.0),
    "line": Perturbations(line_freq_hz=30.0, line_damping=0.3),
    "sensor filter": Perturbations(sensor_filter_s=5e-3, noise_sigma_bar=0.05,
                                   quant_step_bar=0.01, seed=3),
    "leak": Perturbations(leak_drop_frac=0.2, leak_time_s=0.4),
    "all": Perturbations(fill_volume_ma_s=5.0, dump_ratio=0.5, flow_limit_bar_per_s=500.0,
                         line_freq_hz=100.0, line_damping=0.7, sensor_filter_s=1e-3,
                         leak_drop_frac=0.1, leak_time_s=0.7, delay_samples=2,
                         current_lag_s=3e-3, blend_width_bar=1.0, drift_gain_frac=0.1,
                         noise_sigma_bar=0.02, seed=9),
}


def _agree(plants, u: np.ndarray) -> tuple[float, float]:
    batch = BatchPlant(plants)
    singles = [Plant(m, p) for m, p in plants]
    worst_meas = worst_p = 0.0
    for k in range(len(u)):
        meas = batch.measure()
        worst_meas = max(worst_meas, float(np.max(np.abs(
            meas - np.array([s.measure() for s in singles])))))
        batch.step(u[k])
        for s, uk in zip(singles, u[k], strict=True):
            s.step(float(uk))
        worst_p = max(worst_p, float(np.max(np.abs(batch.p_bar -
                                                   np.array([s.p_bar for s in singles])))))
    assert np.max(batch.p_bar) > 5.0
    return worst_p, worst_meas


@pytest.mark.parametrize("effect", sorted(HYDRAULIC_EFFECTS))
def test_each_hydraulic_effect_follows_its_reference_plant(effect: str) -> None:
    # the effect on both bases, in one batch with plants without it (each instance its own)
    plants = [(m, HYDRAULIC_EFFECTS[effect]) for m in (SINGLE_MODEL, THREE_REGION_MODEL)]
    plants += [(SINGLE_MODEL, Perturbations()), (THREE_REGION_MODEL, Perturbations(seed=2))]
    worst_p, worst_meas = _agree(plants, _commands(1500, len(plants), 11))
    assert worst_p <= 1e-12 and worst_meas <= 1e-12


def test_hydraulics_envelope_samples_follow_their_reference_plants() -> None:
    samples = sample_envelope(24, seed=3, envelope="hydraulics")
    worst_p, worst_meas = _agree([(s.model, s.pert) for s in samples],
                                 _commands(1500, len(samples), 4))
    assert worst_p <= 1e-12 and worst_meas <= 1e-12
