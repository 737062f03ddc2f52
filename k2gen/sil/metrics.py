"""Step-response metrics of docs/requirements.md §3, and tracking errors for other references."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from k2gen.sil.scenarios import StepSegment

SETTLING_BAND = 0.05  #: settling band, fraction of the step size
SS_WINDOW_S = 0.1  #: the steady-state error is the mean error over the last 100 ms of a hold


@dataclass(frozen=True)
class StepMetrics:
    """Metrics of one step; times in ms, overshoot in % of the step size.

    ``rise_ms`` is NaN when the response never reaches 90 %, ``settle_ms`` when it never
    settles inside the band.
    """

    from_bar: float
    to_bar: float
    overshoot_pct: float
    rise_ms: float
    settle_ms: float
    ess_pct_pmax: float


def step_metrics(p_bar: np.ndarray, seg: StepSegment, ts_s: float, p_max_bar: float,
                 window_s: float = SS_WINDOW_S) -> StepMetrics:
    """Overshoot, 10-90 % rise, 5 % settling and steady-state error of one step.

    Examples
    --------
    >>> seg = StepSegment(0, 100, 0.0, 1.0)
    >>> m = step_metrics(np.minimum(np.arange(100) / 10.0, 1.0), seg, 1e-3, 42.0)
    >>> (float(m.overshoot_pct), float(m.rise_ms))
    (0.0, 8.0)

    """
    y = np.asarray(p_bar[seg.start:seg.stop], dtype=float)
    size = seg.to_bar - seg.from_bar
    progress = (y - seg.from_bar) / size if size else np.zeros_like(y)
    overshoot = max(0.0, float(np.max(progress)) - 1.0) * 100.0
    i10 = np.flatnonzero(progress >= 0.1)
    i90 = np.flatnonzero(progress >= 0.9)
    rise = (i90[0] - i10[0]) * ts_s * 1e3 if len(i90) and len(i10) else math.nan
    outside = np.flatnonzero(np.abs(y - seg.to_bar) > SETTLING_BAND * abs(size))
    if len(outside) == 0:
        settle = 0.0
    elif outside[-1] == len(y) - 1:
        settle = math.nan
    else:
        settle = (outside[-1] + 1) * ts_s * 1e3
    n_win = max(1, int(round(window_s / ts_s)))
    ess = abs(seg.to_bar - float(np.mean(y[-n_win:]))) / p_max_bar * 100.0
    return StepMetrics(seg.from_bar, seg.to_bar, overshoot, rise, settle, ess)


@dataclass(frozen=True)
class TrackingMetrics:
    """Whole-run tracking: RMS and largest error in % P_max, overshoot above the top reference."""

    rms_pct_pmax: float
    max_err_pct_pmax: float
    overshoot_pct: float
    u_min_ma: float
    u_max_ma: float
    p_max_seen_bar: float


def tracking_metrics(p_bar: np.ndarray, r_bar: np.ndarray, u_ma: np.ndarray,
                     p_max_bar: float) -> TrackingMetrics:
    """Tracking errors over a whole run."""
    err = np.asarray(p_bar) - np.asarray(r_bar)
    top = float(np.max(r_bar))
    overshoot = max(0.0, (float(np.max(p_bar)) - top) / top * 100.0) if top > 0 else 0.0
    return TrackingMetrics(
        rms_pct_pmax=float(np.sqrt(np.mean(err**2))) / p_max_bar * 100.0,
        max_err_pct_pmax=float(np.max(np.abs(err))) / p_max_bar * 100.0,
        overshoot_pct=overshoot,
        u_min_ma=float(np.min(u_ma)),
        u_max_ma=float(np.max(u_ma)),
        p_max_seen_bar=float(np.max(p_bar)),
    )
