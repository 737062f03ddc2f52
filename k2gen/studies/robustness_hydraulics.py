"""docs/robustness.md's sections on §8 and §9: the hydraulics envelope and the command activity.

Every shipped controller over 10,000 plants of the hydraulics envelope (docs/requirements.md
§8 drawn with §7), every verdict in a column of its own, beside the same columns of the
standard campaign; then each controller's command activity on §9's holds.
"""

from __future__ import annotations

from pathlib import Path

import pyarrow.parquet as pq

from k2gen.campaign.run import run_campaign
from k2gen.campaign.runner import run_chunk
from k2gen.studies.hydraulics import (
    ENVELOPE_HEAD,
    envelope_line,
    hold_lines,
    hold_samples,
    hydraulics_criterion,
)
from k2gen.studies.hydraulics_fold import fold_bar, stable_from_bar

#: the columns the envelope lines read of a campaign's rows
COLUMNS = ("controller", "reachable", "passed", "stable", "leak_ok", "activity_ok",
           "passed_all", "du_rms_ma")
#: and those that place a run at the three-region valve's fold
FOLD_COLUMNS = ("base", "level_pct", "blend_width_bar")
#: the level whose hold sits on the three-region valve's fold (50 % of 42 bar: 21 bar)
FOLD_LEVEL_PCT = 50


def rows_by_controller(results: Path, prefixes: tuple[str, ...],
                       columns: tuple[str, ...] = COLUMNS) -> dict[str, list[dict]]:
    """A campaign's merged table as rows per controller (only ``columns``)."""
    rows = pq.read_table(results, columns=list(columns)).to_pylist()
    out: dict[str, list[dict]] = {p: [] for p in prefixes}
    for r in rows:
        out[r["controller"]].append(r)
    return out


def on_unstable_fold(row: dict, stable_from: float) -> bool:
    """Whether ``row`` holds at the three-region fold with a blend too narrow to hold still.

    Below ``stable_from`` (:func:`k2gen.studies.hydraulics_fold.stable_from_bar`, on the
    nominal model) a constant current cannot hold the fold's pressure: the hold is an
    unstable equilibrium of the plant itself.
    """
    return (row["base"] == "three-region" and row["level_pct"] == FOLD_LEVEL_PCT
            and row["blend_width_bar"] < stable_from)


def unstable_fold_lines(results: Path, prefixes: tuple[str, ...]) -> list[str]:
    """Where a campaign's unstable holds are: at the fold's unstable equilibrium or elsewhere.

    Per controller, over the reachable runs: the runs that fail the stability clause, how
    many of them hold at the fold with a blend below :func:`stable_from_bar`, and §7 + §8
    over the runs that do not.
    """
    stable_from = stable_from_bar()
    by = rows_by_controller(results, prefixes, COLUMNS + FOLD_COLUMNS)
    lines = [f"Where the unstable holds are: the three-region valve's regions fold at "
             f"{fold_bar():.1f} bar, the hold at {FOLD_LEVEL_PCT} %, and below a blend width "
             f"of {stable_from:.2f} bar no constant current holds that pressure (an unstable "
             "equilibrium of the plant, [hydraulics.md](hydraulics.md)). Runs there, and "
             "§7 + §8 without them:",
             "",
             "| controller | reachable runs | at the unstable fold | not stable | of them at the "
             "unstable fold | §7 + §8 % elsewhere |",
             "|---|---|---|---|---|---|"]
    for prefix in prefixes:
        reach = [r for r in by[prefix] if r["reachable"]]
        fold = [on_unstable_fold(r, stable_from) for r in reach]
        unstable = [f for r, f in zip(reach, fold, strict=True) if not r["stable"]]
        rest = [r for r, f in zip(reach, fold, strict=True) if not f]
        rate = 100.0 * sum(hydraulics_criterion(r) for r in rest) / len(rest) if rest else 0.0
        lines.append(f"| {prefix} | {len(reach)} | {sum(fold)} | {len(unstable)} | "
                     f"{sum(unstable)} | {rate:.2f} |")
    return lines


def hydraulics_section(prefixes: tuple[str, ...], samples: int, seed: int,
                       standard_results: Path, work_dir: Path) -> list[str]:
    """§8's envelope beside the standard one, and §9's holds, as the page's lines."""
    result = run_campaign(list(prefixes), samples, seed, work_dir, progress=False,
                          envelope="hydraulics")
    hyd = rows_by_controller(result.results, prefixes)
    std = rows_by_controller(standard_results, prefixes)
    holds = {p: run_chunk(p, hold_samples()) for p in prefixes}
    return [
        "## The clutch's own hydraulics (§8) and the command activity (§9)",
        "",
        f"`python -m k2gen campaign --envelope hydraulics --samples {samples} --seed {seed}`: "
        "every effect of docs/requirements.md §8 (fill, dump, flow limit, line, sensor "
        "filter, leak change) in every plant, on top of a draw of §7. Columns as in "
        "[hydraulics.md](hydraulics.md): *§7* the step criterion, *stable* no limit cycle in "
        "the hold, *leak ok* back in the band within 120 ms of the leak change, *quiet* "
        "§9's RMS of u(k) - u(k-1), *§7 + §8* the first three together, *all* every one.",
        "",
        *ENVELOPE_HEAD,
        *(envelope_line(p, hyd[p]) for p in prefixes),
        "",
        "The standard campaign above, in the same columns:",
        "",
        *ENVELOPE_HEAD,
        *(envelope_line(p, std[p]) for p in prefixes),
        "",
        *unstable_fold_lines(standard_results, prefixes),
        "",
        "Command activity on §9's holds: RMS of u(k) - u(k-1), mA, over the hold after "
        "settling, on each base model with sensor noise only; the worst envelope plant is "
        "the last figure of the tables' RMS column.",
        "",
        *hold_lines(holds),
        "",
    ]
