"""What a log must show before it is fitted, and what a fit must be before it is written.

Identification refuses what it cannot identify (docs/model-file.md §2.1), each with one error
naming the reason and the fix:

- before the fit (bad input, exit 2): too few samples; a pressure that never rises (the valve
  never leaves its dead zone); a current without excitation for the model's order (too few
  distinct levels or changes); a pressure above ``--p-max`` by more than the log's noise;
- after it (a refused fit, exit 3): a time constant longer than a fifth of the log, which the
  log cannot tell from an integrator.
"""

from __future__ import annotations

import math

import numpy as np

from k2gen.actuator.model import HammersteinModel
from k2gen.errors import K2GenError, RefusedFitError
from k2gen.identify.logs import ActuatorLog, full_scale_tolerance

MIN_SAMPLES = 200


def region_count(regions: int, bands: tuple[float, ...] | list[float]) -> int:
    """Regions of the model to fit: one more than the band boundaries, else ``regions``."""
    return len(bands) + 1 if bands else regions
#: the pressure must move by this fraction of p_max, or the valve never left its dead zone
MIN_RISE = 0.01
#: the current is binned at this fraction of u_max before its levels and changes are counted
#: (a measured current's noise does not make levels)
LEVEL_BIN = 0.01
#: a time constant longer than this fraction of the log is not told from an integrator
MAX_TAU_FRACTION = 0.2


def required_levels(n_regions: int) -> int:
    """Distinct current levels: two acting in each region (its dead zone and gain) and rest."""
    return 2 * n_regions + 1


def required_changes(n_regions: int) -> int:
    """Changes of the current level: one per continuous parameter.

    The dead zone, pole and gain of each region and the lag: each change is a transient
    that shows them.
    """
    return 3 * n_regions + 1


def excitation_of(u_ma: np.ndarray, u_max_ma: float) -> tuple[int, int]:
    """Distinct levels and level changes of the current, binned at ``LEVEL_BIN`` of u_max."""
    level = np.round(np.asarray(u_ma, float) / (LEVEL_BIN * u_max_ma)).astype(np.int64)
    return int(np.unique(level).size), int(np.count_nonzero(np.diff(level)))


def check_log(log: ActuatorLog, n_regions: int, u_max_ma: float, p_max_bar: float) -> None:
    """Refuse a log that cannot identify a model of ``n_regions`` regions.

    Raises
    ------
    K2GenError
        Too short, the valve never opens, no excitation, or a pressure above ``p_max_bar``.

    """
    if len(log) < MIN_SAMPLES:
        raise K2GenError(f"{log.source}: samples", f"at least {MIN_SAMPLES} for the fit: "
                         "log longer", len(log))
    p_rise = float(np.percentile(log.p_bar, 99) - np.percentile(log.p_bar, 1))
    if p_rise < MIN_RISE * p_max_bar:
        raise K2GenError(f"{log.source}: u_ma", "a current that leaves the dead zone (the "
                         f"pressure must rise by at least {MIN_RISE:.0%} of p_max): log "
                         "currents above the dead zone", f"pressure range {p_rise:.3g} bar")
    levels, changes = excitation_of(log.u_ma, u_max_ma)
    need_levels, need_changes = required_levels(n_regions), required_changes(n_regions)
    if levels < need_levels or changes < need_changes:
        raise K2GenError(
            f"{log.source}: u_ma", f"a current that excites {n_regions} region(s): at least "
            f"{need_levels} distinct levels and {need_changes} changes (bins of "
            f"{LEVEL_BIN:.0%} of u_max); log steps or a staircase over the current range "
            "(k2gen.identify.excitation)", f"{levels} level(s), {changes} change(s)")
    tol_bar = full_scale_tolerance(log.p_bar, p_max_bar)
    peak = float(np.max(log.p_bar))
    if peak > p_max_bar + tol_bar:
        raise K2GenError("--p-max", f"at least the log's peak pressure {peak:.4g} bar less "
                         f"its noise ({tol_bar:.2g} bar) in {log.source}: give the valve's "
                         f"full scale, --p-max {math.ceil(peak):d} or more", p_max_bar)


def check_fit(model: HammersteinModel, log: ActuatorLog) -> None:
    """Refuse a fitted model whose time constants the log is too short to show.

    Raises
    ------
    RefusedFitError
        A region's time constant is longer than ``MAX_TAU_FRACTION`` of the log.

    """
    duration_s = len(log) * log.ts_s
    limit_s = MAX_TAU_FRACTION * duration_s
    for j, region in enumerate(model.regions):
        tau_s = -log.ts_s / math.log(region.pole)
        if tau_s > limit_s:
            raise RefusedFitError(
                f"region[{j}] time constant, s", f"at most {MAX_TAU_FRACTION:g} of the "
                f"log ({limit_s:.3g} s of {duration_s:.3g} s): the log cannot tell it from an "
                "integrator; log a longer record, with the current held until the pressure "
                "settles", float(f"{tau_s:.4g}"))
