"""The front end's pressure estimate (``meas_gain``, k2gen/symbolic/valve_bank.py).

From rest every hypothesis predicts 0 bar (no current has acted yet), so the first
sample's estimate is ``meas_gain`` times the measurement: 1 gives the measurement itself,
bit for bit, and a rejected measurement gives the prediction whatever the gain.
"""

from __future__ import annotations

import math

import pytest

from k2gen.controllers.reference import ReferenceController
from k2gen.errors import K2GenError


def first_estimate(meas_gain: float, p_meas_bar: float) -> float:
    ctrl = ReferenceController("k2_ampc", {"meas_gain": meas_gain})
    ctrl.reset()
    ctrl.step(p_meas_bar, 10.0)
    return ctrl.outputs()["p_used"]


def test_a_gain_of_one_is_the_measurement_exactly() -> None:
    assert first_estimate(1.0, 2.345) == 2.345


@pytest.mark.parametrize("gain", [0.25, 0.5])
def test_a_gain_below_one_takes_that_share_of_the_error(gain: float) -> None:
    assert first_estimate(gain, 2.0) == pytest.approx(gain * 2.0, rel=1e-15)


def test_a_rejected_measurement_gives_the_prediction() -> None:
    assert first_estimate(0.5, math.nan) == 0.0
    assert first_estimate(1.0, 1e6) == 0.0  # beyond p_meas_max_bar


@pytest.mark.parametrize("gain", [0.0, 1.5, math.nan])
def test_a_gain_outside_its_range_is_refused(gain: float) -> None:
    with pytest.raises(K2GenError, match="meas_gain"):
        ReferenceController("k2_ampc", {"meas_gain": gain})
