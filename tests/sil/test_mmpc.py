"""k2_mmpc, the generated multi-MPC bank: requirements, the exact bank, bumpless switching."""

from __future__ import annotations

import numpy as np
import pytest

from k2gen.actuator.model import THREE_REGION_MODEL
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.controllers.mmpc_bank import ExactBank
from k2gen.controllers.mmpc_table import RETUNED_BANK, THESIS_BANK
from k2gen.native.ffi import CController
from k2gen.sil.loop import run_closed_loop
from k2gen.sil.metrics import step_metrics
from k2gen.sil.scenarios import ramp, stairs, step

P_MAX = THREE_REGION_MODEL.limits.p_max_bar
BY_NUMBER = {s.number: s for s in RETUNED_BANK}


def _metrics(controller, level):
    sc = step(level)
    tr = run_closed_loop(controller, Plant(THREE_REGION_MODEL), sc)
    return step_metrics(tr.p_bar, sc.steps[0], sc.ts_s, P_MAX), tr


@pytest.mark.parametrize("prefix", ["k2_mmpc", "k2_mmpc_f32"])
@pytest.mark.parametrize("level", [0.25, 0.5, 0.75])
def test_default_bank_meets_every_requirement_on_the_three_region_plant(prefix, level):
    m, tr = _metrics(CController(prefix), level)
    assert m.overshoot_pct <= 10.0
    assert m.rise_ms <= 120.0 and m.settle_ms <= 120.0
    assert abs(m.ess_pct_pmax) <= 0.1
    assert np.all((tr.u_ma >= 0.0) & (tr.u_ma <= 1000.0))


@pytest.mark.parametrize("level", [0.25, 0.5, 0.75])
def test_ecu_form_is_within_the_target_of_the_exact_bank(level) -> None:
    generated, _ = _metrics(CController("k2_mmpc"), level)
    exact, _ = _metrics(ExactBank(RETUNED_BANK), level)
    assert abs(generated.overshoot_pct - exact.overshoot_pct) <= 1.0
    assert generated.rise_ms == pytest.approx(exact.rise_ms, rel=0.1)
    assert generated.settle_ms == pytest.approx(exact.settle_ms, rel=0.1)


def test_thesis_preset_is_the_thesis_table() -> None:
    ctrl = CController("k2_mmpc")
    cal = ctrl.spec.calibration(preset="thesis")
    for s in THESIS_BANK:
        assert (cal[f"q_p_{s.number}"], cal[f"r_{s.number}"], cal[f"dw_min_{s.number}"]) == (
            s.q_p, s.r, s.dw_min_ma)


@pytest.fixture(scope="module", params=["stairs", "ramp"])
def switched(request):
    sc = stairs() if request.param == "stairs" else ramp()
    ctrl = CController("k2_mmpc")
    plant = Plant(THREE_REGION_MODEL, Perturbations(noise_sigma_bar=0.05, seed=4))
    ctrl.reset()
    plant.reset()
    rows = []
    for r in sc.r_bar:
        u, status = ctrl.step(plant.measure(), float(r))
        rows.append((u, status, ctrl.outputs()))
        plant.step(u)
    return rows


def test_every_threshold_is_crossed_both_ways_and_reported(switched) -> None:
    active = [int(o["active"]) for _, _, o in switched]
    changes = np.flatnonzero(np.diff(active)) + 1
    assert len(changes) >= 4 and 11 in active and 10 in active
    for k in changes:  # the time since the switch restarts at every change
        assert switched[k][2]["since_switch_s"] == 0.0
        assert switched[k - 1][2]["since_switch_s"] >= 0.0
    assert all(status == 0 for _, status, _ in switched)


def test_a_switch_never_moves_the_command_past_the_active_dw_bound(switched) -> None:
    for k in range(1, len(switched)):
        u_prev = switched[k - 1][0]
        out = switched[k][2]
        s = BY_NUMBER[int(out["active"])]
        w_prev = max(u_prev - s.region.u_dz_ma, 0.0)
        # the solver reaches a bound to within its accuracy: a hundredth of a mA
        assert out["w"] - w_prev >= s.dw_min_ma - 0.01, (k, out, w_prev)


def test_sil_suite_is_bit_exact_and_the_twin_within_a_milliamp() -> None:
    from k2gen.sil.suite import run_sil_suite

    suite = run_sil_suite("k2_mmpc")
    assert len(suite.bit_exact) == 21 and all(suite.bit_exact.values()), suite.bit_exact
    assert 0.0 < max(suite.f32_max_dw_ma.values()) <= 1.0


def test_active_controller_and_time_since_switch_are_a2l_measurements() -> None:
    from k2gen.native.build import GENERATED_DIR

    for prefix in ("k2_mmpc", "k2_mmpc_f32"):
        a2l = (GENERATED_DIR / prefix / f"{prefix}.a2l").read_text()
        for name in ("active", "since_switch_s"):
            assert f"/begin MEASUREMENT {prefix}_out_inst.{name} " in a2l
