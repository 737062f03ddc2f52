"""Where the valve model folds, and k2_cmpc's trajectory pole bound with its exception there."""

from __future__ import annotations

import casadi as ca
import pytest

from k2gen.actuator.model import SINGLE_MODEL, THREE_REGION_MODEL, HammersteinModel
from k2gen.controllers import qp_stage
from k2gen.symbolic import valve_bank as vb
from k2gen.symbolic.valve_fold import hold_current_ma, near_fold


def regions(model: HammersteinModel) -> tuple[vb.Region, ...]:
    n = len(model.regions)
    return tuple(vb.Region(ca.SX(r.u_dz_ma), ca.SX(r.pole), ca.SX(r.gain_bar_per_ma),
                           ca.SX(r.p_upper_bar) if j < n - 1 else None)
                 for j, r in enumerate(model.regions))


DEFAULTS = {f.name: f.default for f in qp_stage.law_fields()}
BASES = (regions(SINGLE_MODEL), regions(THREE_REGION_MODEL))
LAYOUT = vb.Hypotheses(n_bases=2, n_lags=3)


def in_base(base: int) -> vb.Which:
    return vb.which(ca.SX(float(base * LAYOUT.n_currents)), LAYOUT)


def fold_at(base: int, p_bar: float, band_bar: float = 3.0) -> float:
    return float(near_fold(BASES, in_base(base), ca.SX(p_bar), ca.SX(band_bar)))


def test_the_law_s_hold_current_is_the_plant_s() -> None:
    for mine, region in zip(BASES[1], THREE_REGION_MODEL.regions, strict=True):
        assert float(hold_current_ma(mine, ca.SX(21.0))) == hold_current_ma(region, 21.0)


@pytest.mark.parametrize(("p_bar", "near"), [(21.0, 1.0), (18.5, 1.0), (23.9, 1.0),
                                             (17.9, 0.0), (24.1, 0.0), (5.25, 0.0), (10.0, 0.0)])
def test_the_three_region_model_folds_at_21_bar_only(p_bar, near) -> None:
    # at 5.25 bar the upper region needs more current than the lower: no fold there
    assert fold_at(1, p_bar) == near


def test_the_base_in_use_decides_and_the_single_valve_has_no_fold() -> None:
    assert [fold_at(0, p) for p in (5.25, 21.0)] == [0.0, 0.0]
    assert fold_at(1, 21.0, band_bar=0.0) == 0.0


def test_the_trajectory_is_bounded_on_every_valve_and_free_at_the_fold() -> None:
    c = {f.name: ca.SX(f.default) for f in qp_stage.law_fields()}
    lim = THREE_REGION_MODEL.limits
    for model in (SINGLE_MODEL, THREE_REGION_MODEL):
        for region in model.regions:
            bounded = float(qp_stage.trajectory_pole(ca.SX(region.pole), ca.SX(0.0), c, lim))
            assert bounded == pytest.approx(
                max(DEFAULTS["ref_pole"], region.pole - lim.ts_s * DEFAULTS["ref_rate_max_per_s"]))
            assert bounded > float(c["ref_pole"])
            assert float(qp_stage.trajectory_pole(ca.SX(region.pole), ca.SX(1.0), c,
                                                  lim)) == float(c["ref_pole"])
    c["ref_rate_max_per_s"] = ca.SX(1e4)
    assert float(qp_stage.trajectory_pole(ca.SX(0.99), ca.SX(0.0), c, lim)) == float(
        c["ref_pole"])
