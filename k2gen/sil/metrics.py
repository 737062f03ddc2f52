"""Step-response metrics of docs/requirements.md §3, the hold's of §8 and §9, tracking errors.

A step's metrics may leave out a window of samples (the 150 ms after a leak change,
docs/requirements.md §8): settling and the steady-state error are measured outside it. The
hold after settling has two more: the true pressure's peak-to-peak (§8's stability clause: no
limit cycle) and the RMS of the command's change per sample (§9's command activity).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from k2gen.sil.scenarios import StepSegment

SETTLING_BAND = 0.05  #: settling band, fraction of the step size
SS_WINDOW_S = 0.2  #: the steady-state error is the mean error over the last 200 ms of a hold
#: after a leak change, settling, steady error and the hold are measured outside this, s
LEAK_EXCLUDE_S = 0.15
#: within this after a leak change the pressure is back in the settling band, s
LEAK_RECOVERY_S = 0.12
#: docs/requirements.md §9: RMS of u(k) - u(k-1) <= 5 mA at sigma <= 0.02 bar, 10 mA at 0.05 bar
DU_LIMITS = ((0.02, 5.0), (0.05, 10.0))
#: docs/requirements.md §8: the hold's peak-to-peak band is widened by this, bar
HOLD_P2P_MARGIN_BAR = 0.2
#: the hold's peak-to-peak is taken over its last 200 ms: a limit cycle does not decay and
#: shows in any window of a few of its periods (six of the slowest line's, 30 Hz), while the
#: tail of a response converging inside the 5 % band (up to 1 bar at 25 %) is settling's
#: business, not a cycle (docs/requirements-hydraulics-choices.md)
HOLD_P2P_WINDOW_S = 0.2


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


def _kept(seg: StepSegment, exclude: tuple[int, int] | None) -> np.ndarray:
    """True for the samples of ``seg`` outside ``exclude`` (run indices, ``[start, stop)``)."""
    k = np.arange(seg.start, seg.stop)
    if exclude is None:
        return np.ones(len(k), dtype=bool)
    return (k < exclude[0]) | (k >= exclude[1])


def rise_marks(p_bar: np.ndarray, seg: StepSegment) -> tuple[int | None, int | None]:
    """The first samples of ``seg`` (counted from its start) at 10 % and 90 % of the step.

    None where the pressure never gets there. The rise is the time between them.
    """
    y = np.asarray(p_bar[seg.start:seg.stop], dtype=float)
    size = seg.to_bar - seg.from_bar
    progress = (y - seg.from_bar) / size if size else np.zeros_like(y)
    marks = [np.flatnonzero(progress >= f) for f in (0.1, 0.9)]
    return tuple(int(m[0]) if len(m) else None for m in marks)  # type: ignore[return-value]


def step_metrics(p_bar: np.ndarray, seg: StepSegment, ts_s: float, p_max_bar: float,
                 window_s: float = SS_WINDOW_S, exclude: tuple[int, int] | None = None
                 ) -> StepMetrics:
    """Overshoot, 10-90 % rise, 5 % settling and steady-state error of one step.

    ``exclude`` (run sample indices ``[start, stop)``, e.g. :func:`leak_window`) is left out
    of settling and of the steady-state error's window.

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
    i10, i90 = rise_marks(p_bar, seg)
    rise = (i90 - i10) * ts_s * 1e3 if i10 is not None and i90 is not None else math.nan
    kept = _kept(seg, exclude)
    outside = np.flatnonzero((np.abs(y - seg.to_bar) > SETTLING_BAND * abs(size)) & kept)
    if len(outside) == 0:
        settle = 0.0
    elif outside[-1] == len(y) - 1:
        settle = math.nan
    else:
        settle = (outside[-1] + 1) * ts_s * 1e3
    n_win = max(1, int(round(window_s / ts_s)))
    ess = abs(seg.to_bar - float(np.mean(y[kept][-n_win:]))) / p_max_bar * 100.0
    return StepMetrics(seg.from_bar, seg.to_bar, overshoot, rise, settle, ess)


def leak_window(leak_time_s: float, leak_drop_frac: float, ts_s: float
                ) -> tuple[int, int] | None:
    """The run samples left out after a leak change, ``[start, stop)``; None without a leak.

    Examples
    --------
    >>> leak_window(0.5, 0.1, 1e-3), leak_window(0.5, 0.0, 1e-3)
    ((500, 650), None)

    """
    if not leak_drop_frac:
        return None
    start = int(round(leak_time_s / ts_s))
    return start, start + int(round(LEAK_EXCLUDE_S / ts_s))


def leak_recovery_ms(p_bar: np.ndarray, seg: StepSegment, ts_s: float,
                     window: tuple[int, int] | None) -> float:
    """How long after a leak change the pressure is outside the settling band, ms.

    The time from the leak to the last sample outside the band within the window. NaN when
    there is no leak in the step, or the pressure was not in the band when it came (still
    rising: then settling judges the run).
    """
    if window is None or not seg.start <= window[0] < seg.stop:
        return math.nan
    band = SETTLING_BAND * abs(seg.to_bar - seg.from_bar)
    if abs(p_bar[window[0]] - seg.to_bar) > band:
        return math.nan
    y = np.asarray(p_bar[window[0]:min(window[1], seg.stop)], dtype=float)
    outside = np.flatnonzero(np.abs(y - seg.to_bar) > band)
    return float(outside[-1] + 1) * ts_s * 1e3 if len(outside) else 0.0


@functools.lru_cache(maxsize=4096)  # a campaign asks it of every plant at every level, twice
def du_limit_ma(noise_sigma_bar: float) -> float:
    """docs/requirements.md §9's limit on the RMS command change at sensor noise ``sigma``, mA.

    5 mA at sigma <= 0.02 bar, 10 mA at 0.05 bar, linear between (and held beyond 0.05).

    Examples
    --------
    >>> du_limit_ma(0.0), du_limit_ma(0.035), du_limit_ma(0.05)
    (5.0, 7.5, 10.0)

    """
    (s0, d0), (s1, d1) = DU_LIMITS
    return float(np.interp(noise_sigma_bar, [s0, s1], [d0, d1]))


def hold_p2p_limit_bar(noise_sigma_bar: float, quant_step_bar: float) -> float:
    """docs/requirements.md §8's bound on a hold's true peak-to-peak, bar.

    The noise band, +-3 sigma (6 sigma wide) plus one quantization step, widened by 0.2 bar:
    a controller that follows the noise by design moves the pressure within it.
    """
    return 6.0 * noise_sigma_bar + quant_step_bar + HOLD_P2P_MARGIN_BAR


@dataclass(frozen=True)
class HoldMetrics:
    """The hold after settling: its samples, true peak-to-peak (bar), RMS of du (mA)."""

    samples: int
    p2p_bar: float
    du_rms_ma: float


def hold_metrics(p_bar: np.ndarray, u_ma: np.ndarray, seg: StepSegment, ts_s: float,
                 settle_ms: float, exclude: tuple[int, int] | None = None) -> HoldMetrics:
    """Peak-to-peak of the true pressure and RMS of ``u(k) - u(k-1)`` over the hold.

    The hold runs from the settling time to the end of the step, without ``exclude``; for a
    step that never settles, over its second half (so a chattering run still has a figure).
    A change ``u(k) - u(k-1)`` counts when ``k - 1`` and ``k`` are both in the hold; the
    peak-to-peak is over the hold's last ``HOLD_P2P_WINDOW_S``.

    Examples
    --------
    >>> seg = StepSegment(0, 8, 0.0, 1.0)
    >>> u = np.array([0.0, 0, 0, 0, 1, -1, 1, -1])
    >>> m = hold_metrics(np.ones(8), u, seg, 1e-3, settle_ms=4.0)
    >>> m.samples, m.p2p_bar, round(m.du_rms_ma, 6)
    (3, 0.0, 2.0)

    """
    n = seg.stop - seg.start
    first = (int(round(settle_ms / (ts_s * 1e3))) if math.isfinite(settle_ms) else n // 2)
    k = np.arange(seg.start + max(first, 1), seg.stop)
    if exclude is not None:
        k = k[(k < exclude[0]) | (k >= exclude[1])]
    if len(k) == 0:
        return HoldMetrics(0, math.nan, math.nan)
    p = np.asarray(p_bar, dtype=float)[k[k >= seg.stop - int(round(HOLD_P2P_WINDOW_S / ts_s))]]
    p2p = float(np.max(p) - np.min(p)) if len(p) else math.nan
    # a change counts when both its samples are in the hold (not the one across the window)
    k_du = k[1:][np.diff(k) == 1]
    if len(k_du) == 0:
        return HoldMetrics(0, p2p, math.nan)
    u = np.asarray(u_ma, dtype=float)
    du = u[k_du] - u[k_du - 1]
    return HoldMetrics(len(k_du), p2p, float(np.sqrt(np.mean(du**2))))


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
