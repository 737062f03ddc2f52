"""The clutch's own hydraulics (docs/requirements.md §8): one physical property per effect.

Each effect alone, on the reference plant; the batch plant's agreement is in
tests/campaign/test_batch_plant.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from k2gen.actuator.hydraulics import KISS_P_BAR, line_matrices
from k2gen.actuator.model import (
    SINGLE_MODEL,
    THREE_REGION_MODEL,
    FirstOrderRegion,
    HammersteinModel,
)
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.errors import K2GenError

TS = 1e-3
#: a valve much faster than the line and the filter (0.22 ms time constant), 10 bar at 500 mA
FAST = HammersteinModel("fast", (FirstOrderRegion(u_dz_ma=0.0, pole=0.01,
                                                  gain_bar_per_ma=10.0 * 0.99 / 500.0),))


def run(plant: Plant, u_ma) -> tuple[np.ndarray, np.ndarray]:
    """True pressure p(k) and reading y(k), k = 0..len(u); u(k) applied after reading y(k)."""
    plant.reset()
    p, y = [plant.p_bar], []
    for u in u_ma:
        y.append(plant.measure())
        plant.step(float(u))
        p.append(plant.p_bar)
    y.append(plant.measure())
    return np.array(p), np.array(y)


def tau_63_ms(p: np.ndarray, start: int = 0) -> float:
    """Time from ``start`` to 63.2 % of the way from p[start] to the final value, ms."""
    p0, p1 = p[start], p[-1]
    frac = (p[start:] - p0) / (p1 - p0)
    return float(np.flatnonzero(frac >= 1.0 - math.exp(-1.0))[0]) * TS * 1e3


def test_every_effect_is_off_by_default() -> None:
    assert not Perturbations().hydraulics
    u = np.full(400, 800.0)
    plain, _ = run(Plant(THREE_REGION_MODEL), u)
    # an effect's other field alone changes nothing (damping without a line, a leak time
    # without a drop)
    off, _ = run(Plant(THREE_REGION_MODEL, Perturbations(line_damping=0.3, leak_time_s=0.1)), u)
    assert plain.tobytes() == off.tobytes()


def test_fill_holds_the_kiss_pressure_until_the_volume_has_flowed_and_happens_once() -> None:
    volume = 20.0  # mA*s
    plant = Plant(SINGLE_MODEL, Perturbations(fill_volume_ma_s=volume))
    w_ma = 1000.0 - SINGLE_MODEL.regions[0].u_dz_ma
    u = np.r_[np.full(300, 1000.0), np.zeros(300), np.full(30, 1000.0)]
    p, _ = run(plant, u)
    n_fill = math.ceil(volume / (w_ma * TS))  # samples of U_max until the integral is reached
    assert np.all(p[:n_fill] <= KISS_P_BAR)
    assert p[n_fill - 1] == pytest.approx(KISS_P_BAR)
    assert p[n_fill + 5] > 2 * KISS_P_BAR
    # the same plant without a fill, shifted by the fill time, is where the filled one is
    nofill, _ = run(Plant(SINGLE_MODEL), u[:300])
    assert p[300] == pytest.approx(nofill[300 - n_fill], rel=0.05)
    # after a release the clutch stays filled: the second apply builds pressure at once
    p_low = p[600]
    assert p[605] - p_low > 0.5


def test_a_dump_falls_with_its_ratio_of_the_rising_time_constant() -> None:
    ratio = 0.4
    u = np.r_[np.full(2000, 900.0), np.zeros(2000)]
    p, _ = run(Plant(SINGLE_MODEL, Perturbations(dump_ratio=ratio)), u)
    tau_rise = tau_63_ms(p[:2001])
    tau_fall = tau_63_ms(p[2000:])
    assert tau_rise == pytest.approx(-TS * 1e3 / math.log(SINGLE_MODEL.regions[0].pole), abs=1)
    assert tau_fall / tau_rise == pytest.approx(ratio, abs=0.01)
    # the steady pressure is the model's: the dump changes the falling dynamics only
    plain, _ = run(Plant(SINGLE_MODEL), u[:2000])
    assert p[2000] == pytest.approx(plain[-1])


def test_the_flow_limit_bounds_the_pressure_rate() -> None:
    u = np.r_[np.full(200, 1000.0), np.zeros(200)]
    free, _ = run(Plant(THREE_REGION_MODEL), u)
    limited, _ = run(Plant(THREE_REGION_MODEL, Perturbations(flow_limit_bar_per_s=300.0)), u)
    assert np.max(np.abs(np.diff(free))) / TS > 600.0  # the plant alone is faster
    assert np.max(np.abs(np.diff(limited))) / TS <= 300.0 * (1 + 1e-12)
    assert np.max(np.diff(limited)) / TS == pytest.approx(300.0)  # and the limit is reached
    assert limited[200] == pytest.approx(free[200], rel=0.02)  # same steady pressure


@pytest.mark.parametrize("freq_hz,damping", [(40.0, 0.3), (90.0, 0.5)])
def test_the_line_rings_at_its_frequency_with_its_overshoot(freq_hz, damping) -> None:
    p, _ = run(Plant(FAST, Perturbations(line_freq_hz=freq_hz, line_damping=damping)),
               np.full(300, 500.0))
    final = p[-1]
    assert final == pytest.approx(10.0, rel=1e-6)  # the line's steady gain is 1
    e = p - final
    peaks = [k for k in range(1, len(e) - 1) if e[k] > e[k - 1] and e[k] >= e[k + 1]
             and e[k] > 1e-3 * final]
    troughs = [k for k in range(1, len(e) - 1) if e[k] < e[k - 1] and e[k] <= e[k + 1]
               and e[k] < -1e-3 * final]
    # half a damped period from the first peak to the first trough
    half_period_s = (troughs[0] - peaks[0]) * TS
    f_damped = freq_hz * math.sqrt(1.0 - damping**2)
    assert 1.0 / (2 * half_period_s) == pytest.approx(f_damped, rel=0.15)
    overshoot = e[peaks[0]] / final
    assert overshoot == pytest.approx(math.exp(-damping * math.pi / math.sqrt(1 - damping**2)),
                                      rel=0.15)


def test_the_line_discretization_is_exact() -> None:
    # the ZOH step response of the discrete line equals the continuous one at the samples
    freq_hz, damping = 60.0, 0.4
    (a00, a01, a10, a11), (b0, b1) = line_matrices(freq_hz, damping, TS)
    wn = 2 * math.pi * freq_hz
    wd = wn * math.sqrt(1 - damping**2)
    x = np.zeros(2)
    for k in range(1, 60):
        x = np.array([a00 * x[0] + a01 * x[1] + b0, a10 * x[0] + a11 * x[1] + b1])
        t = k * TS
        exact = 1 - math.exp(-damping * wn * t) * (math.cos(wd * t)
                                                   + damping * wn / wd * math.sin(wd * t))
        assert x[0] == pytest.approx(exact, abs=1e-12)


def test_the_sensor_filter_delays_the_reading_by_its_time_constant() -> None:
    u = np.full(200, 500.0)
    p, y_plain = run(Plant(FAST), u)
    _, y_filt = run(Plant(FAST, Perturbations(sensor_filter_s=5e-3)), u)
    assert tau_63_ms(y_filt) - tau_63_ms(y_plain) == pytest.approx(5.0, abs=1.0)
    assert y_filt[-1] == pytest.approx(p[-1], rel=1e-6)  # unity steady gain
    # the filter is before quantization: the readings stay on the grid
    _, y_q = run(Plant(FAST, Perturbations(sensor_filter_s=5e-3, quant_step_bar=0.01)), u)
    assert np.allclose(y_q / 0.01, np.round(y_q / 0.01))


def test_the_leak_drops_the_steady_gain_once_at_its_time() -> None:
    drop, t_leak = 0.2, 0.6
    u = np.full(3000, 900.0)
    plain, _ = run(Plant(SINGLE_MODEL), u)
    leak, _ = run(Plant(SINGLE_MODEL, Perturbations(leak_drop_frac=drop, leak_time_s=t_leak)),
                  u)
    k_leak = int(round(t_leak / TS))
    # the same plant up to the leak's sample, a different one from the next
    assert leak[:k_leak + 1].tobytes() == plain[:k_leak + 1].tobytes()
    assert leak[k_leak + 1] < plain[k_leak + 1]
    # the new steady pressure is the dropped gain's, and stays: one change, not a ramp
    assert leak[-1] / plain[-1] == pytest.approx(1.0 - drop, rel=1e-3)
    assert leak[-1] / plain[-1] == pytest.approx(leak[-500] / plain[-500], rel=2e-3)


@pytest.mark.parametrize("kwargs,field", [
    ({"dump_ratio": 0.0}, "dump_ratio"),
    ({"flow_limit_bar_per_s": 0.0}, "flow_limit_bar_per_s"),
    ({"fill_volume_ma_s": -1.0}, "fill_volume_ma_s"),
    ({"line_freq_hz": math.nan}, "line_freq_hz"),
    ({"leak_drop_frac": 1.0}, "leak_drop_frac"),
])
def test_bad_hydraulics_name_the_field(kwargs, field) -> None:
    with pytest.raises(K2GenError) as exc:
        Perturbations(**kwargs)
    assert exc.value.field == field


def test_a_model_file_may_carry_its_hydraulics_and_the_plants_simulate_them(tmp_path) -> None:
    from dataclasses import replace

    from k2gen.actuator.batch_plant import BatchPlant
    from k2gen.actuator.model import read_model_file
    from k2gen.actuator.model_file import model_toml, write_model_file

    own = (("dump_ratio", 0.5), ("line_damping", 0.4), ("line_freq_hz", 50.0))
    valve = replace(THREE_REGION_MODEL, name="bench", hydraulics=own)
    path = write_model_file(valve, tmp_path / "bench.toml")
    assert "[hydraulics]" in model_toml(valve)
    assert read_model_file(path) == valve
    assert "[hydraulics]" not in model_toml(THREE_REGION_MODEL)  # optional: absent when none
    # the plant of the file is the Hammerstein model with those effects
    u = np.r_[np.full(300, 800.0), np.zeros(300)]
    from_file, _ = run(Plant(valve), u)
    by_hand, _ = run(Plant(THREE_REGION_MODEL, Perturbations(**dict(own))), u)
    assert from_file.tobytes() == by_hand.tobytes()
    # a perturbation that sets a field replaces the file's; the others stay
    assert Plant(valve, Perturbations(line_freq_hz=90.0)).pert.line_freq_hz == 90.0
    assert Plant(valve, Perturbations(line_freq_hz=90.0)).pert.dump_ratio == 0.5
    assert BatchPlant([(valve, Perturbations())]).perts[0] == Plant(valve).pert


@pytest.mark.parametrize("table,field", [
    ({"line_freq_hz": -5.0}, "hydraulics.line_freq_hz"),
    ({"leak_drop_frac": 0.1}, "hydraulics.leak_drop_frac"),  # an event, not the valve's
    ({"dump_ratio": "fast"}, "hydraulics.dump_ratio"),
])
def test_a_bad_hydraulics_table_names_its_field(table, field) -> None:
    from k2gen.actuator.model import model_from_mapping
    from k2gen.actuator.model_file import model_to_mapping

    doc = model_to_mapping(SINGLE_MODEL)
    doc["hydraulics"] = table
    with pytest.raises(K2GenError) as exc:
        model_from_mapping(doc, "v.toml")
    assert exc.value.field == f"v.toml: {field}"
