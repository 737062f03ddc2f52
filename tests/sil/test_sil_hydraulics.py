"""The SIL's plants with the clutch's hydraulics: one per effect, one step each, RMS du shown."""

from __future__ import annotations

import math

import pytest

from k2gen.actuator.model import SINGLE_MODEL, time_optimal_rise_s
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.sil.suite import HYDRAULIC_CASES, optimal_rise_ms, run_sil_suite


def test_one_case_per_effect_each_bit_exact_with_its_command_activity() -> None:
    fields = set()
    for case in HYDRAULIC_CASES:
        pert = case.make().pert
        assert pert.hydraulics and len(case.levels) == 1
        fields |= {k for k in ("fill_volume_ma_s", "dump_ratio", "flow_limit_bar_per_s",
                               "line_freq_hz", "sensor_filter_s", "leak_drop_frac")
                   if getattr(pert, k) != getattr(Perturbations(), k)}
    assert len(fields) == len(HYDRAULIC_CASES) == 6  # every effect, one each
    result = run_sil_suite("k2_cmpc", plant_cases=HYDRAULIC_CASES)
    assert len(result.bit_exact) == 6 and all(result.bit_exact.values())
    assert len(result.step_rows) == 6 and not result.tracking_rows
    assert all(math.isfinite(r.du_rms_ma) for r in result.step_rows)
    assert "RMS du mA" in result.report_md and "+ line 40 Hz" in result.report_md


def test_a_hydraulic_plant_s_time_optimal_rise_is_its_own() -> None:
    level = 0.25 * 42.0
    nominal = optimal_rise_ms(Plant(SINGLE_MODEL), level)
    assert nominal == pytest.approx(time_optimal_rise_s(SINGLE_MODEL, level) * 1e3)  # 37 ms
    limited = optimal_rise_ms(Plant(SINGLE_MODEL, Perturbations(flow_limit_bar_per_s=100.0)),
                              level)
    assert limited > 2 * nominal  # 0.8 x 10.5 bar at 100 bar/s is 84 ms
