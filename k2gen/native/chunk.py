"""A campaign chunk in one C call: controller, plant and metrics (``batch_loop.c``).

:func:`run_levels` runs every instance of a :class:`~k2gen.native.batch.BatchController`
against its plant (the C twin of a :class:`~k2gen.actuator.batch_plant.BatchPlant`) for the
whole run at every level, and returns the metrics of :mod:`k2gen.sil.metrics` computed in C
(and, on request, the traces). The time-optimal figures of each plant
(:func:`k2gen.campaign.verdict.time_optimal`) are computed once per plant, in the same call.
What the metrics judge (segments, windows) comes from the caller, in numbers: this layer
knows no scenario.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from k2gen.actuator.batch_plant import BatchPlant
from k2gen.native.batch import BatchController
from k2gen.native.plant import fill_params, max_regions, struct_dtype


@dataclass(frozen=True)
class Level:
    """One level of a run: the reference per sample and the step segment the metrics judge.

    ``opt_lo_bar``, ``opt_hi_bar`` and ``reach_bar``: the time-optimal run's 10 % and 90 %
    thresholds and the pressure it must hold to call the level reachable.
    """

    r_bar: np.ndarray
    seg_start: int
    seg_stop: int
    from_bar: float
    to_bar: float
    opt_lo_bar: float
    opt_hi_bar: float
    reach_bar: float


@dataclass(frozen=True)
class RunConstants:
    """Sampling period, P_max and the windows of the metrics, in samples."""

    ts_s: float
    p_max_bar: float
    ss_window: int
    p2p_window: int
    opt_steps: int


def run_levels(ctrl: BatchController, plant: BatchPlant, levels: list[Level],
               run: RunConstants, exclude: list[tuple[int, int] | None],
               traces: bool = False) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Every instance at every level, in one C call.

    Parameters
    ----------
    ctrl : BatchController
        One instance per plant (its calibrations are used; its states are not touched).
    plant : BatchPlant
        The plants (their constants; the C plant draws the counter-based noise).
    levels : list of Level
        All of the same length.
    run : RunConstants
        What the metrics need besides the levels.
    exclude : list of (start, stop) or None
        Per instance, the run samples left out of settling and the hold (a leak change).
    traces : bool
        Also return the true pressure and the command of every run.

    Returns
    -------
    metrics : numpy structured array, shape (len(levels), n)
        The fields of ``k2l_metrics`` (batch_loop.h).
    p_bar, u_ma : arrays (len(levels), n, samples), or None
        The traces, when asked for.

    """
    ffi, n, n_levels = ctrl.ffi, ctrl.n, len(levels)
    n_steps = len(levels[0].r_bar)
    params = fill_params(ffi, plant)
    refs = [np.ascontiguousarray(lv.r_bar, dtype=np.float64) for lv in levels]
    c_levels = ffi.new("k2l_level[]", n_levels)
    for c, lv, r in zip(c_levels, levels, refs, strict=True):
        c.n_steps = len(r)
        c.r_bar = ffi.cast("double *", ffi.from_buffer(r))
        c.seg_start, c.seg_stop = lv.seg_start, lv.seg_stop
        c.from_bar, c.to_bar = lv.from_bar, lv.to_bar
        c.opt_lo_bar, c.opt_hi_bar, c.reach_bar = lv.opt_lo_bar, lv.opt_hi_bar, lv.reach_bar
    c_run = ffi.new("k2l_run *", {"ts_s": run.ts_s, "p_max_bar": run.p_max_bar,
                                  "ss_window": run.ss_window, "p2p_window": run.p2p_window,
                                  "opt_steps": run.opt_steps})
    ex_lo = np.array([-1 if e is None else e[0] for e in exclude], dtype=np.int64)
    ex_hi = np.array([-1 if e is None else e[1] for e in exclude], dtype=np.int64)
    queue = np.zeros(int(max(plant.constants()["delay"])) + 1)
    # the runs' traces and the metrics' work, then the drift table (batch_loop.c)
    scratch = np.zeros(3 * max(n_steps, run.opt_steps + 1) + 2 * max_regions() * run.opt_steps)
    out = ffi.new("k2l_metrics[]", n * n_levels)
    p_tr = np.zeros((n_levels, n, n_steps)) if traces else None
    u_tr = np.zeros((n_levels, n, n_steps)) if traces else None

    def ptr(a: np.ndarray | None, ctype: str = "double *"):
        return ffi.NULL if a is None else ffi.cast(ctype, ffi.from_buffer(a))

    getattr(ctrl.lib, f"{ctrl.prefix}_chunk")(
        n, params, ctrl._calibs, c_run, n_levels, c_levels, ptr(ex_lo, "int64_t *"),
        ptr(ex_hi, "int64_t *"), ptr(queue), ptr(scratch), out, ptr(p_tr), ptr(u_tr))
    metrics = np.frombuffer(ffi.buffer(out), dtype=struct_dtype(ffi, "k2l_metrics")).copy()
    return metrics.reshape(n_levels, n), p_tr, u_tr
