"""The C batch plant equals the numpy batch plant open loop, on every kind of perturbation.

Same commands, same counter-based noise draws. Instances without a drift within the run are
equal bit for bit (every constant comes from the numpy plant); a drifting instance calls
exp at each sample, where numpy's and the C library's may differ in the last bit, so it is
held to 1e-12 bar, in the pressure and in the measurement (a quantization step flipped by
such a difference would show as a whole step).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from k2gen.actuator.batch_plant import BatchPlant
from k2gen.actuator.envelope import sample_envelope
from k2gen.actuator.model import SINGLE_MODEL, THREE_REGION_MODEL
from k2gen.actuator.noise import normals
from k2gen.actuator.plant import Perturbations
from k2gen.native.plant import CBatchPlant

#: one entry per perturbation of docs/requirements.md §7 and effect of §8, then all at once
EFFECTS = {
    "noise": Perturbations(noise_sigma_bar=0.05, seed=4),
    "quantization": Perturbations(quant_step_bar=0.05, noise_sigma_bar=0.01, seed=5),
    "delay": Perturbations(delay_samples=7),
    "current lag": Perturbations(current_lag_s=4e-3),
    "hysteresis": Perturbations(hysteresis_ma=30.0),
    "drift factors": Perturbations(time_constant_factor=1.6, gain_factor=0.8,
                                   dead_zone_factor=1.3),
    "drift in the run": Perturbations(drift_time_constant_frac=0.3, drift_gain_frac=-0.2),
    "blend": Perturbations(blend_width_bar=2.0),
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
                         current_lag_s=3e-3, hysteresis_ma=10.0, blend_width_bar=1.0,
                         drift_gain_frac=0.1, noise_sigma_bar=0.02, quant_step_bar=0.01,
                         seed=9),
}


def _commands(n_samples: int, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    levels = rng.uniform(0.0, 1000.0, size=(n_samples // 100 + 1, n))
    u = np.repeat(levels, 100, axis=0)[:n_samples]
    u[rng.random(u.shape) < 0.01] = 1500.0  # beyond U_max now and then: the driver clamps
    return u


def _compare(plants, u: np.ndarray) -> None:
    ref, c = BatchPlant(plants, noise="counter"), CBatchPlant(plants)
    drifting = np.array([bool(p.drift_time_constant_frac or p.drift_gain_frac)
                         for p in ref.perts])
    worst = 0.0
    for k in range(len(u)):
        m_ref, m_c = ref.measure(), c.measure()
        assert np.array_equal(m_ref[~drifting], m_c[~drifting]), k
        ref.step(u[k])
        c.step(u[k])
        p_ref, p_c = ref.p_bar, c.p_bar
        assert np.array_equal(p_ref[~drifting], p_c[~drifting]), k
        worst = max(worst, float(np.max(np.abs(m_ref - m_c), initial=0.0)),
                    float(np.max(np.abs(p_ref - p_c), initial=0.0)))
    assert worst <= 1e-12
    assert np.max(ref.p_bar) > 5.0  # the plants were driven, not left at rest


def test_the_noise_is_the_same_stream_in_c_and_numpy() -> None:
    c = CBatchPlant([(SINGLE_MODEL, Perturbations())])
    seeds = np.array([0, 1, 2**31 - 2, 123456789])
    draws = normals(seeds, 5, 3000)
    for seed, row in zip(seeds, draws, strict=True):
        assert np.array_equal(row, c.normals(int(seed), 5, 3000))
    # a standard normal, and a stream of its own per seed
    assert abs(float(np.mean(draws))) < 0.03 and abs(float(np.std(draws)) - 1.0) < 0.02
    assert abs(float(np.corrcoef(draws[0], draws[1])[0, 1])) < 0.1


@pytest.mark.parametrize("effect", sorted(EFFECTS))
def test_each_perturbation_c_plant_equals_numpy(effect: str) -> None:
    # the effect on both bases, in one batch with plants without it (each instance its own)
    pert = EFFECTS[effect]
    plants = [(m, pert) for m in (SINGLE_MODEL, THREE_REGION_MODEL)]
    plants += [(SINGLE_MODEL, Perturbations()), (THREE_REGION_MODEL, Perturbations(seed=2))]
    _compare(plants, _commands(1600, len(plants), 11))


@pytest.mark.parametrize("envelope", ["standard", "hydraulics"])
def test_envelope_samples_c_plant_equals_numpy(envelope: str) -> None:
    samples = sample_envelope(32, seed=3, envelope=envelope)
    plants = [(s.model, s.pert) for s in samples]
    # a model file's own delay and lag too
    plants.append((replace(THREE_REGION_MODEL, delay_samples=2, lag_s=3e-3),
                   Perturbations(delay_samples=1, current_lag_s=1e-3, noise_sigma_bar=0.02,
                                 blend_width_bar=1.0, seed=5)))
    _compare(plants, _commands(1600, len(plants), 4))


def test_the_c_plant_does_not_depend_on_its_batch() -> None:
    samples = sample_envelope(8, seed=5, envelope="hydraulics")
    plants = [(s.model, s.pert) for s in samples]
    u = _commands(800, len(plants), 6)
    whole, alone = CBatchPlant(plants), CBatchPlant(plants[3:4])
    for k in range(len(u)):
        assert whole.measure()[3] == alone.measure()[0]
        whole.step(u[k])
        alone.step(u[k, 3:4])
    assert whole.p_bar[3] == alone.p_bar[0]
