"""docs/requirements.md §9, command activity: what the shipped defaults meet today.

k2_cmpc and k2_mmpc weigh their moves by the valve's local gain (``r_dw_gain_ref``), and
k2_ampc and k2_ampc_ff slow their trajectory below a valve gain (``ref_pole_gain_ref``) and
weigh their moves by ``move_weight``: the current of all four stays within §9's limit on
every hold of docs/hydraulics.md (both base models, 25/50/75 %, sigma 0.02 and 0.05 bar).
k2_cmpc and k2_mmpc do so on nearly every plant of a standard campaign too (asserted in
tests/campaign/test_robustness.py, on the campaign it runs anyway). k2_ampc_ug, k2_ampc_kf
and k2_alqr do not meet §9 yet (issue 27 stays open for them; their figures are on
docs/hydraulics.md); for k2_alqr, what its gain-scaled weights (``q_gain_ref``) buy is
asserted: every hold on the single valve is quieter than with the same weights at every
gain.
"""

from __future__ import annotations

import pytest

from k2gen.campaign.runner import run_chunk
from k2gen.controllers.ampc import LAW_BEFORE
from k2gen.studies.hydraulics import hold_samples

#: the shipped controllers that meet §9 on every hold with their default calibration
QUIET_HOLDS = ("k2_ampc", "k2_ampc_ff", "k2_cmpc", "k2_mmpc")
#: those that meet it on nearly every plant of a campaign too (k2_ampc: 80 % of docs/
#: hydraulics.md's standard draw, where envelope plants with a delay or a lag need more)
QUIET = ("k2_cmpc", "k2_mmpc")
#: share of a standard campaign's reachable runs within §9 (measured 98.8 % on seed 14)
REQUIRED_QUIET = 0.97


@pytest.mark.parametrize("prefix", QUIET_HOLDS)
def test_every_hold_is_within_the_activity_limit(prefix: str) -> None:
    rows = run_chunk(prefix, hold_samples())
    loud = [f"{r['base']} {r['noise_sigma_bar']:g} bar {r['level_pct']} %: "
            f"{r['du_rms_ma']:.1f} mA > {r['du_limit_ma']:g}" for r in rows
            if not r["activity_ok"]]
    assert len(rows) == 12 and not loud, loud


def test_without_the_gain_scaled_weight_k2_cmpc_is_louder() -> None:
    # the weight's scaling keeps the single valve's current quiet: switched off, every
    # single-valve hold is at least twice as loud (measured 2.2-4.5 times); with the
    # trajectory's bound off as well (the law before issue 27), some exceed the limit
    holds = _single_valve_holds()
    shipped = run_chunk("k2_cmpc", holds)
    unscaled = run_chunk("k2_cmpc", holds, calibration={"r_dw_gain_ref": 0.0})
    assert all(loud["du_rms_ma"] >= 2.0 * quiet["du_rms_ma"]
               for quiet, loud in zip(shipped, unscaled, strict=True))
    neither = run_chunk("k2_cmpc", holds,
                        calibration={"r_dw_gain_ref": 0.0, "ref_rate_max_per_s": 1e4})
    assert len(neither) == 6 and not all(r["activity_ok"] for r in neither)


def _single_valve_holds() -> list:
    """The holds of docs/hydraulics.md on the single model (6: 3 levels x 2 noise levels)."""
    return [s for s in hold_samples() if s.base == "single"]


@pytest.mark.parametrize("without", [{"ref_pole_gain_ref": 0.0},
                                     {"move_weight": LAW_BEFORE[2]}])
def test_k2_ampc_needs_both_its_slower_trajectory_and_its_move_weight(without) -> None:
    # the trajectory's slowing below ref_pole_gain_ref and the move weight of 2e-6 together
    # keep the single valve within §9: with either set back, some of its holds exceed it
    rows = run_chunk("k2_ampc", _single_valve_holds(), calibration=without)
    assert len(rows) == 6 and not all(r["activity_ok"] for r in rows)


#: k2_alqr's shipped weights against the same weights at every gain: quieter by at least
#: this share on each single-valve hold (measured 34-65 %)
QUIETER_BY = 0.25


def test_k2_alqr_gain_scaled_weights_quiet_the_single_valve() -> None:
    holds = _single_valve_holds()
    shipped = run_chunk("k2_alqr", holds)
    before = run_chunk("k2_alqr", holds, calibration={"q_gain_ref": 0.0})
    ratios = [a["du_rms_ma"] / b["du_rms_ma"] for a, b in zip(shipped, before, strict=True)]
    assert len(ratios) == 6 and max(ratios) <= 1.0 - QUIETER_BY, ratios
