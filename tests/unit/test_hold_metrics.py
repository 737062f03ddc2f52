"""The hold's metrics of docs/requirements.md §8 and §9, on constructed sequences."""

from __future__ import annotations

import math

import numpy as np
import pytest

from k2gen.actuator.plant import Perturbations
from k2gen.campaign.verdict import leak_recovered, quiet, stable
from k2gen.sil.metrics import (
    du_limit_ma,
    hold_metrics,
    hold_p2p_limit_bar,
    leak_recovery_ms,
    leak_window,
    step_metrics,
)
from k2gen.sil.scenarios import StepSegment

TS = 1e-3
SEG = StepSegment(10, 1510, 0.0, 10.0)


def test_the_command_activity_is_the_rms_of_the_change_per_sample_after_settling() -> None:
    rng = np.random.default_rng(1)
    u = np.full(1510, 600.0)
    u[:200] = np.linspace(1000.0, 600.0, 200)  # the rise: large moves, before settling
    chatter = rng.choice([-4.0, 4.0], size=1310)  # +-4 mA about 600: du is 0 or +-8
    u[200:] += chatter
    du = np.diff(u[200:])  # every change within the hold (from sample 10 + 190)
    m = hold_metrics(np.full(1510, 10.0), u, SEG, TS, settle_ms=190.0)
    assert m.samples == 1309
    assert m.du_rms_ma == pytest.approx(float(np.sqrt(np.mean(du**2))))
    assert 5.0 < m.du_rms_ma < 6.5  # about 8 / sqrt(2): half the samples change sign
    # the limit at that noise: 5 mA at 0.02 bar, 10 at 0.05, linear in between
    assert du_limit_ma(0.0) == du_limit_ma(0.02) == 5.0
    assert du_limit_ma(0.035) == pytest.approx(7.5)
    assert du_limit_ma(0.05) == du_limit_ma(0.08) == 10.0
    assert not quiet(m, Perturbations(noise_sigma_bar=0.02))
    assert quiet(m, Perturbations(noise_sigma_bar=0.05))
    # a steady command is perfectly quiet
    assert hold_metrics(np.full(1510, 10.0), np.full(1510, 600.0), SEG, TS, 100.0
                        ).du_rms_ma == 0.0


def test_the_stability_clause_catches_a_limit_cycle_not_a_converging_tail() -> None:
    t = np.arange(1510) * TS
    converging = 10.0 - 0.45 * np.exp(-(t - 0.01) / 0.15)  # inside the 5 % band, slowly
    cycle = 10.0 + 0.3 * np.sin(2 * math.pi * 40.0 * t)  # a 40 Hz cycle, 0.6 bar p2p
    u = np.full(1510, 600.0)
    pert = Perturbations(noise_sigma_bar=0.02, quant_step_bar=0.01)
    assert hold_p2p_limit_bar(0.02, 0.01) == pytest.approx(6 * 0.02 + 0.01 + 0.2)
    calm = hold_metrics(converging, u, SEG, TS, step_metrics(converging, SEG, TS, 42.0).settle_ms)
    assert calm.p2p_bar < 0.01 and stable(calm, pert)
    ringing = hold_metrics(cycle, u, SEG, TS, step_metrics(cycle, SEG, TS, 42.0).settle_ms)
    assert ringing.p2p_bar == pytest.approx(0.6, rel=0.01) and not stable(ringing, pert)
    # a cycle's peak-to-peak never exceeds the band with more noise: 6 sigma + q + 0.2
    assert stable(ringing, Perturbations(noise_sigma_bar=0.07))


def test_settling_and_steady_error_are_measured_outside_the_leak_window() -> None:
    window = leak_window(0.8, 0.2, TS)
    assert window == (800, 950)
    p = np.full(1510, 10.0)
    p[:60] = np.linspace(0.0, 10.0, 60)
    p[801:901] = 9.0  # the leak (its gain from sample 800 on) pulls 10 % down for 100 ms
    plain = step_metrics(p, SEG, TS, 42.0)
    assert plain.settle_ms == pytest.approx(891.0)  # without the window: "settles" late
    leak = step_metrics(p, SEG, TS, 42.0, exclude=window)
    assert leak.settle_ms == pytest.approx(47.0)  # in the band from p[57] = 9.66 bar
    assert leak_recovery_ms(p, SEG, TS, window) == pytest.approx(101.0)  # back at p[901]
    assert leak_recovered(100.0) and not leak_recovered(121.0) and leak_recovered(math.nan)
    # a pressure not in the band when the leak comes: no recovery figure (settling judges)
    assert math.isnan(leak_recovery_ms(np.zeros(1510), SEG, TS, window))
    assert leak_window(0.8, 0.0, TS) is None
    # the hold leaves the window out too
    u = np.full(1510, 600.0)
    u[800:950] = 700.0
    assert hold_metrics(p, u, SEG, TS, leak.settle_ms, exclude=window).du_rms_ma == 0.0
