"""One chunk of a campaign: its envelope samples x the levels, every run in the batch engine."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from k2gen.actuator.batch_plant import BatchPlant
from k2gen.actuator.envelope import EnvelopeSample
from k2gen.actuator.plant import Perturbations
from k2gen.campaign.engine import LEVELS
from k2gen.campaign.verdict import (
    RUN_S,
    Limits,
    leak_recovered,
    passes,
    quiet,
    stable,
    time_optimal,
)
from k2gen.native.batch import BatchController
from k2gen.sil.metrics import (
    HoldMetrics,
    StepMetrics,
    du_limit_ma,
    hold_metrics,
    hold_p2p_limit_bar,
    leak_recovery_ms,
    leak_window,
    step_metrics,
)
from k2gen.sil.scenarios import step
from k2gen.sil.suite import Generated


def run_chunk(prefix: str, samples: list[EnvelopeSample],
              levels: tuple[float, ...] = LEVELS, generated: Generated | None = None,
              calibration: Mapping[str, float] | None = None,
              sensor_at: str = "clutch") -> list[dict]:
    """One row per sample and level: every plant parameter, the metrics and the verdicts.

    ``passed`` is docs/requirements.md §7's criterion (settling and steady error outside the 150 ms
    after a leak change); ``stable`` and ``leak_ok`` §8's, ``activity_ok`` section
    11's (``du_rms_ma`` against ``du_limit_ma``); ``passed_all`` all four.

    The rows depend on the samples alone (each plant has its own noise seed, each
    controller instance its own state), never on how samples were grouped into chunks.
    ``generated`` says where the controllers come from (a ``--model`` folder);
    ``calibration`` overrides default fields in every instance (a tuning study);
    ``sensor_at`` is where the plants measure the pressure (:class:`BatchPlant`'s; the
    criterion judges the clutch pressure either way).
    """
    if not samples:
        return []
    generated = generated or Generated()
    ctrl = BatchController(prefix, [dict(calibration or {})] * len(samples),
                           generated.directory, generated.specs.get(prefix))
    limits = ctrl.spec.limits
    ts, p_max = limits.ts_s, limits.p_max_bar
    best = time_optimal(samples, [lv * p_max for lv in levels], ts)
    rows = []
    for j, level in enumerate(levels):
        sc = step(level, limits, hold_s=RUN_S)
        plant = BatchPlant([(s.model, s.pert) for s in samples], sensor_at=sensor_at)
        ctrl.reset()
        p = np.empty((len(sc.r_bar), len(samples)))
        u_all = np.empty_like(p)
        for k, r in enumerate(sc.r_bar):
            p[k] = plant.p_bar
            u, _ = ctrl.step(plant.measure(), np.full(len(samples), r))
            u_all[k] = u
            plant.step(u)
        u_max = np.max(u_all, axis=0)
        seg = sc.steps[0]
        for i, s in enumerate(samples):
            leak = leak_window(s.pert.leak_time_s, s.pert.leak_drop_frac, ts)
            m = step_metrics(p[:, i], seg, ts, p_max, exclude=leak)
            hold = hold_metrics(p[:, i], u_all[:, i], seg, ts, m.settle_ms, exclude=leak)
            recovery = leak_recovery_ms(p[:, i], seg, ts, leak)
            p_seen = float(np.max(p[:, i])) if np.all(np.isfinite(p[:, i])) else math.nan
            rows.append(campaign_row(s.row(), s.pert, prefix, level, m, hold, recovery,
                                     best[i][j], float(u_max[i]), p_seen))
    return rows


def campaign_row(plant_row: dict, pert: Perturbations, prefix: str, level: float, m: StepMetrics,
                 hold: HoldMetrics, recovery_ms: float, lim: Limits, u_max_seen_ma: float,
                 p_max_seen_bar: float) -> dict:
    """One run's row: the plant's parameters, its metrics and every verdict on them.

    Both engines (this module's and :mod:`k2gen.campaign.c_runner`) build their rows here,
    so that a verdict or a column cannot change in one of them only.
    """
    verdicts = {"passed": passes(m, lim) if lim.reachable else False,
                "stable": stable(hold, pert), "leak_ok": leak_recovered(recovery_ms),
                "activity_ok": quiet(hold, pert)}
    return {
        **plant_row, "controller": prefix, "level_pct": int(round(level * 100)),
        "overshoot_pct": float(m.overshoot_pct), "rise_ms": float(m.rise_ms),
        "settle_ms": float(m.settle_ms), "ess_pct_pmax": float(m.ess_pct_pmax),
        "optimal_rise_ms": float(lim.optimal_rise_ms),
        "optimal_t90_ms": float(lim.optimal_t90_ms),
        "reachable": lim.reachable,
        **verdicts,
        "passed_all": all(verdicts.values()),
        "hold_p2p_bar": hold.p2p_bar,
        "hold_p2p_limit_bar": hold_p2p_limit_bar(pert.noise_sigma_bar, pert.quant_step_bar),
        "leak_recovery_ms": recovery_ms,
        "du_rms_ma": hold.du_rms_ma, "du_limit_ma": du_limit_ma(pert.noise_sigma_bar),
        "u_max_seen_ma": u_max_seen_ma,
        "p_max_seen_bar": p_max_seen_bar,
    }
