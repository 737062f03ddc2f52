"""The 21 bar fold of the three-region model, and the table of where holds cycle."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from k2gen.actuator.model import THREE_REGION_MODEL, HammersteinModel
from k2gen.actuator.plant import Plant
from k2gen.studies.hydraulics_fold import fold_lines, hold_current_ma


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
