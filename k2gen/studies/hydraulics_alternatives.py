"""The quieter and slower tunings tried against §7, §8 and §9 together (docs/hydraulics.md).

Each candidate is a calibration of one architecture's representative (k2_ampc, k2_cmpc,
k2_alqr; k2_ampc_ug and k2_ampc_kf, for which k2_ampc's tuning fails corners; k2_ampc_ff,
which shares k2_ampc's, for the valve bank's default they both take), measured
on the same sets: the 32 corners of §7 (the gate every shipped default must pass,
``tests/campaign/test_robustness.py``), a fixed-seed draw of the standard and the
hydraulics envelopes, §8's corners and §9's holds. The table says what each buys and
what it costs; a default changes only by the rule the page states (:func:`alternatives_lines`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from k2gen.actuator.envelope import sample_envelope
from k2gen.campaign.corners import corner_samples, hydraulic_corner_samples, under_seeds
from k2gen.campaign.runner import run_chunk
from k2gen.controllers import qp_stage
from k2gen.controllers.ampc import LAW_BEFORE, QUIET_LAW, law_calibration
from k2gen.controllers.front_end_fields import BANK_NOMINAL_OTHERS, OTHERS_NOMINAL

#: plants per envelope draw, and its seed (the hydraulics page's)
SAMPLES, SEED = 100, 27
#: noise seeds per §7 corner for the margin column, at 50 % (where the corners are closest)
MARGIN_SEEDS, MARGIN_SEED, MARGIN_LEVEL = 20, 5, 0.5
#: the margin a default may lose for a win on the hydraulics: 10 of its 640 runs (1.6 %)
MARGIN_SLACK = 10

#: per representative: the candidates, each a calibration override ({} is the default)
CANDIDATES: dict[str, tuple[Mapping[str, float], ...]] = {
    "k2_ampc": ({}, law_calibration(LAW_BEFORE),
                {"move_weight": 3e-7}, {"ref_pole": 0.7, "ref_pole_gain_ref": 0.0},
                {"move_weight": 3e-6}, {"ref_pole_gain_ref": 2.5e-3},
                {"bank_nominal_others": 0.0}, {"bank_nominal_others": BANK_NOMINAL_OTHERS},
                {"ref_pole": 0.9}, {"meas_gain": 0.5},
                {"ref_pole": 0.9, "meas_gain": 0.5}, {"gamma": 1e-6}),
    "k2_ampc_ff": ({}, {"bank_nominal_others": BANK_NOMINAL_OTHERS}),
    "k2_ampc_ug": ({}, law_calibration(QUIET_LAW), dict(OTHERS_NOMINAL)),
    "k2_ampc_kf": ({}, law_calibration(QUIET_LAW), {"ref_pole": 0.75, "ref_pole_gain_ref": 2e-3},
                   {"ref_pole_gain_ref": 1.5e-3}, {"move_weight": 1e-6},
                   dict(OTHERS_NOMINAL)),
    "k2_cmpc": ({}, dict(qp_stage.LAW_BEFORE), {"overshoot_frac": 0.03},
                {"ref_rate_max_per_s": 60.0}, {"ref_rate_max_per_s": 100.0},
                {"fold_band_bar": 0.0}, {"fold_band_bar": 1.5},
                {"bank_nominal_others": 0.0}, dict(OTHERS_NOMINAL),
                {"r_dw_gain_ref": 0.0}, {"r_dw_gain_ref": 0.0, "r_dw": 1e5},
                {"meas_gain": 0.5}, {"gamma": 0.01}, {"gamma": 1e-6},
                {"gamma": 1e-6, "ref_pole": 0.95}),
    "k2_alqr": ({}, {"q_gain_ref": 0.0}, {"q_gain_ref": 3e-3},
                {"q_gain_ref": 3e-3, "q_x": 0.1, "q_i": 1.0, "bias_gain": 0.01,
                 "meas_gain": 0.5},
                {"bank_nominal_others": 0.0}, {"bank_nominal_others": BANK_NOMINAL_OTHERS},
                {"q_x": 0.1}, {"q_x": 0.03}, {"meas_gain": 0.5}),
}

HEAD = ["| controller | calibration | §7 corners failed | §7 corners over noise seeds "
        "| §7 % | stable % | quiet % "
        "| §9 holds quiet | hydraulics §7 + §8 % | §8 corners §7 + §8 | rise / time-optimal "
        "(median) |",
        "|---|---|---|---|---|---|---|---|---|---|---|"]


def _label(cal: Mapping[str, float]) -> str:
    return ", ".join(f"{k} = {v:g}" for k, v in cal.items()) or "default"


def _reachable(rows: list[dict]) -> list[dict]:
    return [r for r in rows if r["reachable"]]


def _pct(rows: list[dict], key) -> str:
    return f"{100.0 * float(np.mean([bool(key(r)) for r in rows])):.1f}" if rows else "n/a"


def hydraulics_criterion(r: dict) -> bool:
    """Sections 7 and 10 together: the step, the hold's stability, the leak's recovery.

    Every hydraulics page's §7 + §8 column counts a campaign row by this; it lives here,
    beside the tunings, because :mod:`k2gen.studies.hydraulics` imports this module.
    """
    return bool(r["passed"] and r["stable"] and r["leak_ok"])


def _corner(r: dict) -> str:
    return (f"{r['base']} delay {r['delay_samples']} lag {r['current_lag_s'] * 1e3:g} ms "
            f"gain x{r['gain_factor']:g} tau x{r['time_constant_factor']:g} at {r['level_pct']} %")


def corner_margin(prefix: str, cal: Mapping[str, float]) -> tuple[int, int]:
    """Passes of the 32 §7 corners at 50 %, each under :data:`MARGIN_SEEDS` noise seeds.

    A corner has one noise seed; under others the same plant may fail (the closest
    corners pass or fail by the draw): this counts how often, as a margin.
    """
    rng = np.random.default_rng(MARGIN_SEED)
    seeds = [int(s) for s in rng.integers(0, 2**31 - 1, MARGIN_SEEDS)]
    samples = [s for i, c in enumerate(corner_samples())
               for s in under_seeds(c, seeds, len(seeds) * i)]
    rows = _reachable(run_chunk(prefix, samples, levels=(MARGIN_LEVEL,), calibration=cal))
    return sum(bool(r["passed"]) for r in rows), len(rows)


def candidate_line(prefix: str, cal: Mapping[str, float], holds: list) -> tuple[str, list[str]]:
    """One table line, every set measured with ``prefix`` at ``cal``; the §7 corners it fails."""
    corners = _reachable(run_chunk(prefix, corner_samples(), calibration=cal))
    std = _reachable(run_chunk(prefix, sample_envelope(SAMPLES, SEED), calibration=cal))
    hyd = _reachable(run_chunk(prefix, sample_envelope(SAMPLES, SEED, envelope="hydraulics"),
                               calibration=cal))
    hyd_corners = _reachable(run_chunk(prefix, hydraulic_corner_samples(), calibration=cal))
    hold_rows = run_chunk(prefix, holds, calibration=cal)
    ratios = [r["rise_ms"] / r["optimal_rise_ms"] for r in std
              if math.isfinite(r["rise_ms"]) and r["optimal_rise_ms"] > 0]
    failed = [_corner(r) for r in corners if not r["passed"]]
    passed, runs = corner_margin(prefix, cal)
    line = (f"| {prefix} | {_label(cal)} | {len(failed)}/{len(corners)} | {passed}/{runs} "
            f"| {_pct(std, lambda r: r['passed'])} | {_pct(std, lambda r: r['stable'])} "
            f"| {_pct(std, lambda r: r['activity_ok'])} "
            f"| {sum(bool(r['activity_ok']) for r in hold_rows)}/{len(hold_rows)} "
            f"| {_pct(hyd, hydraulics_criterion)} "
            f"| {sum(hydraulics_criterion(r) for r in hyd_corners)}/{len(hyd_corners)} "
            f"| {float(np.median(ratios)):.2f} |")
    return line, failed


def alternatives_lines(holds: list) -> list[str]:
    """The section of docs/hydraulics.md: every candidate of :data:`CANDIDATES`."""
    lines, failing = [], {}
    for prefix, cands in CANDIDATES.items():
        for cal in cands:
            line, failed = candidate_line(prefix, cal, holds)
            lines.append(line)
            for corner in failed:
                failing.setdefault(corner, []).append(f"{prefix} ({_label(cal)})")
    return [
        "## Quieter and slower tunings tried",
        "",
        f"Each line is one calibration of an architecture's representative (k2_ampc_ug and "
        "k2_ampc_kf: the siblings that keep the tuning of before; k2_ampc_ff: the sibling "
        "that takes k2_ampc's, for the bank's default), on the 32 corners "
        f"of §7 (every shipped default must pass all of them), {SAMPLES} plants of each "
        f"envelope (seed {SEED}), §8's corners and §9's 12 holds. `meas_gain` is the front "
        "end's pressure estimate (1: the measurement; 0.5: half of each one-step error taken "
        "in, k2gen/symbolic/valve_bank.py), `ref_pole` the reference trajectory's pole, "
        "`r_dw` k2_cmpc's move weight, `q_x` k2_alqr's pressure weight, `gamma` the "
        "estimator's speed, `bank_nominal_others` the share of the estimator's correction "
        "the valve bank leaves out when it judges the base model not in use (0: judged with "
        "the whole correction), `r_dw_gain_ref` the "
        "valve gain below which k2_cmpc's move weight grows (docs/tuning.md §3), "
        "`ref_pole_gain_ref` and `q_gain_ref` the same for k2_ampc's trajectory and "
        "k2_alqr's weights, `ref_rate_max_per_s` how much faster than the valve alone "
        "k2_cmpc's trajectory may close an error (1e4: no bound, the law before), "
        "`fold_band_bar` how near a boundary where the valve model folds it keeps "
        "`ref_pole` (0: nowhere), `overshoot_frac` its pressure ceiling. *quiet %* "
        "is §9 on the standard envelope's runs. *§7 corners over noise seeds* runs every "
        f"corner at {MARGIN_LEVEL:.0%} under {MARGIN_SEEDS} other noise seeds: "
        "the fixed-seed corners pass or fail, for some plants, by the luck of the draw, and "
        "this column is the margin behind the first. A default changes only for a "
        "candidate that fails none of §7's corners, does not lower that margin by more "
        f"than {MARGIN_SLACK} runs, passes no fewer of the standard envelope's runs (§7 %) "
        "and of §8's corners, and passes more of the hydraulics envelope (§7 + §8 %).",
        "",
        *HEAD,
        *lines,
        "",
        "The §7 corners the candidates fail, and which fail them:",
        "",
        *(f"- {corner}: {', '.join(who)}" for corner, who in sorted(failing.items())),
        *([] if failing else ["- none"]),
        "",
    ]
