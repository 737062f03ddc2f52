"""The campaign's throughput (issue 26): against the controller's step alone, on 1 and 2 workers.

Wall-clock figures, so they live here and in ``make bench``, never in a test. The machine
may be shared, so every ratio is of two figures measured in this run, one right after the
other: a campaign's steps per second against the same controller's step alone in a C loop
(``c_harness/bench_main.c``: a one-line plant, no harness), and 2 workers against 1 on the
same campaign.
"""

from __future__ import annotations

import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from k2gen.campaign import engine
from k2gen.campaign.run import CHUNK_SAMPLES, run_campaign
from k2gen.campaign.verdict import RUN_S
from k2gen.controllers import get_spec
from k2gen.studies.bench import _bench_args, build_bench

CAMPAIGN_SAMPLES = 10_000
#: the longer 2-worker campaign that the 10^5-plant time is extrapolated from
LONG_SAMPLES = 40_000
TARGET_SAMPLES = 100_000
#: the untimed campaign per controller before the timed ones (the parent's first imports)
WARM_UP_SAMPLES = 16
LEVELS = len(engine.LEVELS)
ENGINE = "c"
#: targets of issue 26: campaign steps/s over the step's alone, 2 workers over 1, minutes
TARGET_RATIO = {"k2_ampc": 0.5, "k2_cmpc": 0.7}
TARGET_SCALING = 1.8
TARGET_MINUTES = 10.0
#: steps of the step-alone loop, about half a second each
ALONE_STEPS = {"k2_ampc": 3_000_000, "k2_cmpc": 400_000}


@dataclass(frozen=True)
class CampaignRun:
    """One campaign: its steps, whole time (start-up included), chunk time, worker memory."""

    prefix: str
    samples: int
    workers: int
    steps: int
    total_s: float
    wall_s: float
    peak_rss_mb: float

    @property
    def startup_s(self) -> float:
        """Everything but the chunks: the cluster, the workers' start-up, the merge."""
        return self.total_s - self.wall_s


def step_alone(prefix: str, repeats: int = 3) -> float:
    """Steps/s of ``<prefix>_step`` alone in a C loop (the best of ``repeats`` runs)."""
    binary, n = build_bench(prefix), ALONE_STEPS[prefix]
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([str(binary), *_bench_args("gen", n)], check=True, capture_output=True)
        best = min(best, time.perf_counter() - t0)
    return n / best


def campaign(prefix: str, samples: int, workers: int) -> CampaignRun:
    """A campaign of ``samples`` plants x 3 levels of ``prefix`` on ``workers`` local workers."""
    with tempfile.TemporaryDirectory() as tmp:
        r = run_campaign([prefix], samples, 1, Path(tmp), workers=workers, progress=False,
                         engine=ENGINE)
    steps = samples * LEVELS * int(round(RUN_S / get_spec(prefix).limits.ts_s))
    return CampaignRun(prefix, samples, workers, steps, r.total_s, r.wall_s,
                       max(r.worker_peak_rss_mb.values()))


def _met(ok: bool) -> str:
    return "met" if ok else "MISSED"


def batch_bench_markdown() -> str:
    """The section of docs/bench.md on the campaign's throughput and memory."""
    lines = ["## The campaign's throughput", "",
             f"`k2gen campaign` with the C chunk engine (`--engine {ENGINE}`: controller, C "
             f"plant and metrics in one C call per chunk of {CHUNK_SAMPLES} plants), on a Dask "
             "LocalCluster, "
             f"§7's envelope, {LEVELS} levels, {RUN_S:g} s runs at "
             f"{get_spec('k2_ampc').limits.ts_s * 1e3:g} ms. Its steps/s (closed-loop "
             "steps over the whole campaign call: the cluster's start, the workers' start-up, "
             "every chunk, the merge of the Parquet chunks) against the controller's step alone "
             "(`bench_main.c`, the best of three runs, measured right before the campaign). "
             f"A campaign of {WARM_UP_SAMPLES} plants of each controller runs first, timed by "
             "none: the parent process's first imports of Dask and the engine would otherwise "
             "fall on whichever campaign comes first. The "
             "machine is shared, so only the ratios of this run mean something; the steps/s "
             "themselves move with the load.", "",
             "| controller | step alone, steps/s | campaign of 10,000 plants, 1 worker | "
             "steps/s | ratio | target |", "|---|---|---|---|---|---|"]
    runs = {}
    for prefix in TARGET_RATIO:
        campaign(prefix, WARM_UP_SAMPLES, 1)
    for prefix in TARGET_RATIO:
        alone = step_alone(prefix)
        run = runs[prefix] = campaign(prefix, CAMPAIGN_SAMPLES, 1)
        rate = run.steps / run.total_s
        lines.append(f"| {prefix} | {alone:,.0f} | {run.total_s:.1f} s (start-up "
                     f"{run.startup_s:.1f} s) | {rate:,.0f} | {rate / alone:.2f} | >= "
                     f"{TARGET_RATIO[prefix]} ({_met(rate / alone >= TARGET_RATIO[prefix])}) |")
    one = runs["k2_ampc"]
    two = campaign("k2_ampc", CAMPAIGN_SAMPLES, 2)
    scaling = one.wall_s / two.wall_s
    long = campaign("k2_ampc", LONG_SAMPLES, 2)
    long_rate = long.steps / long.wall_s
    target_s = long.startup_s + long.steps * (TARGET_SAMPLES / LONG_SAMPLES) / long_rate
    lines += ["", "| k2_ampc, 10,000 plants | chunks (start-up excluded) | start-up |",
              "|---|---|---|",
              f"| 1 worker | {one.wall_s:.1f} s | {one.startup_s:.1f} s |",
              f"| 2 workers | {two.wall_s:.1f} s | {two.startup_s:.1f} s |", "",
              f"2 workers over 1: **{scaling:.2f}x** (target >= {TARGET_SCALING}: "
              f"{_met(scaling >= TARGET_SCALING)}).", "",
              f"A {TARGET_SAMPLES:,}-plant campaign of k2_ampc on 2 workers, extrapolated from "
              f"the measured rate of a {LONG_SAMPLES:,}-plant one ({long.wall_s:.1f} s of chunks, "
              f"{long_rate:,.0f} steps/s, start-up {long.startup_s:.1f} s): **"
              f"{target_s / 60:.1f} min** (target <= {TARGET_MINUTES:g} min: "
              f"{_met(target_s / 60 <= TARGET_MINUTES)}).", "",
              "Memory: each worker draws only its chunk's plants "
              "(`k2gen.actuator.envelope.sample_slice`) and writes each chunk to its own Parquet "
              "file, so its peak resident memory does not grow with the campaign:", "",
              "| k2_ampc campaign | workers | peak RSS per worker |", "|---|---|---|",
              f"| {CAMPAIGN_SAMPLES:,} plants | 2 | {two.peak_rss_mb:.0f} MB |",
              f"| {LONG_SAMPLES:,} plants | 2 | {long.peak_rss_mb:.0f} MB |", ""]
    return "\n".join(lines)
