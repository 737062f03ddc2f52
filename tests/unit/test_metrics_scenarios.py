from __future__ import annotations

import math

import numpy as np
import pytest

from k2gen.sil.metrics import step_metrics, tracking_metrics
from k2gen.sil.scenarios import StepSegment, all_scenarios, fast_ramp, ramp, stairs, step


def test_first_order_step_metrics() -> None:
    t = np.arange(1000)
    y = 10.0 * (1 - np.exp(-t / 20.0))
    m = step_metrics(y, StepSegment(0, 1000, 0.0, 10.0), 1e-3, 42.0)
    assert m.overshoot_pct == 0.0
    assert m.rise_ms == pytest.approx(20.0 * math.log(9), abs=1.0)
    assert m.settle_ms == pytest.approx(20.0 * math.log(20), abs=1.0)
    assert m.ess_pct_pmax < 1e-6


def test_overshoot_and_unsettled_response() -> None:
    y = np.concatenate([np.linspace(0, 12, 50), np.full(250, 12.0)])
    m = step_metrics(y, StepSegment(0, 300, 0.0, 10.0), 1e-3, 42.0)
    assert m.overshoot_pct == pytest.approx(20.0)
    assert math.isnan(m.settle_ms)
    assert m.ess_pct_pmax == pytest.approx(2 / 42 * 100)


def test_the_steady_error_is_the_mean_of_the_last_200_ms() -> None:
    # docs/requirements.md §7: 2 bar off for the last 200 samples, 0 before; a window of
    # 100 ms would read the same, one of 300 ms two thirds of it
    y = np.concatenate([np.full(300, 10.0), np.full(100, 10.0), np.full(200, 12.0)])
    m = step_metrics(y, StepSegment(0, 600, 0.0, 10.0), 1e-3, 42.0)
    assert m.ess_pct_pmax == pytest.approx(2 / 42 * 100)
    y[-200:-100] = 10.0  # only the last 100 ms off: the window's mean is half of it
    m = step_metrics(y, StepSegment(0, 600, 0.0, 10.0), 1e-3, 42.0)
    assert m.ess_pct_pmax == pytest.approx(1 / 42 * 100)


def test_scenarios_have_the_spec_shapes() -> None:
    s = step(0.5)
    assert s.r_bar.max() == 21.0 and s.steps[0].to_bar == 21.0
    st = stairs()
    levels = sorted({seg.to_bar for seg in st.steps})
    assert levels == pytest.approx([k * 5.25 for k in range(0, 7)])
    r = ramp()
    assert r.r_bar.max() == pytest.approx(31.5)
    assert np.argmax(r.r_bar) == pytest.approx(1010, abs=2)
    f = fast_ramp()
    assert np.argmax(f.r_bar) == pytest.approx(110, abs=2)
    assert len(all_scenarios()) == 7


def test_tracking_metrics() -> None:
    r = np.full(10, 10.0)
    m = tracking_metrics(r + 0.42, r, np.full(10, 500.0), 42.0)
    assert m.rms_pct_pmax == pytest.approx(1.0)
    assert m.overshoot_pct == pytest.approx(4.2)
