"""docs/mmpc.md's tuning section: k2_mmpc's slew bounds scheduled per region against the default.

Each schedule runs a few hundred plants, the corners and §9's holds. One that passes more runs
there with nothing lost is run again, beside the default, on the 10,000 plants of each
envelope that docs/robustness.md draws (on a Dask cluster), with the hydraulic corners, before
the page calls it a candidate for the default.
"""

from __future__ import annotations

import numpy as np

#: slew bounds (mA per sample, k2_cmpc's 100 by default) the campaign compared with the
#: default: controllers 7 (below 21 bar) and 10 (above) act at 50 % P_max, the weakest
#: level; 1-3 start every rise
SCHEDULES = {
    "default": {},
    "dw 50 at 7 and 10": {"dw_max_ma_7": 50.0, "dw_max_ma_10": 50.0},
    "dw 30 at 7 and 10": {"dw_max_ma_7": 30.0, "dw_max_ma_10": 30.0},
    "dw 50 at 4-10": {f"dw_max_ma_{k}": 50.0 for k in range(4, 11)},
    "dw 200 at 1-3": {f"dw_max_ma_{k}": 200.0 for k in range(1, 4)},
}
SCHEDULE_SAMPLES, SCHEDULE_SEED = 500, 14


def _reachable_runs(samples: list, calibration: dict[str, float]) -> list[dict]:
    """k2_mmpc's campaign rows on ``samples`` under ``calibration``, the reachable ones."""
    from k2gen.campaign.runner import run_chunk

    return [r for r in run_chunk("k2_mmpc", samples, calibration=calibration)
            if r["reachable"]]


def _schedule_rows() -> list[str]:
    """Per tuning: the make-test campaign by level, corners, hydraulics, quiet holds; verdict.

    The last line says whether a tuning beat the default: more runs passed with no corner,
    hydraulics run or hold lost.
    """
    from k2gen.actuator.envelope import sample_envelope
    from k2gen.campaign.corners import corner_samples
    from k2gen.campaign.runner import run_chunk
    from k2gen.studies import hydraulics

    samples = sample_envelope(SCHEDULE_SAMPLES, SCHEDULE_SEED)
    hyd = sample_envelope(hydraulics.SAMPLES, hydraulics.SEED, envelope="hydraulics")
    rows, scores = [], {}
    for name, cal in SCHEDULES.items():
        runs, corners, hyd_runs = (_reachable_runs(chunk, cal)
                                   for chunk in (samples, corner_samples(), hyd))
        holds = run_chunk("k2_mmpc", hydraulics.hold_samples(), calibration=cal)
        by_level = [np.mean([r["passed"] for r in runs if r["level_pct"] == lv])
                    for lv in (25, 50, 75)]
        scores[name] = (np.mean([r["passed"] for r in runs]),
                        sum(r["passed"] for r in corners),
                        np.mean([hydraulics.hydraulics_criterion(r) for r in hyd_runs]),
                        sum(bool(r["activity_ok"]) for r in holds))
        rows.append(f"| {name} | {100 * scores[name][0]:.2f} | "
                    + " / ".join(f"{100 * v:.1f}" for v in by_level)
                    + f" | {scores[name][1]} / {len(corners)} | {100 * scores[name][2]:.1f} | "
                    f"{scores[name][3]} / {len(holds)} |")
    base = scores["default"]
    better = [n for n, s in scores.items() if s[0] > base[0]
              and all(a >= b for a, b in zip(s[1:], base[1:], strict=True))]
    if not better:
        return [*rows, "", "None of them passes more runs without losing a corner, a "
                "hydraulics run or a hold, so the default keeps k2_cmpc's slew bound for all "
                "ten; the fields stay per controller for an integrator whose valve needs them. "
                "The 10,000-plant campaign is in `docs/robustness.md`."]
    return [*rows, "", f"Better than the default on this campaign, with nothing lost: "
            f"{', '.join(better)}. Run again beside the default on the "
            f"{CONFIRM_SAMPLES:,} plants of each envelope of `docs/robustness.md` (seed "
            f"{CONFIRM_SEED}) and §8's corners:", "", *confirmation_lines(better)]


#: the draw of docs/robustness.md, on which a candidate is confirmed
CONFIRM_SAMPLES, CONFIRM_SEED = 10000, 1
#: plants per Dask job of the confirmation
CONFIRM_CHUNK = 500
#: the confirmation's figures, in its table's order: (envelope, verdict of a run)
FIGURES = (("standard", "§7"), ("standard", "§7 + §8"), ("standard", "quiet"),
           ("hydraulics", "§7"), ("hydraulics", "§7 + §8"), ("hydraulics", "quiet"))


#: a confirmation run's verdicts, in the order :func:`_confirm_chunk` records them
VERDICTS = ("§7", "§7 + §8", "quiet")


def _confirm_chunk(name: str, envelope: str, start: int) -> tuple[str, str, list[tuple]]:
    """One Dask job: k2_mmpc under ``name``'s schedule on a slice of the confirmation's draw."""
    from k2gen.actuator.envelope import sample_slice
    from k2gen.campaign.runner import run_chunk

    samples = sample_slice(CONFIRM_SAMPLES, CONFIRM_SEED, start,
                           min(CONFIRM_SAMPLES, start + CONFIRM_CHUNK), envelope=envelope)
    return name, envelope, run_verdicts(run_chunk("k2_mmpc", samples,
                                                  calibration=SCHEDULES[name]))


def run_verdicts(rows: list[dict]) -> list[tuple[bool, ...]]:
    """Per reachable campaign row, its :data:`VERDICTS`."""
    from k2gen.studies.hydraulics import hydraulics_criterion

    return [(bool(r["passed"]), hydraulics_criterion(r), bool(r["activity_ok"]))
            for r in rows if r["reachable"]]


def figures_of(verdicts: dict[str, list[tuple[bool, ...]]], corners: list[tuple[bool, ...]]
               ) -> tuple[float, ...]:
    """:data:`FIGURES` in %, then §8's corners passed (§7 + §8) and reachable.

    ``verdicts`` per envelope and ``corners`` are :func:`run_verdicts` of the runs.

    Examples
    --------
    >>> figures_of({"standard": [(True, False, True), (True, True, False)],
    ...             "hydraulics": [(False, False, True)]},
    ...            [(True, True, True), (True, False, True)])
    (100.0, 50.0, 50.0, 0.0, 0.0, 100.0, 1.0, 2.0)

    """
    rates = [100.0 * float(np.mean([v[VERDICTS.index(verdict)] for v in verdicts[env]]))
             for env, verdict in FIGURES]
    both = VERDICTS.index("§7 + §8")
    return (*rates, float(sum(v[both] for v in corners)), float(len(corners)))


def confirmed_figures(names: list[str]) -> dict[str, tuple[float, ...]]:
    """Per schedule (and the default, first): :func:`figures_of` its confirmation runs.

    The draw's chunks run on a Dask LocalCluster (one worker per core), §8's corners here.
    """
    from k2gen.campaign.cluster import dask_client, run_all
    from k2gen.campaign.corners import hydraulic_corner_samples
    from k2gen.campaign.runner import run_chunk

    names = ["default", *names]
    runs: dict[str, dict[str, list[tuple]]] = {n: {} for n in names}
    jobs = [(n, env, start) for n in names for env in ("standard", "hydraulics")
            for start in range(0, CONFIRM_SAMPLES, CONFIRM_CHUNK)]
    with dask_client(None, None) as client:
        run_all(client, _confirm_chunk, jobs,
                lambda done: runs[done[0]].setdefault(done[1], []).extend(done[2]))
    out = {}
    for n in names:
        corners = run_chunk("k2_mmpc", hydraulic_corner_samples(), calibration=SCHEDULES[n])
        out[n] = figures_of(runs[n], run_verdicts(corners))
    return out


def confirmation_lines(names: list[str],
                       figures: dict[str, tuple[float, ...]] | None = None) -> list[str]:
    """The confirmation's table, and per candidate what it loses against the default.

    ``figures`` as :func:`confirmed_figures` returns them (run here when not given).
    """
    figures = confirmed_figures(names) if figures is None else figures
    heads = [f"{env} {verdict} %" for env, verdict in FIGURES] + ["§8 corners §7 + §8"]
    lines = ["| tuning | " + " | ".join(heads) + " |", "|---|" + "---|" * len(heads)]
    for n, values in figures.items():
        lines.append(f"| {n} | " + " | ".join(f"{v:.2f}" for v in values[:-2])
                     + f" | {values[-2]:.0f} / {values[-1]:.0f} |")
    lines.append("")
    base = figures["default"]
    for n in names:
        pairs = list(zip(heads, figures[n][:-1], base[:-1], strict=True))
        lost = [h for h, v, b in pairs if v < b]
        if lost:
            verdict = ("loses " + ", ".join(lost) + ", so the default keeps k2_cmpc's slew "
                       "bound for all ten (§9's activity is not traded for a few passed steps).")
        elif any(v > b for _, v, b in pairs):
            verdict = "passes more and loses nothing here: a candidate for the default."
        else:
            verdict = "the same figures as the default, which stays."
        lines.append(f"- {n}: {verdict}")
    return lines


def tuning_section() -> list[str]:
    """The default tuning against the slew bounds scheduled per region (measured here)."""
    from k2gen.studies import hydraulics

    return [
        "### The default tuning", "",
        "Every slew bound is k2_cmpc's by default, so k2_mmpc sends k2_cmpc's "
        "commands: the switch only chooses which slew bound the QP reads. The weakest level "
        "of the campaign is 50 % P_max, where controller 7 (below 21 bar) and controller 10 "
        "(above) act; controllers 1-3 start every rise (below the first region boundary). With "
        "the slew bounds scheduled "
        f"differently, on a {SCHEDULE_SAMPLES}-plant campaign "
        f"(seed {SCHEDULE_SEED}), its corners, the {hydraulics.SAMPLES} plants of "
        f"`docs/hydraulics.md` (seed {hydraulics.SEED}, docs/requirements.md §7 and §8 "
        "together) and its 12 holds (RMS of the move within §9's limit):", "",
        "| tuning | pass % | 25 / 50 / 75 % | corners | hydraulics §7 + §8 % | quiet holds |",
        "|---|---|---|---|---|---|", *_schedule_rows(),
    ]
