"""The batch engine against today's per-sample loop, and the campaign on 1 and 2 workers.

Wall-clock figures, so they live here and in ``make bench``, never in a test: both sides of
a ratio are measured in the same run, one after the other, on the same plants.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from k2gen.actuator.batch_plant import BatchPlant
from k2gen.actuator.envelope import sample_envelope
from k2gen.actuator.plant import Plant
from k2gen.campaign.run import run_campaign
from k2gen.native.batch import BatchController
from k2gen.native.ffi import CController
from k2gen.sil.loop import run_closed_loop
from k2gen.sil.scenarios import step

BATCH = 1000
SINGLE_RUNS = 4
CAMPAIGN_SAMPLES = 10_000


def steps_per_s(prefix: str) -> tuple[float, float]:
    """Closed-loop steps/s on one core: per-sample loop, then the batch engine."""
    samples = sample_envelope(BATCH, seed=1)
    sc = step(0.5, hold_s=1.5)
    ctrl = CController(prefix)
    t0 = time.perf_counter()
    for s in samples[:SINGLE_RUNS]:
        run_closed_loop(ctrl, Plant(s.model, s.pert), sc)
    single = SINGLE_RUNS * len(sc.r_bar) / (time.perf_counter() - t0)
    batch = BatchController(prefix, BATCH)
    plant = BatchPlant([(s.model, s.pert) for s in samples])
    t0 = time.perf_counter()
    for r in sc.r_bar:
        u, _ = batch.step(plant.measure(), np.full(BATCH, r))
        plant.step(u)
    return single, BATCH * len(sc.r_bar) / (time.perf_counter() - t0)


def campaign_seconds(workers: int, prefix: str = "k2_ampc") -> float:
    """Wall time of a campaign of ``CAMPAIGN_SAMPLES`` plants x 3 levels."""
    with tempfile.TemporaryDirectory() as tmp:
        return run_campaign([prefix], CAMPAIGN_SAMPLES, 1, Path(tmp), workers=workers,
                            progress=False).wall_s


def batch_bench_markdown() -> str:
    """The section of docs/bench.md on closed-loop throughput."""
    lines = ["## Closed-loop throughput: the batch engine", "",
             f"Steps per second on one core, on envelope plants (docs/requirements.md §7), a 1.5 s "
             f"step to 50 %: today's loop (`k2gen.sil.loop`, one cffi call and one Python "
             f"`Plant` step per sample, {SINGLE_RUNS} runs) against the batch engine "
             f"(`k2gen.native.batch` + `k2gen.actuator.batch_plant`, {BATCH} instances per C "
             "call), measured one after the other in this run.", "",
             "| controller | per-sample loop, steps/s | batch engine, steps/s | ratio |",
             "|---|---|---|---|"]
    for prefix in ("k2_ampc", "k2_cmpc"):
        single, batch = steps_per_s(prefix)
        lines.append(f"| {prefix} | {single:,.0f} | {batch:,.0f} | {batch / single:.1f} |")
    one, two = campaign_seconds(1), campaign_seconds(2)
    lines += ["", f"A campaign of {CAMPAIGN_SAMPLES:,} plants x 3 levels of k2_ampc "
              f"(`k2gen campaign`, Dask LocalCluster): **{one:.1f} s on 1 worker, {two:.1f} s "
              f"on 2** ({one / two:.2f}x).", ""]
    return "\n".join(lines)
