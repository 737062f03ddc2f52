"""The campaign's throughput against the controller's own step, measured side by side.

Wall-clock figures, so they live here and in ``make bench``, never in a test: both sides of
each ratio are measured in the same run, one after the other, on this machine. The
campaign's steps are its closed-loop samples (the time-optimal run of each plant is extra
work, not counted). The sizes are parameters (``python -m k2gen.studies.batch_bench
--samples N``) so that a smaller run can be measured and said so.
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from k2gen.campaign.run import run_campaign
from k2gen.campaign.runner import LEVELS
from k2gen.campaign.verdict import RUN_S
from k2gen.controllers import get_spec
from k2gen.sil.scenarios import step
from k2gen.studies.bench import _bench_args, build_bench

#: plants of the measured campaigns (issue: 10,000 x 3 levels)
CAMPAIGN_SAMPLES = 10_000
#: the campaign the 10^5-plant time is extrapolated to
TARGET_SAMPLES = 100_000
#: steps of the controller alone in its C loop
ALONE_STEPS = 3_000_000
#: the issue's targets, for the table
TARGETS = {"k2_ampc": 0.5, "k2_cmpc": 0.7}
SCALING_TARGET = 1.8
TARGET_MINUTES = 10.0


@dataclass(frozen=True)
class CampaignTiming:
    """One campaign: its closed-loop steps, the whole wall time and the chunks' wall time."""

    prefix: str
    samples: int
    workers: int
    steps: int
    total_s: float  #: start-up included (cluster, build check, envelope, merge)
    run_s: float  #: the chunks alone (start-up excluded)

    @property
    def startup_s(self) -> float:
        """What the campaign spent outside its chunks, s."""
        return self.total_s - self.run_s


def alone_steps_per_s(prefix: str, n_steps: int = ALONE_STEPS) -> float:
    """``<prefix>_step`` alone in a C loop with a one-line plant (``c_harness/bench_main.c``)."""
    binary = build_bench(prefix)
    t0 = time.perf_counter()
    subprocess.run([str(binary), *_bench_args("gen", n_steps)], check=True,
                   capture_output=True)
    return n_steps / (time.perf_counter() - t0)


def run_steps(prefix: str) -> int:
    """Closed-loop samples of one run (the step scenario of a campaign level)."""
    return len(step(LEVELS[0], get_spec(prefix).limits, hold_s=RUN_S).r_bar)


def time_campaign(prefix: str, samples: int, workers: int) -> CampaignTiming:
    """A campaign of ``samples`` plants x the levels on ``workers`` local workers."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = run_campaign([prefix], samples, 1, Path(tmp), workers=workers,
                              progress=False)
        total = time.perf_counter() - t0
    return CampaignTiming(prefix, samples, workers, result.runs * run_steps(prefix), total,
                          result.wall_s)


def batch_bench_markdown(samples: int = CAMPAIGN_SAMPLES, cmpc_samples: int | None = None
                         ) -> str:
    """The section of docs/bench.md on the campaign's throughput (``samples`` plants)."""
    cmpc_samples = cmpc_samples or samples
    rows, timings = [], {}
    for prefix, n in (("k2_ampc", samples), ("k2_cmpc", cmpc_samples)):
        alone = alone_steps_per_s(prefix)
        one = time_campaign(prefix, n, 1)
        timings[prefix] = one
        rate = one.steps / one.total_s
        rows.append(f"| {prefix} | {n:,} x {len(LEVELS)} | {alone:,.0f} | {rate:,.0f} "
                    f"| {one.startup_s:.1f} | **{rate / alone:.2f}** | {TARGETS[prefix]} |")
    two = time_campaign("k2_ampc", samples, 2)
    one = timings["k2_ampc"]
    scaling = (two.steps / two.run_s) / (one.steps / one.run_s)
    per_plant_s = two.run_s / samples
    target_s = two.startup_s + per_plant_s * TARGET_SAMPLES
    lines = [
        "## Campaign throughput: the closed loop in C", "",
        f"`k2gen campaign` (Dask LocalCluster, one single-threaded worker) on docs/"
        f"requirements.md §7's envelope, {len(LEVELS)} levels, {run_steps('k2_ampc')} "
        "closed-loop samples per run; a chunk is one C call (`c_harness/batch/batch_loop.c`: "
        "controller, C plant and metrics). Against the controller's step alone in a C loop "
        "with a one-line plant (`c_harness/bench_main.c`, "
        f"{ALONE_STEPS:,} steps), measured just before, on the same machine.", "",
        "| controller | campaign | step alone, steps/s | campaign, steps/s (start-up "
        "included) | start-up, s | ratio | target |", "|---|---|---|---|---|---|---|",
        *rows, "",
        f"The k2_ampc campaign on 2 workers: {two.run_s:.1f} s in its chunks against "
        f"{one.run_s:.1f} s on 1 (start-up excluded: {two.startup_s:.1f} s and "
        f"{one.startup_s:.1f} s): **{scaling:.2f}x** (target {SCALING_TARGET}x).", "",
        f"Extrapolated from that 2-worker run ({samples:,} plants, measured "
        f"{per_plant_s * 1e3:.2f} ms per plant x 3 levels, plus its start-up): "
        f"{TARGET_SAMPLES:,} plants x 3 levels of k2_ampc on 2 cores in about "
        f"**{target_s / 60:.1f} min** (target {TARGET_MINUTES:g} min).", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Print the section for a campaign of ``--samples`` plants (a smaller run than make bench)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=CAMPAIGN_SAMPLES)
    parser.add_argument("--cmpc-samples", type=int, default=None)
    args = parser.parse_args(argv)
    print(batch_bench_markdown(args.samples, args.cmpc_samples))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
