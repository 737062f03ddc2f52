"""docs/robustness.md's sections on §8 and §9: the hydraulics envelope and the command activity.

Every shipped controller over 10,000 plants of the hydraulics envelope (docs/requirements.md
§8 drawn with §7), every verdict in a column of its own, beside the same columns of the
standard campaign; then each controller's command activity on §9's holds.
"""

from __future__ import annotations

import bisect
from pathlib import Path

import pyarrow.parquet as pq

from k2gen.actuator.model import THREE_REGION_MODEL, HammersteinModel
from k2gen.campaign.run import run_campaign
from k2gen.campaign.runner import run_chunk
from k2gen.errors import K2GenError
from k2gen.studies.hydraulics import (
    ENVELOPE_HEAD,
    envelope_line,
    hold_lines,
    hold_samples,
    hydraulics_criterion,
)
from k2gen.studies.hydraulics_fold import (
    at_fold,
    fold_bar,
    fold_divergence_per_s,
    fold_level_pct,
    plant_hold_unstable,
    stable_from_bar,
)

#: the columns the envelope lines read of a campaign's rows
COLUMNS = ("controller", "reachable", "passed", "stable", "leak_ok", "activity_ok",
           "passed_all", "du_rms_ma")
#: and those that place a run at the three-region valve's fold, with the plant's own scales
FOLD_COLUMNS = ("base", "level_pct", "blend_width_bar", "time_constant_factor", "gain_factor",
                "dead_zone_factor")
#: and what the loop's delay and the run's key take from them
SPEED_COLUMNS = ("sample", "delay_samples", "current_lag_s")
#: the edges of the table of the fold's divergence rate times the loop's delay (-)
SPEED_EDGES = (0.5, 1.0, 2.0, 4.0)
#: every column the standard campaign's tables read, in one pass over its merged table
STANDARD_COLUMNS = COLUMNS + FOLD_COLUMNS + SPEED_COLUMNS


def rows_by_controller(results: Path, prefixes: tuple[str, ...],
                       columns: tuple[str, ...] = COLUMNS) -> dict[str, list[dict]]:
    """A campaign's merged table as rows per controller of ``prefixes`` (only ``columns``)."""
    rows = pq.read_table(results, columns=list(columns)).to_pylist()
    out: dict[str, list[dict]] = {p: [] for p in prefixes}
    for r in rows:
        if r["controller"] in out:
            out[r["controller"]].append(r)
    return out


def on_unstable_fold(row: dict) -> bool:
    """Whether a campaign row holds at the three-region fold where its plant cannot hold still.

    Parameters
    ----------
    row : dict
        A campaign row with :data:`FOLD_COLUMNS`.

    Returns
    -------
    bool
        True for a hold at the fold (:func:`k2gen.studies.hydraulics_fold.at_fold`) whose
        plant's own hold is an unstable equilibrium (:func:`plant_hold_unstable`).

    """
    return at_fold(row) and plant_hold_unstable(row["time_constant_factor"], row["gain_factor"],
                                                row["dead_zone_factor"], row["blend_width_bar"])


def unstable_fold_lines(by: dict[str, list[dict]], prefixes: tuple[str, ...]) -> list[str]:
    """Where a campaign's unstable holds are: at the fold's unstable equilibrium or elsewhere.

    Parameters
    ----------
    by : dict
        A standard campaign's rows per controller with :data:`FOLD_COLUMNS`
        (:func:`rows_by_controller`).
    prefixes : tuple of str
        Its controllers, in the table's order.

    Returns
    -------
    list of str
        The page's lines: per controller, over the reachable runs, those held at an unstable
        fold (:func:`on_unstable_fold`), those that fail the stability clause and how many of
        them are held there, and §7 + §8 over the other runs.

    """
    lines = [f"Where the unstable holds are: the three-region valve's regions fold at "
             f"{fold_bar():.1f} bar, the hold at {fold_level_pct()} %, and where a plant's "
             "regions blend too narrowly for its own gains no constant current holds that "
             "pressure (an unstable equilibrium of the plant, [hydraulics.md](hydraulics.md); "
             "judged per plant from its scales and blend at the start of its run, its drift "
             f"and hysteresis aside; {stable_from_bar():.2f} bar on the nominal model). Runs "
             "there, and §7 + §8 without them:",
             "",
             "| controller | reachable runs | at an unstable fold | not stable | of them at an "
             "unstable fold | §7 + §8 % elsewhere |",
             "|---|---|---|---|---|---|"]
    for prefix in prefixes:
        reach = [r for r in by[prefix] if r["reachable"]]
        fold = [on_unstable_fold(r) for r in reach]
        unstable = [f for r, f in zip(reach, fold, strict=True) if not r["stable"]]
        rest = [r for r, f in zip(reach, fold, strict=True) if not f]
        rate = (f"{100.0 * sum(hydraulics_criterion(r) for r in rest) / len(rest):.2f}"
                if rest else "n/a")
        lines.append(f"| {prefix} | {len(reach)} | {sum(fold)} | {len(unstable)} | "
                     f"{sum(unstable)} | {rate} |")
    return lines


def fold_speed(row: dict, model: HammersteinModel = THREE_REGION_MODEL) -> float:
    """The plant's divergence rate at the fold times the loop's delay (dimensionless).

    Parameters
    ----------
    row : dict
        A campaign row with :data:`FOLD_COLUMNS` and :data:`SPEED_COLUMNS`.
    model : HammersteinModel
        The base model the row's plant perturbs (its sample time, its own delay and lag).

    Returns
    -------
    float
        :func:`k2gen.studies.hydraulics_fold.fold_divergence_per_s` of the plant times the
        loop's delay: one sample from a measurement to its move, the transport delay and the
        current lag's whole time constant (the model's own and the plant's), s. A lag
        counted as dead time overstates it: a move starts to act through a lag at once.
        Negative for a stable hold, infinite for a sharp switch.

    """
    ts = model.limits.ts_s
    rate = fold_divergence_per_s(row["time_constant_factor"], row["gain_factor"],
                                 row["dead_zone_factor"], row["blend_width_bar"], model)
    delay_s = ((1 + model.delay_samples + row["delay_samples"]) * ts + model.lag_s
               + row["current_lag_s"])
    return rate * delay_s


def _speed_band(value: float) -> str:
    """The band of :data:`SPEED_EDGES` ``value`` falls in, as the table's first column."""
    k = bisect.bisect_right(SPEED_EDGES, value)
    if k == len(SPEED_EDGES):
        return f">= {SPEED_EDGES[-1]:g}"
    return f"{(0.0, *SPEED_EDGES)[k]:g}-{SPEED_EDGES[k]:g}"


def fold_speed_lines(by: dict[str, list[dict]], prefixes: tuple[str, ...]) -> list[str]:
    """The runs at an unstable fold by how fast it diverges against the loop's delay.

    Parameters
    ----------
    by : dict
        A standard campaign's rows per controller with :data:`STANDARD_COLUMNS`
        (:func:`rows_by_controller`), every controller on the same runs.
    prefixes : tuple of str
        The controllers, in the table's order.

    Returns
    -------
    list of str
        A paragraph and a table: per band of :func:`fold_speed`, the runs (plant and level)
        at an unstable fold, those no controller keeps stable, and each controller's
        unstable holds; then the runs no controller holds as a share of all, and from a
        rate x delay of 1 up.

    Raises
    ------
    K2GenError
        When a controller of ``prefixes`` has no row in ``by``.

    """
    for prefix in prefixes:
        if not by.get(prefix):
            raise K2GenError("prefixes", "controllers of the campaign", prefix)
    runs: dict[tuple, dict[str, dict]] = {}
    for prefix in prefixes:
        for r in by[prefix]:
            if r["reachable"]:
                runs.setdefault((r["sample"], r["level_pct"]), {})[prefix] = r
    # every count is over the runs every controller has (the same draw for each)
    runs = {k: per for k, per in runs.items() if len(per) == len(prefixes)}
    lower_edges = (0.0, *SPEED_EDGES)
    counts = {_speed_band(v): {"runs": 0, "none": 0, **dict.fromkeys(prefixes, 0)}
              for v in lower_edges}
    fast_bands = {_speed_band(v) for v in lower_edges if v >= 1.0}
    for per in runs.values():
        first = per[prefixes[0]]
        if not on_unstable_fold(first):
            continue
        cell = counts[_speed_band(fold_speed(first))]
        cell["runs"] += 1
        cell["none"] += all(not r["stable"] for r in per.values())
        for prefix, r in per.items():
            cell[prefix] += not r["stable"]
    none = sum(c["none"] for c in counts.values())
    fast = [counts[b] for b in fast_bands]
    total = len(runs) or 1
    return ["How fast the fold diverges against the loop's delay: the plant's rate of "
            "divergence at the fold (1 / its e-fold time, within the blend) times the loop's "
            "delay, counted as one sample, the transport delay and the current lag's whole "
            "time constant (which overstates a lag: a move starts to act through it at once). "
            "At 1 the pressure has moved away by a factor e within that delay: a rule of thumb "
            "for how hard the hold is, not a bound on what a controller can hold. Per band, "
            "the runs at an unstable fold, those no shipped controller keeps still, and each "
            "controller's unstable holds:",
            "",
            "| rate x delay | runs at an unstable fold | not stable with any controller | "
            + " | ".join(prefixes) + " |",
            "|---|---|---|" + "---|" * len(prefixes),
            *(f"| {b} | {c['runs']} | {c['none']} | " + " | ".join(str(c[p]) for p in prefixes)
              + " |" for b, c in counts.items()),
            "",
            f"No shipped controller keeps {none} holds still ({100.0 * none / total:.2f} % of "
            f"the {len(runs)} runs); from a rate x delay of 1 up they are "
            f"{sum(c['none'] for c in fast)} of {sum(c['runs'] for c in fast)} runs "
            f"({100.0 * sum(c['none'] for c in fast) / total:.2f} % of all)."]


def hydraulics_section(prefixes: tuple[str, ...], samples: int, seed: int,
                       standard_results: Path, work_dir: Path) -> list[str]:
    """§8's envelope beside the standard one, and §9's holds, as the page's lines."""
    result = run_campaign(list(prefixes), samples, seed, work_dir, progress=False,
                          envelope="hydraulics")
    hyd = rows_by_controller(result.results, prefixes)
    std = rows_by_controller(standard_results, prefixes, STANDARD_COLUMNS)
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
        *unstable_fold_lines(std, prefixes),
        "",
        *fold_speed_lines(std, prefixes),
        "",
        "Command activity on §9's holds: RMS of u(k) - u(k-1), mA, over the hold after "
        "settling, on each base model with sensor noise only; the worst envelope plant is "
        "the last figure of the tables' RMS column.",
        "",
        *hold_lines(holds),
        "",
    ]
