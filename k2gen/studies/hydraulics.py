"""``python -m k2gen hydraulics``: docs/hydraulics.md, the controllers on the clutch's hydraulics.

The shipped controllers on the plants of docs/requirements.md §8, and their command activity
(§9). What the controller work of issue 27 must fix, measured: per shipped
controller, the pass rates of a sample of the hydraulics envelope (§8 with §7) and of
the standard envelope, each criterion in a column of its own; §8's
corners by effect; and the RMS of u(k) - u(k-1) on holds at sigma 0.02 and 0.05 bar on
both base models.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from k2gen.actuator.envelope import BASE_MODELS, EnvelopeSample, sample_envelope
from k2gen.actuator.model import MODELS
from k2gen.actuator.plant import Perturbations
from k2gen.campaign.corners import HYDRAULIC_CORNERS, corner_name, hydraulic_corner_samples
from k2gen.campaign.runner import LEVELS, run_chunk
from k2gen.controllers import catalogue
from k2gen.sil.metrics import du_limit_ma
from k2gen.studies import hydraulics_alternatives
from k2gen.studies.hydraulics_alternatives import alternatives_lines, hydraulics_criterion
from k2gen.studies.hydraulics_effects import (
    SENSOR_VARIANTS,
    effect_lines,
    effect_summary,
    measure_effects,
    measure_sensor,
    sensor_summary,
)
from k2gen.studies.hydraulics_fold import (
    fold_lines,
    fold_sentences,
    hold_pole_lines,
    stable_from_bar,
)

SAMPLES, SEED = 300, 27
#: the sensor noise of the holds: §9's two points
HOLD_SIGMAS_BAR = (0.02, 0.05)
#: the verdict columns of a campaign row, in the page's order
VERDICTS = ("passed", "stable", "leak_ok", "activity_ok")


def _pct(n: int, d: int) -> str:
    return f"{100.0 * n / d:.1f}" if d else "n/a"


def envelope_line(prefix: str, rows: list[dict]) -> str:
    """One table line: each criterion's pass rate over the reachable runs, and RMS du."""
    reach = [r for r in rows if r["reachable"]]
    n = len(reach)
    counts = [sum(bool(r[v]) for r in reach) for v in VERDICTS]
    du = np.array([r["du_rms_ma"] for r in reach])
    crit = sum(hydraulics_criterion(r) for r in reach)
    return (f"| {prefix} | {n} | " + " | ".join(_pct(c, n) for c in counts)
            + f" | {_pct(crit, n)} | {_pct(sum(bool(r['passed_all']) for r in reach), n)} "
            f"| {np.nanmedian(du):.1f} / {np.nanpercentile(du, 95):.0f} / {np.nanmax(du):.0f} |")


ENVELOPE_HEAD = ["| controller | reachable runs | §7 % | stable % | leak ok % | quiet % "
                 "| §7 + §8 % | all % | RMS du median / 95th pct / worst mA |",
                 "|---|---|---|---|---|---|---|---|---|"]


def corner_lines(rows_by_prefix: dict[str, list[dict]]) -> list[str]:
    """Per controller and effect: corners meeting §7 + §8 (reachable), and quiet."""
    names = [name for name, _ in HYDRAULIC_CORNERS]
    lines = ["| controller | " + " | ".join(names) + " | all corners |",
             "|---|" + "---|" * (len(names) + 1)]
    for prefix, rows in rows_by_prefix.items():
        by = defaultdict(list)
        for r in rows:
            if r["reachable"]:
                by[r["effect"]].append(r)
        cells = [f"{sum(hydraulics_criterion(r) for r in by[n])}/{len(by[n])}" for n in names]
        every = [r for n in names for r in by[n]]
        lines.append(f"| {prefix} | " + " | ".join(cells)
                     + f" | {sum(hydraulics_criterion(r) for r in every)}/{len(every)} |")
    return lines


def hold_samples() -> list[EnvelopeSample]:
    """Each base model at each hold noise, nothing else perturbed (fixed noise seeds)."""
    out = []
    for i, (base, sigma) in enumerate((b, s) for b in BASE_MODELS for s in HOLD_SIGMAS_BAR):
        out.append(EnvelopeSample(i, base, Perturbations(noise_sigma_bar=sigma, seed=2700 + i),
                                  MODELS[base]))
    return out


def hold_lines(rows_by_prefix: dict[str, list[dict]]) -> list[str]:
    """RMS du on the holds per base, noise and level, against §9's limit."""
    keys = [(b, s, lv) for b in BASE_MODELS for s in HOLD_SIGMAS_BAR
            for lv in (int(round(x * 100)) for x in LEVELS)]
    head = " | ".join(f"{b} {s:g} bar {lv} %" for b, s, lv in keys)
    lines = [f"| controller | {head} | within limit |", "|---|" + "---|" * (len(keys) + 1)]
    for prefix, rows in rows_by_prefix.items():
        by = {(r["base"], r["noise_sigma_bar"], r["level_pct"]): r for r in rows}
        cells = [f"{by[k]['du_rms_ma']:.1f}" for k in keys]
        ok = sum(bool(by[k]["activity_ok"]) for k in keys)
        lines.append(f"| {prefix} | " + " | ".join(cells) + f" | {ok}/{len(keys)} |")
    limits = " | ".join(f"{du_limit_ma(s):g}" for _, s, _ in keys)
    lines.append(f"| *limit* | {limits} | |")
    return lines


def measure(prefixes: tuple[str, ...] = catalogue.shipped_names(), samples: int = SAMPLES,
            seed: int = SEED) -> dict[str, dict[str, list[dict]]]:
    """Every run of the page: per set (hydraulics, standard, corners, holds), per controller."""
    hyd = sample_envelope(samples, seed, envelope="hydraulics")
    std = sample_envelope(samples, seed)
    corners = hydraulic_corner_samples()
    effect = {c.index: corner_name(c) for c in corners}
    holds = hold_samples()
    out: dict[str, dict[str, list[dict]]] = defaultdict(dict)
    for prefix in prefixes:
        out["hydraulics"][prefix] = run_chunk(prefix, hyd)
        out["standard"][prefix] = run_chunk(prefix, std)
        out["corners"][prefix] = [{**r, "effect": effect[r["sample"]]}
                                  for r in run_chunk(prefix, corners)]
        out["holds"][prefix] = run_chunk(prefix, holds)
    return out


def hydraulics_markdown() -> str:
    """The page: what the shipped controllers do on §8's plants and holds."""
    runs = measure()
    effect_n, effect_seed = hydraulics_alternatives.SAMPLES, hydraulics_alternatives.SEED
    effect_samples = sample_envelope(effect_n, effect_seed, envelope="hydraulics")
    effects = measure_effects(tuple(runs["hydraulics"]), effect_samples)
    sensor = measure_sensor(tuple(runs["hydraulics"]), effect_samples, effects)
    lines = [
        "# The clutch's own hydraulics and the command activity: where the controllers are",
        "",
        "Written by `python -m k2gen hydraulics` (k2gen/studies/hydraulics.py); every "
        "figure below is measured by it, in the batch engine, with each controller's default "
        "calibration. The plants (the hydraulics of docs/requirements.md §8) and the "
        "criteria (its §7, §8 and §9) are described, with the choices they needed, in "
        "[requirements-hydraulics-choices.md](requirements-hydraulics-choices.md).",
        "",
        "Columns: *§7* is the step criterion (overshoot, steady error, rise and "
        "settling against the plant's own time-optimal figures, its hydraulics included); "
        "*stable* the hold's true peak-to-peak within 6 sigma + one quantization step + "
        "0.2 bar (no limit cycle); *leak ok* back in the 5 % band within 120 ms of a leak "
        "change; *quiet* the hold's RMS of u(k) - u(k-1) within 5 mA (sigma <= 0.02 bar) .. "
        "10 mA (0.05 bar); *§7 + §8* the first three together; *all* every one. Rates are over "
        "the reachable runs.",
        "",
        f"## The hydraulics envelope ({SAMPLES} plants x 3 levels, seed {SEED})",
        "",
        "Every sample has every effect of §8 (fill 5..40 mA*s, dump ratio 0.4..1, "
        "flow limit 300 bar/s..unlimited, line 30..100 Hz with damping 0.3..0.7, sensor "
        "filter 0..5 ms, a leak change of 0..20 % between 0.4 and 1.0 s) on top of a draw "
        "of §7's envelope.",
        "",
        *ENVELOPE_HEAD,
        *(envelope_line(p, rows) for p, rows in runs["hydraulics"].items()),
        "",
        f"## The standard envelope, the same {SAMPLES} plants' seed (§7 alone)",
        "",
        "The §7 column is what [robustness.md](robustness.md) measures on 10,000 "
        "plants; the others are new. A campaign's `passed` column is §7's alone; "
        "`stable`, `leak_ok` and `activity_ok` are columns of their own and `passed_all` "
        "all of them: counted in one verdict, the rates would drop to the *all* column.",
        "",
        *ENVELOPE_HEAD,
        *(envelope_line(p, rows) for p, rows in runs["standard"].items()),
        "",
        "## Where holds cycle on the standard envelope: the fold at 21 bar",
        "",
        "The model's regions are scheduled on the pressure, and at a boundary the two "
        "regions' static maps need different currents to hold it: "
        + "; ".join(fold_sentences()) + ". Where the upper region needs less, a current "
        "in between moves the pressure away from the boundary on either side: no current "
        "holds it when the plant's regions switch sharply, and the hold becomes a "
        "relaxation cycle: only a fast loop keeps it small, and a fast loop passes the "
        "sensor's noise on to the valve (§9). Unstable holds of the standard runs above, "
        "by base and level, and at 50 % of the three-region base by the plant's blend "
        "width:",
        "",
        *fold_lines(runs["standard"]),
        "",
        "Why the plant's blend width decides it: with the current that holds the "
        "boundary, a plant whose regions blend over a narrow width leaves it, while within "
        "the blend by a factor e in the time of the table below, and a loop holds it only "
        "by correcting faster than that (`k2gen.studies.hydraulics_fold.hold_pole`, from "
        "the plant's own blend). Below 0.5 bar that is under about 20 ms, down to a few "
        "samples, as short as §7's delays and lags: there most of the holds above cycle. "
        f"From a blend of {stable_from_bar():.2f} bar up the plant alone, at that "
        "current, stays at the boundary:",
        "",
        *hold_pole_lines(),
        "",
        "## §8's corners (§7 + §8, reachable runs)",
        "",
        "One effect at a time at an end of its range, on both base models, delay 0 and 3 "
        "samples, lag 0 and 5 ms, 0.05 bar of noise, three levels: 24 runs per effect "
        "(`k2gen.campaign.corners.hydraulic_corner_samples`).",
        "",
        *corner_lines(runs["corners"]),
        "",
        "## What each effect costs",
        "",
        f"The first {effect_n} plants of the hydraulics envelope (seed {effect_seed}, the draw "
        "of the tunings below) again, with effects turned off "
        "(`k2gen.studies.hydraulics_effects`): *without* one effect, *only* one (every other "
        "off), *none* (the plant's §7 perturbations alone). Each cell is §7 + §8 % of the "
        "reachable runs, single / three-region base, default calibrations. "
        + effect_summary(effects) + " Turning the leak off also drops the 150 ms the "
        "criterion leaves out after it, so a hold that cycles only there fails *without "
        "leak* and passes with it: that column can be below *every effect*.",
        "",
        *effect_lines(effects),
        "",
        "## Where the pressure is measured",
        "",
        "§8's chain measures the clutch's pressure: after the line, through the sensor "
        "filter. The loop then closes through the line's resonance and the filter's lag, "
        "neither of which any controller's model carries. The same draw again, with the "
        "sensor elsewhere (`k2gen.studies.hydraulics_effects.SENSOR_VARIANTS`): *at the "
        "valve* measures the valve's own pressure ahead of the line, through the same "
        "filter, noise and quantization; *no filter* turns the sensor filter off (the "
        "clutch's columns are those of *every effect* and *without sensor filter* above). "
        "The criterion judges the clutch's pressure in every column, every other effect "
        "of §8 on, and no controller changes between them. " + sensor_summary(sensor),
        "",
        *effect_lines(sensor, [label for label, _, _ in SENSOR_VARIANTS]),
        "",
        "## Command activity on holds (§9)",
        "",
        "RMS of u(k) - u(k-1) over the hold after settling of a 1.5 s step, mA, on each base "
        "model with only sensor noise, at sigma 0.02 and 0.05 bar.",
        "",
        *hold_lines(runs["holds"]),
        "",
        *BANK_SECTION,
        *alternatives_lines(hold_samples()),
    ]
    return "\n".join(lines)


#: why the bank judges the other base without the correction (docs/tuning.md §2)
BANK_SECTION = [
    "## The valve bank in the fill",
    "",
    "Traced run by run, many three-region runs of the hydraulics envelope failed this "
    "way. In the fill the pressure stays at the kiss point whatever the current, which the "
    "single model (the low-gain one) explains best: the bank switched to it. The estimator "
    "then drove the gain factor to its box edge to fit the three-region valve once the "
    "pressure rose, and with that correction the single model kept fitting better than the "
    "three-region one, which the correction made worse: the loop held a relay oscillation "
    "from 0 to 1000 mA (18 to 38 bar on a 31.5 bar step, traced). The bank now judges the base "
    "model not in use with less of the correction (`bank_nominal_others`) and starts the "
    "correction again from none when it changes base. The lines of the table below measure "
    "the field from 0 (the bank before) to 1 (the other base as identified): the hydraulics "
    "envelope and §8's corners gain for each representative and the standard envelope stays. "
    "At 1 k2_ampc, k2_ampc_ff and k2_alqr gain most and fail none of §7's corners, so 1 is "
    "their default; k2_cmpc (and k2_mmpc, the same law by default) fails one §7 corner there, "
    "k2_ampc_ug loses one of §8's corners and k2_ampc_kf standard runs: they keep 0.75, a "
    "quarter of the correction. The stored trajectories of the "
    "`single_perturbed_steps` scenario (every controller) and k2_ampc_ug_f32's "
    "`three_region_stairs`, where the bank changes base, were regenerated for it "
    "(`tests/golden/data`), and k2_alqr's and k2_alqr_f32's `single_perturbed_steps` again "
    "for its default of 1 (those of k2_ampc and k2_ampc_ff did not change).",
    "",
]
