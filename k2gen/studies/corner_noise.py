"""Issue 26: whether a corner of §7's envelope passes or fails by the luck of its noise draw.

A corner (:func:`k2gen.campaign.corners.corner_samples`) has one fixed noise seed. This
study runs the same corner under many seeds, in each engine, and counts the passes at one
level: a corner that fails on some seeds and passes on others passes or fails by noise luck,
and the engines' pass rates (each with its own noise source) say whether an engine, rather
than the draw, makes the difference.

``python -m k2gen.studies.corner_noise [SEEDS]`` prints the counts of every shipped
controller for the marginal corner of issue 26 (three-region, delay 3, lag 5 ms, gain and
time constant x0.7, at 50 %).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from k2gen.actuator.envelope import EnvelopeSample
from k2gen.campaign.corners import corner_samples, under_seeds
from k2gen.campaign.engine import ENGINES, run_chunk
from k2gen.controllers import catalogue
from k2gen.errors import K2GenError

#: the corner that fails on its own seed with the counter-based noise (issue 26)
MARGINAL = ("three-region", 3, 5e-3, 0.7, 0.7)
MARGINAL_LEVEL_PCT = 50
SEEDS_SEED = 2026


@dataclass(frozen=True)
class CornerCount:
    """Passes of one corner at one level over ``runs`` noise seeds (the first: its own)."""

    prefix: str
    engine: str
    own_seed_passed: bool
    passed: int
    runs: int
    overshoot_max_pct: float


def corner(key: tuple = MARGINAL) -> EnvelopeSample:
    """The corner ``(base, delay, lag_s, gain, tau)`` of :func:`corner_samples`."""
    for c in corner_samples():
        p = c.pert
        if (c.base, p.delay_samples, p.current_lag_s, p.gain_factor,
                p.time_constant_factor) == key:
            return c
    raise K2GenError("corner", "a (base, delay, lag_s, gain, tau) of corner_samples()", key)


def count(prefix: str, engine: str, n_seeds: int, sample: EnvelopeSample | None = None,
          level_pct: int = MARGINAL_LEVEL_PCT) -> CornerCount:
    """The corner under its own seed and ``n_seeds - 1`` others (fixed), in ``engine``."""
    if isinstance(n_seeds, bool) or not isinstance(n_seeds, int) or n_seeds < 1:
        raise K2GenError("n_seeds", "an integer >= 1", n_seeds)
    sample = sample or corner()
    rng = np.random.default_rng(SEEDS_SEED)
    seeds = [sample.pert.seed, *(int(s) for s in rng.integers(0, 2**31 - 1, n_seeds - 1))]
    rows = sorted((r for r in run_chunk(prefix, under_seeds(sample, seeds), engine=engine)
                   if r["level_pct"] == level_pct), key=lambda r: r["sample"])
    if not rows or not all(r["reachable"] for r in rows):
        raise K2GenError("level_pct", "a level the corner's plant can reach", level_pct)
    return CornerCount(prefix, engine, bool(rows[0]["passed"]),
                       sum(bool(r["passed"]) for r in rows), len(rows),
                       max(r["overshoot_pct"] for r in rows))


def main(n_seeds: int = 200) -> None:
    """Print the marginal corner's counts for every shipped controller and engine."""
    for prefix in catalogue.shipped_names():
        for engine in sorted(ENGINES):
            c = count(prefix, engine, n_seeds)
            print(f"{prefix} {engine}: own seed {'passes' if c.own_seed_passed else 'fails'}, "
                  f"{c.passed} / {c.runs} seeds pass, overshoot up to "
                  f"{c.overshoot_max_pct:.1f} %", flush=True)


def _seeds_argument(argv: list[str]) -> int:
    """SEEDS from the command line (200 when absent); one line and exit 2 when it is bad."""
    if len(argv) < 2:
        return 200
    try:
        n = int(argv[1])
    except ValueError:
        n = 0
    if n < 1:
        print(f"corner_noise: SEEDS must be an integer >= 1, got {argv[1]!r}", file=sys.stderr)
        raise SystemExit(2)
    return n


if __name__ == "__main__":
    main(_seeds_argument(sys.argv))
