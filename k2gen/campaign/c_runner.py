"""One chunk of a campaign in one C call: controller, C plant and metrics (issue 26).

The engine ``c`` of :mod:`k2gen.campaign.engine` (``--engine c``), not yet the default: its
plants draw their noise from the counter-based stream of :mod:`k2gen.actuator.noise`, with
which a marginal corner of the envelope fails the corner test on its fixed seed for every
shipped controller (those corners pass or fail by their noise draw in either engine:
:mod:`k2gen.studies.corner_noise`, :mod:`k2gen.campaign.engine`), so making it the default
waits for controllers that hold them under any noise (issue 27).

The closed loop, the plant and the metrics run in C (:mod:`k2gen.native.chunk`); this module
says what is judged (the step segment, the leak's window, the windows of
:mod:`k2gen.sil.metrics`) and turns the metrics into rows with the verdicts of
:mod:`k2gen.campaign.verdict`.
"""

from __future__ import annotations

from collections.abc import Mapping

from k2gen.actuator.batch_plant import BatchPlant
from k2gen.actuator.envelope import EnvelopeSample
from k2gen.campaign.runner import LEVELS, campaign_row
from k2gen.campaign.verdict import (
    REACH_MARGIN,
    RUN_S,
    Limits,
)
from k2gen.native.batch import BatchController
from k2gen.native.chunk import Level, RunConstants, run_levels
from k2gen.sil.metrics import (
    HOLD_P2P_WINDOW_S,
    SS_WINDOW_S,
    HoldMetrics,
    StepMetrics,
    leak_window,
)
from k2gen.sil.scenarios import step
from k2gen.sil.suite import Generated


def chunk_runs(prefix: str, samples: list[EnvelopeSample], levels: tuple[float, ...] = LEVELS,
               generated: Generated | None = None,
               calibration: Mapping[str, float] | None = None, traces: bool = False):
    """The C chunk of ``samples``: metrics per level and sample, and the traces if asked.

    Returns ``(metrics, p_bar, u_ma, ctrl)``: :func:`k2gen.native.chunk.run_levels`'s and
    the batch controller that ran.
    """
    generated = generated or Generated()
    ctrl = BatchController(prefix, [dict(calibration or {})] * len(samples),
                           generated.directory, generated.specs.get(prefix))
    limits = ctrl.spec.limits
    ts, p_max = limits.ts_s, limits.p_max_bar
    c_levels = []
    for lv in levels:
        sc = step(lv, limits, hold_s=RUN_S)
        seg, level_bar = sc.steps[0], lv * p_max
        c_levels.append(Level(sc.r_bar, seg.start, seg.stop, seg.from_bar, seg.to_bar,
                              0.1 * level_bar, 0.9 * level_bar, REACH_MARGIN * level_bar))
    run = RunConstants(ts, p_max, max(1, int(round(SS_WINDOW_S / ts))),
                       int(round(HOLD_P2P_WINDOW_S / ts)), int(round(RUN_S / ts)))
    plant = BatchPlant([(s.model, s.pert) for s in samples], noise="counter")
    exclude = [leak_window(s.pert.leak_time_s, s.pert.leak_drop_frac, ts) for s in samples]
    metrics, p_bar, u_ma = run_levels(ctrl, plant, c_levels, run, exclude, traces)
    return metrics, p_bar, u_ma, ctrl


def run_chunk(prefix: str, samples: list[EnvelopeSample],
              levels: tuple[float, ...] = LEVELS, generated: Generated | None = None,
              calibration: Mapping[str, float] | None = None) -> list[dict]:
    """One row per sample and level: every plant parameter, the metrics and the verdicts.

    ``passed`` is docs/requirements.md §7's criterion (settling and steady error outside the 150 ms
    after a leak change); ``stable`` and ``leak_ok`` §8's, ``activity_ok`` section
    11's (``du_rms_ma`` against ``du_limit_ma``); ``passed_all`` all four.
    ``status_samples`` counts the samples whose status word was not 0, ``status_bits`` is
    every bit seen.

    The rows depend on the samples alone (each plant has its own counter-based noise
    stream, each controller instance its own state), never on how samples were grouped
    into chunks. ``generated`` says where the controllers come from (a ``--model`` folder);
    ``calibration`` overrides default fields in every instance (a tuning study).
    """
    if not samples:
        return []
    metrics, _, _, ctrl = chunk_runs(prefix, samples, levels, generated, calibration)
    p_max = ctrl.spec.limits.p_max_bar
    rows = []
    plant_rows = [s.row() for s in samples]  # once per plant, not per level
    for j, level in enumerate(levels):
        to_bar = level * p_max
        # Python floats and ints, field by field (numpy scalars one by one are slow)
        c = {name: metrics[name][j].tolist() for name in metrics.dtype.names}
        for i, s in enumerate(samples):
            m = StepMetrics(0.0, to_bar, c["overshoot_pct"][i], c["rise_ms"][i],
                            c["settle_ms"][i], c["ess_pct_pmax"][i])
            hold = HoldMetrics(c["hold_samples"][i], c["hold_p2p_bar"][i], c["du_rms_ma"][i])
            lim = Limits(c["optimal_rise_ms"][i], c["optimal_t90_ms"][i],
                         bool(c["reachable"][i]))
            rows.append({
                **campaign_row(plant_rows[i], s.pert, prefix, level, m, hold,
                               c["leak_recovery_ms"][i], lim, c["u_max_seen_ma"][i],
                               c["p_max_seen_bar"][i]),
                "status_samples": c["status_samples"][i],
                "status_bits": c["status_bits"][i],
            })
    return rows
