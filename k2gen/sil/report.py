"""Tables and PNG plots from closed-loop trajectories."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from k2gen.controllers import catalogue
from k2gen.sil.criterion import (
    ESS_MAX_PCT_PMAX,
    OVERSHOOT_MAX_PCT,
    Limits,
    failure_reason,
    passes,
)
from k2gen.sil.loop import Trajectory
from k2gen.sil.metrics import (
    SETTLING_BAND,
    StepMetrics,
    TrackingMetrics,
    rise_marks,
)
from k2gen.sil.scenarios import StepSegment


def thesis_cell(controller: str, level_pct: int) -> str:
    """The thesis's result of the controller's architecture at a step level, or "–".

    The catalogue says which thesis table an architecture is set against; one without
    a thesis counterpart has none.
    """
    ref = catalogue.controller(controller).architecture.thesis
    th = None if ref is None else ref.steps.get(level_pct)
    return f"{th[0]} / {th[1]} / {th[2]} ({ref.label})" if th else "–"


@dataclass(frozen=True)
class StepRow:
    """One line of the step table."""

    controller: str
    plant: str
    level_pct: int
    metrics: StepMetrics
    optimal_rise_ms: float
    #: RMS of u(k) - u(k-1) over the hold after settling, mA (docs/requirements.md §9)
    du_rms_ma: float = math.nan
    #: the plant's own bounds of the criterion (docs/requirements.md §7); None: no verdict
    limits: Limits | None = None

    @property
    def passed(self) -> bool | None:
        """The verdict of docs/requirements.md §7; None without limits or out of reach."""
        if self.limits is None or not self.limits.reachable:
            return None
        return passes(self.metrics, self.limits)

    @property
    def verdict(self) -> str:
        """``pass``, ``FAIL: <the bounds missed>`` or ``out of reach`` (not counted)."""
        if self.limits is None:
            return "–"
        if not self.limits.reachable:
            return "out of reach (not counted)"
        reason = failure_reason(self.metrics, self.limits)
        return f"FAIL: {reason}" if reason else "pass"


@dataclass(frozen=True)
class TrackingRow:
    """One line of the tracking table."""

    controller: str
    plant: str
    scenario: str
    metrics: TrackingMetrics


def _fmt(value: float, digits: int = 1) -> str:
    return "n/a" if math.isnan(value) else f"{value:.{digits}f}"


def step_table(rows: Sequence[StepRow], thesis: bool = True) -> str:
    """Markdown table of the steps, with the plant's own bounds and the verdict beside them.

    The rise and settling bounds are the plant's (docs/requirements.md §7: max(120 ms, 1.5 x
    its time-optimal rise), max(120 ms, 2 x its time to 90 % at U_max)); the hold's RMS
    command change (§9) is shown when the rows carry it, the thesis's result of the
    architecture when ``thesis`` (not for a user's own valve).
    """
    du = any(not math.isnan(r.du_rms_ma) for r in rows)
    judged = any(r.limits is not None for r in rows)
    cols = ["controller", "plant", "step % P_max", f"overshoot % (≤ {OVERSHOOT_MAX_PCT:g})",
            "T_r ms", "time-optimal T_r ms"]
    cols += ["T_r bound ms"] if judged else []
    cols += ["T_s ms"] + (["T_s bound ms"] if judged else [])
    cols += ["RMS du mA"] if du else []
    cols += [f"e_ss % P_max (≤ {ESS_MAX_PCT_PMAX:g})"]
    cols += ["verdict"] if judged else []
    cols += ["thesis ŝ % / T_r / T_s"] if thesis else []
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        m, lim = r.metrics, r.limits
        cells = [r.controller, r.plant, str(r.level_pct), _fmt(m.overshoot_pct),
                 _fmt(m.rise_ms, 0), _fmt(r.optimal_rise_ms, 0)]
        cells += [_fmt(lim.rise_limit_ms, 0) if lim else "–"] if judged else []
        cells += [_fmt(m.settle_ms, 0)]
        cells += [_fmt(lim.settle_limit_ms, 0) if lim else "–"] if judged else []
        cells += [_fmt(r.du_rms_ma, 1)] if du else []
        cells += [_fmt(m.ess_pct_pmax, 3)]
        cells += [r.verdict] if judged else []
        cells += [thesis_cell(r.controller, r.level_pct)] if thesis else []
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def tracking_table(rows: Sequence[TrackingRow]) -> str:
    """Markdown table of the whole-run tracking errors."""
    head = ("| controller | plant | scenario | RMS error % P_max | max error % P_max "
            "| overshoot % | u range mA | p max bar |\n|---|---|---|---|---|---|---|---|\n")
    lines = [f"| {r.controller} | {r.plant} | {r.scenario} | {r.metrics.rms_pct_pmax:.2f} "
             f"| {r.metrics.max_err_pct_pmax:.2f} | {r.metrics.overshoot_pct:.1f} "
             f"| {r.metrics.u_min_ma:.0f}..{r.metrics.u_max_ma:.0f} "
             f"| {r.metrics.p_max_seen_bar:.2f} |" for r in rows]
    return head + "\n".join(lines) + "\n"


def plot_trajectory(traj: Trajectory, path: Path, title: str,
                    step: StepSegment | None = None, row: StepRow | None = None) -> Path:
    """Pressure, reference and command over time, in one PNG.

    With the run's ``step``: the 5 % settling band around its target and the 10 % and 90 %
    marks of the rise; with its ``row``, the figures and the verdict in the title.
    """
    # here, not at import: a campaign's workers import the SIL's tables without plotting
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_p, ax_u) = plt.subplots(2, 1, figsize=(8, 5), sharex=True,
                                     gridspec_kw={"height_ratios": [2, 1]})
    if step is not None:
        size = step.to_bar - step.from_bar
        band = SETTLING_BAND * abs(size)
        ax_p.axhspan(step.to_bar - band, step.to_bar + band, color="C2", alpha=0.15, lw=0,
                     label=f"±{SETTLING_BAND:.0%} band")
        for frac, k in zip((0.1, 0.9), rise_marks(traj.p_bar, step), strict=True):
            level = step.from_bar + frac * size
            ax_p.axhline(level, color="C1", ls=":", lw=0.8)
            if k is not None:
                t = traj.t_s[step.start + k]
                ax_p.plot([t], [level], "o", color="C1", ms=4,
                          label="10 / 90 % of the step" if frac == 0.1 else None)
    ax_p.plot(traj.t_s, traj.r_bar, "k--", lw=1, label="reference")
    ax_p.plot(traj.t_s, traj.p_meas_bar, color="0.7", lw=0.6, label="measured")
    ax_p.plot(traj.t_s, traj.p_bar, "C0", lw=1.2, label="pressure")
    ax_p.set_ylabel("p [bar]")
    ax_p.legend(loc="upper right", fontsize=8)
    ax_p.grid(alpha=0.3)
    if row is not None:
        m = row.metrics
        title += (f"\novershoot {m.overshoot_pct:.1f} %, rise {m.rise_ms:.0f} ms, settling "
                  f"{m.settle_ms:.0f} ms, e_ss {m.ess_pct_pmax:.3f} % P_max: {row.verdict}")
    ax_p.set_title(title, fontsize=9)
    ax_u.plot(traj.t_s, traj.u_ma, "C3", lw=1)
    ax_u.set_ylabel("u [mA]")
    ax_u.set_xlabel("t [s]")
    ax_u.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    # no metadata: the same run gives the same bytes
    fig.savefig(path, dpi=90, metadata={"Software": None})
    plt.close(fig)
    return path
