"""SIL plots: the 5 % band, the reference, the 10/90 % marks and the figures in the title."""

from __future__ import annotations

import numpy as np

from k2gen.sil.loop import Trajectory
from k2gen.sil.metrics import step_metrics
from k2gen.sil.report import StepRow, plot_trajectory
from k2gen.sil.scenarios import StepSegment


def _pyplot():
    """pyplot, as the report imports it when it plots (a worker never loads it)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def test_a_step_plot_shows_band_reference_marks_and_figures(tmp_path, monkeypatch) -> None:
    n, ts = 400, 1e-3
    t = np.arange(n) * ts
    r = np.where(t >= 0.05, 20.0, 0.0)
    p = np.where(t >= 0.05, 20.0 * (1 - np.exp(-(t - 0.05) / 0.02)), 0.0)
    traj = Trajectory("step 50 %", "plant", t, r, p, p, np.zeros(n), np.zeros(n))
    seg = StepSegment(50, n, 0.0, 20.0)
    row = StepRow("k2_x", "plant", 50, step_metrics(p, seg, ts, 40.0), 30.0)
    figs = []
    monkeypatch.setattr(_pyplot(), "close", figs.append)
    path = plot_trajectory(traj, tmp_path / "run.png", "k2_x on plant: step 50 %", seg, row)
    assert path.stat().st_size > 10_000
    ax = figs[0].axes[0]
    title = ax.get_title()
    m = row.metrics
    assert f"rise {m.rise_ms:.0f} ms" in title and f"overshoot {m.overshoot_pct:.1f} %" in title
    assert title.endswith(": –")  # no limits given: no verdict
    band = [pt for pt in ax.patches]
    ys = band[0].get_path().vertices[:, 1] if band else []
    assert band and np.isclose(min(band[0].get_transform().transform([[0, y] for y in ys])
                                   [:, 1]), min(ax.transData.transform([[0, 19.0]])[:, 1]))
    labels = [line.get_label() for line in ax.lines]
    assert "reference" in labels and "10 / 90 % of the step" in labels
    marks = [line for line in ax.lines if line.get_marker() == "o"]
    t_marks = sorted(float(line.get_xdata()[0]) for line in marks)
    # 10 % at 0.05 + 0.02 ln(1/0.9) s, 90 % at 0.05 + 0.02 ln 10 s (to a sample)
    assert np.allclose(t_marks, [0.05 + 0.02 * np.log(1 / 0.9), 0.05 + 0.02 * np.log(10)],
                       atol=1.5e-3)
    assert any("band" in str(pt.get_label()) for pt in ax.patches)


def test_a_tracking_plot_has_no_step_marks(tmp_path, monkeypatch) -> None:
    n = 100
    t = np.arange(n) * 1e-3
    traj = Trajectory("ramp", "plant", t, t, t, t, np.zeros(n), np.zeros(n))
    figs = []
    monkeypatch.setattr(_pyplot(), "close", figs.append)
    plot_trajectory(traj, tmp_path / "ramp.png", "ramp")
    ax = figs[0].axes[0]
    assert not ax.patches and ax.get_title() == "ramp"
