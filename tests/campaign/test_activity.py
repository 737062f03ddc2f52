"""docs/requirements.md §9, command activity: what the shipped defaults meet today.

k2_cmpc and k2_mmpc weigh their moves by the valve's local gain (``r_dw_gain_ref``), and
their current stays within §9's limit on every hold of docs/hydraulics.md (both base models,
25/50/75 %, sigma 0.02 and 0.05 bar) and on nearly every plant of a standard campaign
(asserted in tests/campaign/test_robustness.py, on the campaign it runs anyway). The
other shipped controllers do not meet §9 yet (issue 27 stays open for them; their figures
are on docs/hydraulics.md), so they are not asserted here.
"""

from __future__ import annotations

import pytest

from k2gen.campaign.runner import run_chunk
from k2gen.studies.hydraulics import hold_samples

#: the shipped controllers that meet §9 with their default calibration
QUIET = ("k2_cmpc", "k2_mmpc")
#: share of a standard campaign's reachable runs within §9 (measured 98.8 % on seed 14)
REQUIRED_QUIET = 0.97


@pytest.mark.parametrize("prefix", QUIET)
def test_every_hold_is_within_the_activity_limit(prefix: str) -> None:
    rows = run_chunk(prefix, hold_samples())
    loud = [f"{r['base']} {r['noise_sigma_bar']:g} bar {r['level_pct']} %: "
            f"{r['du_rms_ma']:.1f} mA > {r['du_limit_ma']:g}" for r in rows
            if not r["activity_ok"]]
    assert len(rows) == 12 and not loud, loud


def test_without_the_gain_scaled_weight_k2_cmpc_is_louder() -> None:
    # the weight's scaling is what makes the single valve quiet: switched off, the holds
    # on the single model exceed the limit again
    rows = run_chunk("k2_cmpc", hold_samples(), calibration={"r_dw_gain_ref": 0.0})
    assert not all(r["activity_ok"] for r in rows if r["base"] == "single")
