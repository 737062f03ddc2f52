"""k2_mmpc, the generated multi-MPC: requirements, the switch and what each controller tunes."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from k2gen.actuator.envelope import EnvelopeSample
from k2gen.actuator.model import SINGLE_MODEL, THREE_REGION_MODEL
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.campaign.verdict import passes, time_optimal
from k2gen.controllers import mmpc_table
from k2gen.controllers.mmpc import QP_NUMBERS, RELEASE
from k2gen.native.ffi import CController
from k2gen.sil.loop import run_closed_loop
from k2gen.sil.metrics import step_metrics
from k2gen.sil.scenarios import ramp, stairs, step

P_MAX = THREE_REGION_MODEL.limits.p_max_bar


def _run(controller, level, model=THREE_REGION_MODEL):
    sc = step(level)
    tr = run_closed_loop(controller, Plant(model), sc)
    return step_metrics(tr.p_bar, sc.steps[0], sc.ts_s, P_MAX), tr


@pytest.mark.parametrize("prefix", ["k2_mmpc", "k2_mmpc_f32"])
@pytest.mark.parametrize("level", [0.25, 0.5, 0.75])
def test_default_meets_every_requirement_on_the_three_region_plant(prefix, level):
    m, tr = _run(CController(prefix), level)
    assert m.overshoot_pct <= 10.0
    assert m.rise_ms <= 120.0 and m.settle_ms <= 120.0
    assert abs(m.ess_pct_pmax) <= 0.1
    assert np.all((tr.u_ma >= 0.0) & (tr.u_ma <= 1000.0))


@pytest.mark.parametrize("prefix", ["k2_mmpc", "k2_mmpc_f32"])
@pytest.mark.parametrize("level", [0.25, 0.5, 0.75])
def test_default_meets_the_envelope_criterion_on_the_single_model(prefix, level):
    # the single valve is too slow at 75 % for 120 ms: docs/requirements.md §7's criterion,
    # against its time-optimal rise
    m, _ = _run(CController(prefix), level, SINGLE_MODEL)
    nominal = EnvelopeSample(0, "single", Perturbations(), SINGLE_MODEL)
    best = time_optimal([nominal], [level * P_MAX], SINGLE_MODEL.limits.ts_s)[0][0]
    assert passes(m, best) and abs(m.ess_pct_pmax) <= 0.1, m


def _closed_loop(ctrl, sc, noise_sigma_bar=0.05):
    """Per sample: command, status, outputs and the reference."""
    plant = Plant(THREE_REGION_MODEL, Perturbations(noise_sigma_bar=noise_sigma_bar, seed=4))
    ctrl.reset()
    plant.reset()
    rows = []
    for r in sc.r_bar:
        u, status = ctrl.step(plant.measure(), float(r))
        rows.append((u, status, ctrl.outputs(), float(r)))
        plant.step(u)
    return rows


@pytest.fixture(scope="module", params=["stairs", "ramp"])
def switched(request):
    sc = stairs() if request.param == "stairs" else ramp()
    return _closed_loop(CController("k2_mmpc"), sc)


def test_every_threshold_is_crossed_both_ways_and_reported(switched) -> None:
    active = [int(o["active"]) for _, _, o, _ in switched]
    changes = np.flatnonzero(np.diff(active)) + 1
    assert len(changes) >= 4 and RELEASE in active and 10 in active
    for k in changes:  # the time since the switch restarts at every change
        assert switched[k][2]["since_switch_s"] == 0.0
        assert switched[k - 1][2]["since_switch_s"] >= 0.0
    assert all(status == 0 for _, status, _, _ in switched)


def test_the_switch_is_the_thesis_s(switched) -> None:
    # the same latches on the pressure the bank used and the reference as the Python switch;
    # the release below the default r_open_bar, 0 bar
    state = mmpc_table.SwitchState()
    for _, _, out, r in switched:
        mmpc_table.select_controller(state, out["p_used"], r)
        member = mmpc_table.group_members(int(sum(state.p_latches)), state.r_latches)
        assert int(out["active"]) == (RELEASE if r <= 0.0 else member)


def test_each_controller_s_slew_bound_holds_while_it_is_active() -> None:
    # a different bound per controller: every move stays within the active one's
    ctrl = CController("k2_mmpc", {f"dw_max_ma_{k}": 4.0 * k for k in QP_NUMBERS})
    rows = _closed_loop(ctrl, stairs())
    seen = set()
    for (u_prev, *_), (u, _, out, _) in zip(rows, rows[1:], strict=False):
        k = int(out["active"])
        if k == RELEASE or u == 0.0 or u_prev == 0.0:
            continue  # the release and a closed valve are not moves of the QP
        seen.add(k)
        # the solver reaches a bound to within its accuracy: a hundredth of a mA
        assert abs(u - u_prev) <= 4.0 * k + 0.01, (k, u, u_prev)
    assert len(seen) >= 4


@pytest.mark.parametrize("thresholds", [mmpc_table.REGION_BOUNDS_BAR,
                                        mmpc_table.R_THRESHOLDS_BAR])
def test_a_latch_count_is_the_count_of_the_thesis_s_latches(thresholds) -> None:
    # the generated switch keeps one count per threshold list; on values that wander
    # across the thresholds and their bands it must hold what the latches would
    from k2gen.controllers.mmpc import latched_count

    v, band, prev = ca.SX.sym("v"), ca.SX.sym("band"), ca.SX.sym("prev")
    count = ca.Function("count", [v, band, prev], [latched_count(v, thresholds, band, prev)])
    rng = np.random.default_rng(27)
    for band_bar in (0.0, 0.3, 2.0):
        latches, n = [0.0] * len(thresholds), 0.0
        values = np.concatenate([rng.uniform(0.0, 42.0, 400),
                                 rng.choice(thresholds, 400) + rng.uniform(-2.5, 2.5, 400)])
        for value in values:
            latches = [mmpc_table.latch(value, t, band_bar, old)
                       for t, old in zip(thresholds, latches, strict=True)]
            n = float(count(value, band_bar, n))
            assert n == sum(latches), (value, band_bar)


def test_the_pick_is_the_thesis_s_controller_in_every_switch_state() -> None:
    # every (pressure count, reference count) the latches can hold: the chain of
    # selections must name the controller of mmpc_table and read that controller's field
    from k2gen.controllers.mmpc import switch

    valve = mmpc_table.Valve(THREE_REGION_MODEL)
    counts = [ca.SX.sym("p_count"), ca.SX.sym("r_count")]
    # a band wider than the range keeps every count where it was
    c = {"p_hyst_bar": 100.0, "r_hyst_bar": 100.0, "r_open_bar": -1.0,
         **{f"dw_max_ma_{k}": 10.0 * k for k in QP_NUMBERS}}
    new_counts, pick, number = switch(counts, c, ca.SX(20.0), ca.SX(20.0), valve)
    f = ca.Function("f", counts, [*new_counts, number,
                                  pick(lambda k: c[f"dw_max_ma_{k}"])])
    n_r = len(valve.r_thresholds_bar)
    for group in range(len(valve.region_bounds_bar) + 1):
        for r_count in range(n_r + 1):
            latches = (1.0,) * r_count + (0.0,) * (n_r - r_count)
            expected = mmpc_table.group_members(group, latches)
            p_new, r_new, got, dw = (float(x) for x in f(group, r_count))
            assert (p_new, r_new) == (group, r_count)
            assert got == expected and dw == 10.0 * expected, (group, r_count)


def test_only_the_slew_bound_is_per_controller() -> None:
    # issue 27: one field per controller keeps the switch within 6.5 % of k2_cmpc's step;
    # the weights and the trajectory are k2_cmpc's, under its names
    from k2gen.controllers import get_spec

    names = set(get_spec("k2_mmpc").calib_names)
    assert {f"dw_max_ma_{k}" for k in QP_NUMBERS} <= names
    assert {"q_p", "r_dw", "ref_pole", "r_dw_gain_ref"} <= names
    assert not any(n.startswith(("q_p_", "r_dw_", "ref_pole_", "u_max_ma_")) and
                   n.rsplit("_", 1)[-1].isdigit() for n in names)


@pytest.mark.parametrize("entry, value", [("r_index", 7.0), ("p_index", -1.0),
                                          ("active", 0.0)])
def test_a_switch_state_out_of_its_range_restarts(entry: str, value: float) -> None:
    from k2gen.controllers.contract import STATE_RESTARTED

    ctrl = CController("k2_mmpc")
    plant = Plant(THREE_REGION_MODEL)
    for _ in range(50):
        plant.step(ctrl.step(plant.measure(), 15.0)[0])
    ctrl.set_state_entry(entry, value)
    u, status = ctrl.step(plant.measure(), 15.0)
    assert status & STATE_RESTARTED and 0.0 <= u <= 1000.0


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
