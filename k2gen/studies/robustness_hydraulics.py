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
from k2gen.studies.hydraulics import ENVELOPE_HEAD, envelope_line, hold_lines, hold_samples

#: the columns the envelope lines read of a campaign's rows
COLUMNS = ("controller", "reachable", "passed", "stable", "leak_ok", "activity_ok",
           "passed_all", "du_rms_ma")


def rows_by_controller(results: Path, prefixes: tuple[str, ...]) -> dict[str, list[dict]]:
    """A campaign's merged table as rows per controller (only :data:`COLUMNS`)."""
    rows = pq.read_table(results, columns=list(COLUMNS)).to_pylist()
    out: dict[str, list[dict]] = {p: [] for p in prefixes}
    for r in rows:
        out[r["controller"]].append(r)
    return out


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
        "Command activity on §9's holds: RMS of u(k) - u(k-1), mA, over the hold after "
        "settling, on each base model with sensor noise only; the worst envelope plant is "
        "the last figure of the tables' RMS column.",
        "",
        *hold_lines(holds),
        "",
    ]
