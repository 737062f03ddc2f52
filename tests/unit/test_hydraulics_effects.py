"""The table of what each hydraulic effect costs (docs/hydraulics.md, "What each effect costs")."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from k2gen.actuator.batch_plant import BatchPlant
from k2gen.actuator.envelope import HYDRAULIC_RANGES, RANGES, sample_envelope
from k2gen.campaign.runner import run_chunk
from k2gen.errors import K2GenError
from k2gen.studies.hydraulics_alternatives import hydraulics_criterion
from k2gen.studies.hydraulics_effects import (
    EFFECTS,
    SENSOR_VARIANTS,
    costliest,
    effect_lines,
    effect_summary,
    measure_effects,
    measure_sensor,
    sensor_summary,
    variants,
    without,
)


def test_the_effects_name_every_drawn_hydraulic_field_once() -> None:
    fields = [f for _, names in EFFECTS for f in names]
    assert sorted(fields) == sorted(name for name, _, _ in HYDRAULIC_RANGES)
    assert len(set(fields)) == len(fields)


def test_turning_effects_off_changes_their_fields_alone() -> None:
    sample = sample_envelope(1, 3, envelope="hydraulics")[0]
    assert sample.pert.hydraulics
    everything = without(sample, frozenset(n for n, _ in EFFECTS))
    assert not everything.pert.hydraulics
    for name, _, _ in RANGES:
        assert getattr(everything.pert, name) == getattr(sample.pert, name)
    assert everything.pert.seed == sample.pert.seed
    assert everything.pert.delay_samples == sample.pert.delay_samples
    no_line = without(sample, frozenset({"line"}))
    changed = {f.name for f in dataclasses.fields(sample.pert)
               if getattr(no_line.pert, f.name) != getattr(sample.pert, f.name)}
    assert changed <= {"line_freq_hz", "line_damping"} and "line_freq_hz" in changed
    assert no_line.pert.line_freq_hz == 0.0


def test_an_unknown_effect_is_refused_by_name() -> None:
    sample = sample_envelope(1, 3, envelope="hydraulics")[0]
    with pytest.raises(K2GenError, match="effect = 'valve'"):
        without(sample, frozenset({"valve"}))


def test_the_columns_are_every_effect_each_without_each_alone_and_none() -> None:
    labels = [label for label, _ in variants()]
    assert len(labels) == 2 + 2 * len(EFFECTS)
    off = dict(variants())
    assert off["every effect"] == frozenset() and len(off["none (§7 alone)"]) == len(EFFECTS)
    assert off["without fill"] == {"fill"} and "fill" not in off["only fill"]


def test_the_every_effect_column_is_the_criterion_on_the_draw_itself() -> None:
    samples = sample_envelope(2, 27, envelope="hydraulics")
    rates = measure_effects(["k2_ampc"], samples, levels=(0.25,))["k2_ampc"]
    rows = [r for r in run_chunk("k2_ampc", samples, levels=(0.25,)) if r["reachable"]]
    for base, rate in rates["every effect"].items():
        mine = [r for r in rows if r["base"] == base]
        want = 100.0 * sum(hydraulics_criterion(r) for r in mine) / len(mine) if mine else None
        assert rate == pytest.approx(want) if want is not None else rate is None
    assert all(v is None or 0.0 <= v <= 100.0 for by in rates.values() for v in by.values())


def test_the_table_and_its_sentence_come_from_the_rates() -> None:
    labels = [label for label, _ in variants()]
    rates = {"k2_x": {lb: {"single": 90.0, "three-region": 50.0} for lb in labels}}
    rates["k2_x"]["only line"] = {"single": 80.0, "three-region": 10.0}
    rates["k2_x"]["only fill"] = {"single": 60.0, "three-region": None}
    assert costliest(rates, "three-region") == "line"
    assert costliest(rates, "single") == "fill"
    lines = effect_lines(rates)
    assert lines[0].count("|") == len(labels) + 2
    assert "| 80 / 10 |" in lines[2] and "60 / n/a" in lines[2]
    text = effect_summary(rates)
    assert "three-region base the line costs most alone (10-10 % with only it" in text


def test_a_sensor_at_the_valve_reads_the_valve_and_leaves_the_plant_alone() -> None:
    sample = sample_envelope(1, 27, envelope="hydraulics")[0]
    quiet = dataclasses.replace(sample.pert, noise_sigma_bar=0.0, quant_step_bar=0.0,
                                fill_volume_ma_s=0.0, sensor_filter_s=2e-3)
    assert quiet.line_freq_hz > 0.0
    at = {place: BatchPlant([(sample.model, quiet)], sensor_at=place)
          for place in ("clutch", "valve")}
    pole = np.exp(-at["valve"].ts_s / quiet.sensor_filter_s)
    seen = {"clutch": 0.0, "valve": 0.0}  # the first-order filter, on each place's pressure
    for k in range(30):
        for place, plant in at.items():
            plant.step(np.array([800.0 if k < 20 else 300.0]))
            here = plant.p_valve_bar[0] if place == "valve" else plant.p_bar[0]
            seen[place] = pole * seen[place] + (1.0 - pole) * here
            assert plant.measure()[0] == pytest.approx(seen[place], rel=1e-12)
    assert at["valve"].p_bar[0] == at["clutch"].p_bar[0] != at["valve"].p_valve_bar[0]
    with pytest.raises(K2GenError, match="sensor_at"):
        BatchPlant([(sample.model, quiet)], sensor_at="pump")


def test_the_sensor_columns_take_the_clutch_from_the_effects_and_run_the_valve() -> None:
    samples = sample_envelope(2, 27, envelope="hydraulics")
    effects = {"k2_ampc": {"every effect": {"single": 1.0, "three-region": 2.0},
                           "without sensor filter": {"single": 3.0, "three-region": 4.0}}}
    rates = measure_sensor(["k2_ampc"], samples, effects, levels=(0.25,))["k2_ampc"]
    assert rates["at the clutch (§8)"] == effects["k2_ampc"]["every effect"]
    assert rates["at the clutch, no filter"] == effects["k2_ampc"]["without sensor filter"]
    clutch = run_chunk("k2_ampc", samples, levels=(0.25,))
    for label, place, no_filter in SENSOR_VARIANTS[2:]:
        off = frozenset({"sensor filter"}) if no_filter else frozenset()
        rows = run_chunk("k2_ampc", [without(s, off) for s in samples], levels=(0.25,),
                         sensor_at=place)
        if not no_filter:  # run_chunk measures elsewhere: the runs differ
            assert [r["overshoot_pct"] for r in rows] != [r["overshoot_pct"] for r in clutch]
        rows = [r for r in rows if r["reachable"]]
        for base, rate in rates[label].items():
            mine = [r for r in rows if r["base"] == base]
            want = (100.0 * sum(hydraulics_criterion(r) for r in mine) / len(mine)
                    if mine else None)
            assert rate == pytest.approx(want) if want is not None else rate is None


def test_the_sensor_sentence_comes_from_the_rates() -> None:
    rates = {"k2_x": {label: {"single": 90.0 + k, "three-region": 20.0 + 10 * k}
                      for k, (label, _, _) in enumerate(SENSOR_VARIANTS)}}
    text = sensor_summary(rates)
    assert "three-region base 20-20 % at the clutch" in text
    assert "50-50 % at the valve without it" in text
    assert "every controller passes more than at the clutch" in text
    rates["k2_x"]["at the valve"]["single"] = 50.0
    assert "no more than at the clutch on some base: k2_x." in sensor_summary(rates)
