"""The 21 bar fold of the three-region model, and the table of where holds cycle."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from k2gen.actuator.model import THREE_REGION_MODEL, HammersteinModel
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.errors import K2GenError
from k2gen.studies.hydraulics_fold import (
    fold_bar,
    fold_lines,
    hold_current_ma,
    hold_pole,
    hold_pole_lines,
    stable_from_bar,
)


@pytest.mark.parametrize("j", range(len(THREE_REGION_MODEL.regions)))
def test_the_hold_current_holds_the_pressure_on_the_region_s_own_plant(j) -> None:
    region = replace(THREE_REGION_MODEL.regions[j], p_upper_bar=math.inf)
    plant = Plant(HammersteinModel("one", (region,)))
    u_ma = hold_current_ma(region, 21.0)
    for _ in range(3000):
        plant.step(u_ma)
    assert plant.measure() == pytest.approx(21.0, abs=1e-3)


def test_the_model_folds_at_21_bar_and_not_at_5_25() -> None:
    low, mid, high = THREE_REGION_MODEL.regions
    # above 21 bar less current holds the pressure than below: no current holds 21 itself
    assert hold_current_ma(mid, 21.0) - hold_current_ma(high, 21.0) > 20.0
    assert hold_current_ma(mid, 5.25) >= hold_current_ma(low, 5.25)


def test_the_table_counts_unstable_holds_by_base_level_and_blend() -> None:
    def row(base, level, stable, blend, reachable=True):
        return {"base": base, "level_pct": level, "stable": stable,
                "blend_width_bar": blend, "reachable": reachable}

    rows = [row("three-region", 50, False, 0.1), row("three-region", 50, True, 0.2),
            row("three-region", 50, False, 0.7), row("three-region", 50, True, 1.5),
            row("single", 50, True, 0.1), row("three-region", 50, False, 0.1, False)]
    head, _, line = fold_lines({"k2_x": rows})
    assert "single 50 %" in head and "0-0.5 bar / 0.5-1 bar / >= 1 bar" in head
    assert line == "| k2_x | 0/1 | 2/4 | 1/2 / 1/1 / 0/1 |"


@pytest.mark.parametrize("width_bar", [0.25, 0.5, 1.0, 2.0])
def test_the_plant_leaves_the_hold_at_21_bar_at_the_hold_s_own_pole(width_bar) -> None:
    fold_bar = THREE_REGION_MODEL.regions[1].p_upper_bar
    u_ma, pole = hold_pole(THREE_REGION_MODEL.regions, fold_bar, width_bar)
    plant = Plant(THREE_REGION_MODEL, Perturbations(blend_width_bar=width_bar))
    plant.reset(fold_bar + 1e-4)
    away = []
    for _ in range(21):
        plant.step(u_ma)
        away.append(plant.p_bar - fold_bar)
    # ten samples later the distance from the hold has grown (or shrunk) by pole^10
    assert away[20] / away[10] == pytest.approx(pole ** 10, rel=0.02)


def test_the_hold_s_pole_is_the_derivative_of_the_linear_blend() -> None:
    lower, upper = THREE_REGION_MODEL.regions[1:]
    fold_bar, width = lower.p_upper_bar, 0.5
    # at the boundary the blend is halfway; each parameter changes by (upper - lower) / width
    mid = [(getattr(lower, f) + getattr(upper, f)) / 2 for f in ("pole", "gain_bar_per_ma",
                                                                  "u_dz_ma")]
    slope = [(getattr(upper, f) - getattr(lower, f)) / width
             for f in ("pole", "gain_bar_per_ma", "u_dz_ma")]
    u_ma = mid[2] + (1.0 - mid[0]) * fold_bar / mid[1]
    expected = mid[0] + fold_bar * slope[0] + slope[1] * (u_ma - mid[2]) - mid[1] * slope[2]
    assert hold_pole(THREE_REGION_MODEL.regions, fold_bar, width) == pytest.approx(
        (u_ma, expected), rel=1e-9)


def test_the_pole_table_is_unstable_below_a_blend_of_about_a_bar_and_stable_above() -> None:
    rows = [line.split(" | ") for line in hold_pole_lines()[2:]]
    poles = [float(r[2]) for r in rows]
    assert poles == sorted(poles, reverse=True)
    assert poles[0] > 1.5 and poles[-1] < 1.0
    assert rows[0][3] == "1.62 ms |" and rows[-1][3] == "- (stable) |"


def test_the_width_at_which_the_hold_turns_stable_brackets_the_pole_s_crossing() -> None:
    width = stable_from_bar()
    regions = THREE_REGION_MODEL.regions
    assert fold_bar() == regions[1].p_upper_bar
    assert hold_pole(regions, fold_bar(), width - 0.01)[1] > 1.0
    assert hold_pole(regions, fold_bar(), width + 0.01)[1] < 1.0
    with pytest.raises(K2GenError, match="width_bar"):
        hold_pole(regions, fold_bar(), 0.0)


def test_the_robustness_page_counts_the_unstable_holds_at_the_fold(tmp_path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    from k2gen.studies.robustness_hydraulics import (
        COLUMNS,
        FOLD_COLUMNS,
        rows_by_controller,
        unstable_fold_lines,
    )

    def row(base, level, blend, stable=True, reachable=True, gain=1.0):
        values = dict.fromkeys(COLUMNS, True)
        values.update(controller="k2_x", reachable=reachable, stable=stable, du_rms_ma=1.0,
                      base=base, level_pct=level, blend_width_bar=blend,
                      time_constant_factor=1.0, gain_factor=gain, dead_zone_factor=1.0)
        return values

    narrow = stable_from_bar() - 0.01
    rows = [row("three-region", 50, narrow, stable=False),  # at the unstable fold
            row("three-region", 50, narrow),                # there, and it held
            row("three-region", 50, narrow + 0.02, stable=False),  # wide enough: elsewhere
            row("single", 50, narrow, stable=False),        # no fold on the single valve
            row("three-region", 25, narrow),
            row("three-region", 50, narrow, stable=False, reachable=False),
            # a weaker valve's own hold is unstable at a blend the nominal one holds at
            row("three-region", 50, 2.0, gain=0.7)]
    path = tmp_path / "results.parquet"
    pq.write_table(pa.Table.from_pylist(rows), path)
    line = unstable_fold_lines(rows_by_controller(path, ("k2_x",), COLUMNS + FOLD_COLUMNS),
                               ("k2_x",))[-1]
    # 6 reachable, 3 at an unstable fold, 3 not stable of which 1 there; elsewhere 1 of 3
    assert line == "| k2_x | 6 | 3 | 3 | 1 | 33.33 |"


def test_a_plant_s_own_scales_decide_whether_its_fold_holds_still() -> None:
    from k2gen.studies.hydraulics_fold import plant_hold_unstable

    wide = stable_from_bar() + 0.05
    assert not plant_hold_unstable(1.0, 1.0, 1.0, wide)
    assert plant_hold_unstable(1.0, 1.0, 1.0, wide - 0.1)
    assert plant_hold_unstable(1.0, 0.7, 1.0, 2.0)  # every blend of the envelope
    assert not plant_hold_unstable(1.0, 1.3, 1.0, 0.5)
    assert plant_hold_unstable(1.0, 1.3, 1.0, 0.0)  # a sharp switch holds nothing


def test_the_fold_s_divergence_is_the_rate_a_scaled_plant_leaves_its_hold_at() -> None:
    from k2gen.actuator.plant import scaled_region
    from k2gen.studies.hydraulics_fold import fold_divergence_per_s

    ts = THREE_REGION_MODEL.limits.ts_s
    scales, width = (1.2, 0.9, 1.05), 0.3  # time constant, gain, dead zone; blend, bar
    rate = fold_divergence_per_s(*scales, width)
    regions = tuple(scaled_region(r, *scales, ts) for r in THREE_REGION_MODEL.regions)
    u_ma = hold_pole(regions, fold_bar(), width)[0]
    plant = Plant(THREE_REGION_MODEL, Perturbations(
        time_constant_factor=scales[0], gain_factor=scales[1], dead_zone_factor=scales[2],
        blend_width_bar=width))
    plant.reset(fold_bar() + 1e-4)
    away = []
    for _ in range(21):
        plant.step(u_ma)
        away.append(plant.p_bar - fold_bar())
    assert rate > 0.0
    assert away[20] / away[10] == pytest.approx(math.exp(10 * rate * ts), rel=0.02)
    assert fold_divergence_per_s(1.0, 1.0, 1.0, 0.0) == math.inf  # a sharp switch
    assert fold_divergence_per_s(1.0, 1.0, 1.0, 2.0) < 0.0  # a stable hold decays


def test_the_robustness_page_bands_the_fold_s_holds_by_rate_times_delay(tmp_path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    from k2gen.studies.hydraulics_fold import fold_divergence_per_s
    from k2gen.studies.robustness_hydraulics import (
        COLUMNS,
        FOLD_COLUMNS,
        SPEED_COLUMNS,
        STANDARD_COLUMNS,
        fold_speed,
        fold_speed_lines,
        rows_by_controller,
    )

    def row(prefix, sample, stable, blend=0.05, delay=0, lag_s=0.0, base="three-region"):
        values = dict.fromkeys(COLUMNS + FOLD_COLUMNS + SPEED_COLUMNS, True)
        values.update(controller=prefix, sample=sample, reachable=True, stable=stable,
                      du_rms_ma=1.0, base=base, level_pct=50, blend_width_bar=blend,
                      time_constant_factor=1.0, gain_factor=1.0, dead_zone_factor=1.0,
                      delay_samples=delay, current_lag_s=lag_s)
        return values

    ts = THREE_REGION_MODEL.limits.ts_s
    rate = fold_divergence_per_s(1.0, 1.0, 1.0, 0.05)
    # one sample, the transport delay and the lag's time constant
    assert fold_speed(row("a", 1, True, delay=3, lag_s=0.005)) == pytest.approx(
        rate * (4 * ts + 0.005))
    assert 0.5 <= fold_speed(row("a", 0, True)) < 1.0  # e-fold 1.6 ms over one sample
    edge_lag_s = 1.0 / rate - ts  # rate x delay exactly 1: the first band from 1 up
    rows = [row("a", 0, False), row("b", 0, True),              # 0.5-1: only a cycles
            row("a", 1, False, delay=3, lag_s=0.005),            # >= 4: both cycle
            row("b", 1, False, delay=3, lag_s=0.005),
            row("a", 2, False, base="single"), row("b", 2, False, base="single"),  # no fold
            row("a", 3, False, blend=2.0), row("b", 3, False, blend=2.0),  # a stable hold
            row("a", 4, False, lag_s=edge_lag_s), row("b", 4, False, lag_s=edge_lag_s),
            row("a", 5, False)]  # b has no row of this run: it counts nowhere
    path = tmp_path / "results.parquet"
    pq.write_table(pa.Table.from_pylist(rows), path)
    lines = fold_speed_lines(rows_by_controller(path, ("a", "b"), STANDARD_COLUMNS), ("a", "b"))
    table = {line.split(" | ")[0]: line for line in lines if line.startswith("| ")}
    assert table["| 0.5-1"] == "| 0.5-1 | 1 | 0 | 1 | 0 |"
    assert table["| 1-2"] == "| 1-2 | 1 | 1 | 1 | 1 |"
    assert table["| >= 4"] == "| >= 4 | 1 | 1 | 1 | 1 |"
    assert table["| 0-0.5"] == "| 0-0.5 | 0 | 0 | 0 | 0 |"
    assert lines[-1] == ("No shipped controller keeps 2 holds still (40.00 % of the 5 runs); "
                         "from a rate x delay of 1 up they are 2 of 2 runs (40.00 % of all).")
    with pytest.raises(K2GenError, match="prefixes = 'c'"):
        fold_speed_lines(rows_by_controller(path, ("a", "c"), STANDARD_COLUMNS), ("a", "c"))
