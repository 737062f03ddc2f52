"""A campaign chunk in one C call: its metrics are sil/metrics', its loop the numpy loop's.

The C loop's traces (the true pressure and the command of every run) are judged again by
:mod:`k2gen.sil.metrics` and :func:`k2gen.campaign.verdict.time_optimal`: the figures the C
computed are those, bit for bit (NaN where they are NaN). The traces themselves are the
numpy batch plant's with the same controller, noise and commands.
"""

from __future__ import annotations

import numpy as np
import pytest

from k2gen.actuator.batch_plant import BatchPlant
from k2gen.actuator.envelope import sample_envelope
from k2gen.campaign.c_runner import LEVELS, chunk_runs, run_chunk
from k2gen.campaign.corners import corner_samples
from k2gen.campaign.verdict import RUN_S, time_optimal
from k2gen.native.batch import BatchController
from k2gen.sil.metrics import hold_metrics, leak_recovery_ms, leak_window, step_metrics
from k2gen.sil.scenarios import step


def _samples():
    # the standard envelope, the hydraulic one (leak changes, fills, lines) and the corners
    return (sample_envelope(24, seed=3) + sample_envelope(24, seed=4, envelope="hydraulics")
            + corner_samples()[:16])


def _same(a: float, b: float) -> bool:
    return (np.isnan(a) and np.isnan(b)) or a == b


@pytest.mark.parametrize("prefix", ["k2_ampc", "k2_cmpc"])
def test_the_c_metrics_are_sil_metrics_of_the_same_traces(prefix: str) -> None:
    samples = _samples()
    metrics, p, u, ctrl = chunk_runs(prefix, samples, traces=True)
    limits = ctrl.spec.limits
    ts, p_max = limits.ts_s, limits.p_max_bar
    best = time_optimal(samples, [lv * p_max for lv in LEVELS], ts)
    checked = 0
    for j, level in enumerate(LEVELS):
        seg = step(level, limits, hold_s=RUN_S).steps[0]
        for i, s in enumerate(samples):
            c = metrics[j, i]
            leak = leak_window(s.pert.leak_time_s, s.pert.leak_drop_frac, ts)
            m = step_metrics(p[j, i], seg, ts, p_max, exclude=leak)
            hold = hold_metrics(p[j, i], u[j, i], seg, ts, m.settle_ms, exclude=leak)
            expect = {"overshoot_pct": m.overshoot_pct, "rise_ms": m.rise_ms,
                      "settle_ms": m.settle_ms, "ess_pct_pmax": m.ess_pct_pmax,
                      "hold_samples": hold.samples, "hold_p2p_bar": hold.p2p_bar,
                      "du_rms_ma": hold.du_rms_ma,
                      "leak_recovery_ms": leak_recovery_ms(p[j, i], seg, ts, leak),
                      "u_max_seen_ma": float(np.max(u[j, i])),
                      "p_max_seen_bar": float(np.max(p[j, i])),
                      "optimal_rise_ms": best[i][j].optimal_rise_ms,
                      "optimal_t90_ms": best[i][j].optimal_t90_ms,
                      "reachable": best[i][j].reachable}
            for name, value in expect.items():
                assert _same(float(c[name]), float(value)), (name, i, level, c[name], value)
            checked += 1
    assert checked == 3 * len(samples)
    # the set judged has every kind of run: leak windows, unsettled runs, out of reach
    assert np.any(~np.isnan(metrics["leak_recovery_ms"]))
    assert np.any(metrics["reachable"] == 0) and np.any(metrics["reachable"] == 1)


def test_the_c_loop_is_the_numpy_loop() -> None:
    samples = _samples()
    prefix = "k2_ampc"
    _, p_c, u_c, ctrl = chunk_runs(prefix, samples, traces=True)
    drifting = np.array([bool(s.pert.drift_time_constant_frac or s.pert.drift_gain_frac)
                         for s in samples])
    for j, level in enumerate(LEVELS):
        sc = step(level, ctrl.spec.limits, hold_s=RUN_S)
        plant = BatchPlant([(s.model, s.pert) for s in samples], noise="counter")
        batch = BatchController(prefix, len(samples))
        for k, r in enumerate(sc.r_bar):
            p = plant.p_bar.copy()
            assert np.array_equal(p[~drifting], p_c[j, ~drifting, k]), k
            u, _ = batch.step(plant.measure(), np.full(len(samples), r))
            assert np.array_equal(u[~drifting], u_c[j, ~drifting, k]), k
            plant.step(u)
    # (a plant drifting within the run calls exp each sample, numpy's or the C library's,
    # which may differ in the last bit: the open-loop test holds those to 1e-12 bar; in
    # closed loop, with noise and quantization, such a bit may grow into another sample)
    assert np.sum(~drifting) >= 16


def test_the_chunk_s_drift_table_changes_no_bit() -> None:
    # a chunk's runs read the drifting poles and gains its time-optimal run tabled; the C
    # plant stepped alone computes them every step: the same traces, bit for bit
    from k2gen.native.plant import CBatchPlant

    samples = [s for s in sample_envelope(24, seed=3) if s.pert.drift_time_constant_frac][:8]
    prefix = "k2_ampc"
    _, p_c, u_c, ctrl = chunk_runs(prefix, samples, traces=True)
    j = 1
    sc = step(LEVELS[j], ctrl.spec.limits, hold_s=RUN_S)
    plant = CBatchPlant([(s.model, s.pert) for s in samples])
    batch = BatchController(prefix, len(samples))
    for k, r in enumerate(sc.r_bar):
        assert np.array_equal(plant.p_bar, p_c[j, :, k]), k
        u, _ = batch.step(plant.measure(), np.full(len(samples), r))
        assert np.array_equal(u, u_c[j, :, k]), k
        plant.step(u)
    assert len(samples) == 8


def test_a_chunk_s_rows_do_not_depend_on_its_other_samples() -> None:
    samples = sample_envelope(20, seed=8, envelope="hydraulics")
    whole = run_chunk("k2_ampc", samples)
    part = run_chunk("k2_ampc", samples[5:9])
    picked = [r for r in whole if 5 <= r["sample"] < 9]
    key = lambda r: (r["sample"], r["level_pct"])  # noqa: E731
    for a, b in zip(sorted(picked, key=key), sorted(part, key=key), strict=True):
        assert a.keys() == b.keys()
        assert all(_same(a[k], b[k]) if isinstance(a[k], float) else a[k] == b[k] for k in a)
