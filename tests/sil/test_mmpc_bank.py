"""The exact multi-MPC bank: the switch, bumpless hand-overs, Table 1 at 25 %."""

from __future__ import annotations

import numpy as np
import pytest

from k2gen.actuator.model import THREE_REGION_MODEL
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.controllers.mmpc_table import (
    P_HYSTERESIS_BAR,
    RETUNED_BANK,
    THESIS_BANK,
    SwitchState,
    latch,
    select_controller,
)
from k2gen.sil.loop import run_closed_loop
from k2gen.sil.metrics import step_metrics
from k2gen.sil.scenarios import ramp, stairs, step
from k2gen.studies.mmpc_bank import ExactBank

BANKS = {"thesis": THESIS_BANK, "retuned": RETUNED_BANK}


def test_a_latch_holds_until_the_threshold_is_passed_by_the_band() -> None:
    assert latch(5.7, 5.25, 0.5, 0.0) == 0.0
    assert latch(5.76, 5.25, 0.5, 0.0) == 1.0
    assert latch(4.8, 5.25, 0.5, 1.0) == 1.0
    assert latch(4.7, 5.25, 0.5, 1.0) == 0.0
    state = SwitchState()
    select_controller(state, 30.0, 31.5)
    assert state.p_latches == (1.0, 1.0) and state.active == 10


@pytest.mark.parametrize("p,r,expected", [
    (0.0, 0.0, 11), (0.0, 10.5, 1), (0.0, 15.0, 2), (0.0, 30.0, 3),
    (10.0, 10.5, 4), (10.0, 14.0, 5), (10.0, 31.5, 9), (30.0, 31.5, 10), (30.0, 0.05, 11),
])
def test_the_switch_picks_the_documented_controller(p, r, expected) -> None:
    state = SwitchState()
    for _ in range(3):  # from rest, the bands settle on the values
        got = select_controller(state, p, r)
    assert got == expected


def test_sensor_noise_at_a_boundary_does_not_chatter() -> None:
    # docs/requirements.md §7's largest sensor noise, 0.05 bar, sitting on the 5.25 bar boundary
    rng = np.random.default_rng(0)
    for start in (0.0, 10.0):
        state = SwitchState()
        select_controller(state, start, 15.0)
        chosen = [select_controller(state, 5.25 + 0.05 * rng.standard_normal(), 15.0)
                  for _ in range(5000)]
        assert len(set(chosen)) == 1, start
    assert P_HYSTERESIS_BAR >= 8 * 0.05


def _w_moves(bank: ExactBank, u: np.ndarray) -> list[tuple[int, float, float]]:
    """Per sample: the active controller, its virtual-input increment and its dw_min."""
    out = []
    for k in range(1, len(u)):
        s = bank.mpcs[bank.active_log[k]].settings
        dz = s.region.u_dz_ma
        w_prev = max(u[k - 1] - dz, 0.0)
        w_now = max(u[k] - dz, 0.0) if u[k] > 0.0 else 0.0
        out.append((s.number, w_now - w_prev, s.dw_min_ma))
    return out


#: the switched runs of the retuned bank in ``make test``, of both banks in ``make check``
#: the switched stairs and ramp of the exact bank (DAQP every sample, about 20 s a bank) run
#: in make check; make test keeps the switch's logic, Table 1 and the retuned bank's steps
@pytest.fixture(scope="module", params=[pytest.param("retuned", marks=pytest.mark.slow),
                                        pytest.param("thesis", marks=pytest.mark.slow)])
def switched_runs(request):
    noisy = Perturbations(noise_sigma_bar=0.05, seed=2)
    runs = {}
    for sc in (stairs(), ramp()):
        bank = ExactBank(BANKS[request.param])
        tr = run_closed_loop(bank, Plant(THREE_REGION_MODEL, noisy), sc)
        runs[sc.name] = (bank, tr)
    return runs


def test_stairs_and_ramp_cross_every_threshold_both_ways(switched_runs) -> None:
    used = set()
    for bank, _ in switched_runs.values():
        used |= set(bank.active_log)
    # every model's group is used going up, and the rest controller going down
    assert {1, 2, 3} & used and {4, 5, 6, 7, 8, 9} & used and {10, 11} <= used
    bank, _ = switched_runs["stairs"]
    changes = np.flatnonzero(np.diff(bank.active_log))
    assert len(changes) >= 6


def test_no_switch_moves_the_command_beyond_the_active_dw_bound(switched_runs) -> None:
    for bank, tr in switched_runs.values():
        for number, dw, dw_min in _w_moves(bank, tr.u_ma):
            assert dw >= dw_min - 1e-6, (number, dw, dw_min)


@pytest.mark.slow
def test_a_switch_shows_no_pressure_transient_beyond_the_run_without_switching() -> None:
    sc = step(0.25)
    switched, fixed = ExactBank(), ExactBank(switching=False)
    a = run_closed_loop(switched, Plant(THREE_REGION_MODEL), sc)
    b = run_closed_loop(fixed, Plant(THREE_REGION_MODEL), sc)
    k = int(np.flatnonzero(np.diff(switched.active_log))[-1]) + 1  # the 1 -> 4 hand-over
    assert switched.active_log[k - 1] == 1 and switched.active_log[k] == 4
    assert set(fixed.active_log) <= {11, 1}
    window = slice(k - 5, k + 20)
    # curvature of the pressure around the switch, against the same samples without it
    bump = np.max(np.abs(np.diff(a.p_bar[window], 2)))
    calm = np.max(np.abs(np.diff(b.p_bar[window], 2)))
    assert bump <= calm + 0.02


def test_table_1_at_25_percent_is_reproduced() -> None:
    sc = step(0.25)
    tr = run_closed_loop(ExactBank(), Plant(THREE_REGION_MODEL), sc)
    m = step_metrics(tr.p_bar, sc.steps[0], sc.ts_s, 42.0)
    assert m.overshoot_pct == pytest.approx(4.7, abs=1.0)
    assert m.rise_ms <= 111.0 and m.settle_ms <= 120.0
    assert abs(m.ess_pct_pmax) < 0.01


@pytest.mark.parametrize("level", [0.25, 0.5, 0.75])
def test_retuned_bank_meets_the_requirements(level) -> None:
    sc = step(level)
    tr = run_closed_loop(ExactBank(RETUNED_BANK), Plant(THREE_REGION_MODEL), sc)
    m = step_metrics(tr.p_bar, sc.steps[0], sc.ts_s, 42.0)
    assert m.overshoot_pct <= 10.0
    assert m.rise_ms <= 120.0 and m.settle_ms <= 120.0
    assert abs(m.ess_pct_pmax) < 0.01
