"""``make robustness``: docs/robustness.md, every shipped controller over docs/requirements.md §7.

The page has the campaign of today's controllers (10,000 envelope plants x 3 levels), the
corners of the envelope, the same controllers over 10,000 plants of the hydraulics envelope
with the command activity, the nominal steps against the thesis, the tuning alternatives
that lost, and the rates before the valve bank (a record of commit 3d819c8, kept in
``docs/data/robustness_before.csv``: that code is gone, so the rates cannot be rerun here).
"""

from __future__ import annotations

import csv
import shutil
from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from k2gen.actuator.envelope import EnvelopeSample
from k2gen.actuator.model import MODELS
from k2gen.actuator.plant import Perturbations
from k2gen.campaign.corners import corner_samples
from k2gen.campaign.report import plot_maps
from k2gen.campaign.run import run_campaign
from k2gen.campaign.runner import run_chunk
from k2gen.controllers import catalogue, get_spec
from k2gen.studies.robustness_hydraulics import hydraulics_section
from k2gen.studies.robustness_laws import (
    ALT_SAMPLES,
    ALT_SEED,
    alqr_section,
    alternatives_table,
    cmpc_section,
    mmpc_section,
    pct,
)

SHIPPED = catalogue.shipped_names()
SAMPLES, SEED = 10000, 1
BEFORE_CSV = Path("docs/data/robustness_before.csv")
#: the nominal 10-90 % rise of k2_ampc in the SIL summary at commit 3d819c8, ms
RISE_BEFORE_MS = {("single", 25): 44, ("single", 50): 92, ("single", 75): 174,
                  ("three-region", 25): 12, ("three-region", 50): 25,
                  ("three-region", 75): 37}



def before_rates(*columns: str) -> dict[tuple, tuple[int, int]]:
    """(controller, *columns) -> (passed, reachable runs) of the committed record."""
    out: dict[tuple, list[int]] = defaultdict(lambda: [0, 0])
    with BEFORE_CSV.open(encoding="utf-8") as fh:
        for row in csv.DictReader(fh):
            key = (row["controller"], *(_typed(c, row[c]) for c in columns))
            out[key][0] += int(row["passed"])
            out[key][1] += int(row["runs"])
    return {k: (v[0], v[1]) for k, v in out.items()}


def _typed(column: str, value: str) -> str | int:
    return value if column == "base" else int(value)


def after_rates(work_dir: Path) -> tuple[dict[tuple[str, int], tuple[int, int]], list[Path]]:
    """Today's campaign (resumable from ``work_dir``): rates and the maps."""
    result = run_campaign(list(SHIPPED), SAMPLES, SEED, work_dir, progress=False)
    table = pq.read_table(result.results)
    cols = {n: np.asarray(table.column(n)) for n in ("controller", "level_pct", "reachable",
                                                      "passed")}
    out = {}
    for ctrl in SHIPPED:
        for level in (25, 50, 75):
            sel = (cols["controller"] == ctrl) & (cols["level_pct"] == level) & cols["reachable"]
            out[(ctrl, level)] = (int(cols["passed"][sel].sum()), int(sel.sum()))
    return out, plot_maps(table, work_dir)


def rate_table(before: dict, after: dict) -> list[str]:
    """Before and after per controller and level, and over all three levels."""
    lines = ["| controller | level % | runs (reachable) | before % | after % |",
             "|---|---|---|---|---|"]
    for ctrl in SHIPPED:
        tot_b, tot_a = [0, 0], [0, 0]
        for level in (25, 50, 75):
            b, a = before[(ctrl, level)], after[(ctrl, level)]
            tot_b = [tot_b[0] + b[0], tot_b[1] + b[1]]
            tot_a = [tot_a[0] + a[0], tot_a[1] + a[1]]
            lines.append(f"| {ctrl} | {level} | {a[1]} | {pct(*b)} | {pct(*a)} |")
        lines.append(f"| **{ctrl}** | all | {tot_a[1]} | **{pct(*tot_b)}** | "
                     f"**{pct(*tot_a)}** |")
    return lines


def corner_table() -> list[str]:
    """Corners passed per controller, and the ones that fail."""
    lines = ["| controller | corners passed (reachable) | failing corners |", "|---|---|---|"]
    for ctrl in SHIPPED:
        rows = [r for r in run_chunk(ctrl, corner_samples()) if r["reachable"]]
        bad = [f"{r['base']} d{r['delay_samples']} lag {r['current_lag_s'] * 1e3:g} ms "
               f"K x{r['gain_factor']} tau x{r['time_constant_factor']} at {r['level_pct']} %"
               for r in rows if not r["passed"]]
        shown = "; ".join(bad[:4]) + (f"; and {len(bad) - 4} more" if len(bad) > 4 else "")
        lines.append(f"| {ctrl} | {sum(r['passed'] for r in rows)} / {len(rows)} | "
                     f"{shown or 'none'} |")
    return lines


def nominal_table() -> list[str]:
    """k2_ampc's nominal steps before and after, beside the thesis's Table 4."""
    samples = [EnvelopeSample(i, b, Perturbations(), MODELS[b])
               for i, b in enumerate(("single", "three-region"))]
    rows = run_chunk("k2_ampc", samples)
    lines = ["| plant | step % | rise before ms | rise after ms | after / before | "
             "overshoot % | settle ms | time-optimal rise ms | thesis (Table 4) "
             "overshoot % / rise ms / settle ms |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        before = RISE_BEFORE_MS[(r["base"], r["level_pct"])]
        thesis = " / ".join(f"{v:g}" for v in catalogue.THESIS_AMPC.steps[r["level_pct"]])
        lines.append(f"| {r['base']} | {r['level_pct']} | {before} | {r['rise_ms']:g} | "
                     f"{r['rise_ms'] / before:.2f} | {r['overshoot_pct']:.1f} | "
                     f"{r['settle_ms']:g} | {r['optimal_rise_ms']:g} | {thesis} |")
    return lines


def integrator_fields() -> list[str]:
    """The calibration fields an integrator sets from their valve's identification."""
    spec = get_spec("k2_ampc")
    bank = [f for f in spec.calib if f.name.startswith("m") and "_r" in f.name]
    return [f"- `{f.name}` ({f.unit}, default {f.default:g}): {f.doc}" for f in bank]


def delay_table(before: dict[tuple[str, str, int], tuple[int, int]]) -> list[str]:
    """Before: k2_ampc's pass rate by base model and delay (where the old law failed)."""
    lines = ["| base | delay 0 | delay 1 | delay 2 | delay 3 |", "|---|---|---|---|---|"]
    for base in ("single", "three-region"):
        cells = [pct(*before.get(("k2_ampc", base, d), (0, 0))) for d in range(4)]
        lines.append(f"| {base} | " + " | ".join(cells) + " |")
    return lines


def intro_lines() -> list[str]:
    """The page's title, how to reproduce it, and the pass criterion."""
    return [
        "# Robust by default: the shipped controllers over the actuator envelope",
        "",
        "Reproduce with `make robustness` (this page and `docs/img/robustness_after_*.png`; "
        f"about 15 min on 2 cores). The campaign is `python -m k2gen campaign --controllers "
        f"{','.join(SHIPPED)} --samples {SAMPLES} --seed {SEED}`: {SAMPLES} plants of "
        "docs/requirements.md §7 x steps to 25, 50 and 75 % P_max, every controller with its "
        "default calibration. Pass criterion: overshoot <= 10 %, steady-state error <= "
        "0.5 % P_max, rise <= max(120 ms, 1.5 x the plant's time-optimal rise), settling "
        "<= max(120 ms, 2 x its time to 90 % at U_max); a level the plant cannot hold at "
        "U_max with 5 % margin is out of reach and not counted.",
        "",
    ]


def robustness_page(img_dir: Path, work_dir: Path = Path("out/robustness")) -> str:
    """The page's text; the maps are copied into ``img_dir``."""
    after, maps = after_rates(work_dir)
    img_dir.mkdir(parents=True, exist_ok=True)
    pictures = []
    for path in maps:
        shutil.copyfile(path, img_dir / f"robustness_after_{path.name}")
        pictures.append(f"![after: {path.stem}](img/robustness_after_{path.name})")
    before_pics = [f"![before: {p}_maps](img/robustness_before_{p}_maps.png)" for p in SHIPPED
                   if (img_dir / f"robustness_before_{p}_maps.png").exists()]
    text = [
        *intro_lines(),
        "## Pass rates, before and after",
        "",
        "Before: the controllers of commit 3d819c8 (the same command there; the record is "
        f"`{BEFORE_CSV}`, judged with that commit's steady-state error, the mean of the last "
        "100 ms). After: this commit, with the requirement's last 200 ms.",
        "",
        *rate_table(before_rates("level_pct"), after),
        "",
        "## Where the old law failed",
        "",
        "k2_ampc before, pass rate % by base model and transport delay (all levels): the "
        "dead-beat one-step law on one adapted first-order model lost its phase margin as "
        "soon as a delay or a current lag came in, and the three-region valve (gains 3 to "
        "9 times the single model's) cycled at its region boundary at 50 %.",
        "",
        *delay_table(before_rates("base", "delay_samples")),
        "",
        *design_section(),
        f"Alternatives, one field changed at a time from k2_ampc's default ({ALT_SAMPLES} "
        f"plants, seed {ALT_SEED}, and the 32 corners):",
        "",
        *alternatives_table(),
        "",
        *cmpc_section(),
        *alqr_section(),
        *mmpc_section(),
        "## The corners",
        "",
        "Delay {0, 3} x lag {0, 5 ms} x gain {0.7, 1.3} x time constant {0.7, 1.3} on both "
        "base models, 0.05 bar of noise (`k2gen.campaign.corners`); 96 runs per controller, "
        "of which the reachable ones count. `tests/campaign/test_robustness.py` asserts them "
        "and a 300-plant campaign per controller in `make test`.",
        "",
        *corner_table(),
        "",
        *hydraulics_section(SHIPPED, SAMPLES, SEED, work_dir / "results.parquet",
                            work_dir / "hydraulics"),
        "## Nominal steps, and the thesis",
        "",
        "k2_ampc on the identified models (no perturbation), the thesis's adaptive MPC "
        "(Table 4) beside it. The rise's bound is §7's, max(120 ms, 1.5 x the time-optimal "
        "rise). Issue 14 also kept it within 1.2 x its value before the valve bank; the "
        "slower trajectory below `ref_pole_gain_ref` (issue 27) costs more than that at "
        "25 % on the three-region model (*after / before*), a few ms, and buys the quieter "
        "current and the hydraulics rates above.",
        "",
        *nominal_table(),
        "",
        *calibration_section(),
        "## Maps",
        "",
        "After:",
        "",
        *pictures,
        "",
        "Before:",
        "",
        *before_pics,
        "",
    ]
    return "\n".join(text)


def design_section() -> list[str]:
    """What changed in k2_ampc and its siblings, and why."""
    return [
        "## What changed in k2_ampc and its siblings",
        "",
        "- **Valve bank** (`k2gen/symbolic/valve_bank.py`). One hypothesis per base model "
        "(the thesis's single and three-region models), transport delay (0-3 samples) and "
        "current lag (0, 4, 8 ms): 24, each with its one-step prediction and its filtered "
        "squared error. The hypothesis in use changes only when another one's error is "
        "below `switch_ratio` (0.3) of it; it starts at the most cautious one (three-region, "
        "3 samples, 8 ms). The 8 ms lag is beyond the envelope on purpose: it also stands "
        "for a delay and a lag together.",
        "- **Estimator on the input that acted.** Each of the four estimators now corrects "
        "the bank's models (an offset of the pole and a factor on the gain, shared by every "
        "region), regressed on the current that acted under the hypothesis in use. The "
        "bank judges the base model not in use with less of that correction "
        "(`bank_nominal_others`: none for k2_ampc, k2_ampc_ff and k2_alqr, a quarter for the "
        "others), and a switch of base starts the correction again "
        "from none: judged with it, a base chosen wrongly kept itself (docs/tuning.md §2).",
        "- **Output bias as the integral action.** `bias += bias_gain * error` removes the "
        "steady-state error without the wind-up of an integral of the tracking error during "
        "the rise.",
        "- **Smith predictor.** The law acts on the pressure predicted through the delay of "
        "the hypothesis in use, from the moves still on their way.",
        "- **One move over a coincidence horizon** (`k2gen/symbolic/pfc.py`, 3 samples after "
        "the move starts to act, through the current lag): the predicted pressure there "
        "lies on a first-order trajectory of pole `ref_pole` (0.75). It keeps the rise at "
        "the time-optimal limit where the valve saturates anyway. Below a valve gain of "
        "`ref_pole_gain_ref` (2e-3 bar/mA) the trajectory is slower, `1 - ref_pole` times "
        "`g / ref_pole_gain_ref` (issue 27): the single valve, with 3 to 8.5 times less gain, "
        "would otherwise turn sensor noise into as many times more current "
        "(docs/hydraulics.md has the candidates). k2_ampc_ff has the same; k2_ampc_ug and "
        "k2_ampc_kf keep 0.7 at every gain and the move weight of before, since with this "
        "tuning each fails a corner (`k2gen.controllers.ampc.LAW_DEFAULTS`).",
        "- **Blended regions** over `blend_width_bar` (2 bar): a sharp switch between the "
        "three-region model's dead zones (368 and 421 mA at 21 bar) made the law cycle at "
        "the 50 % step.",
        "- **A move weight** (`move_weight`, 2e-6 bar^2/mA^2; 3e-7 for k2_ampc_ug and "
        "k2_ampc_kf) attenuates sensor noise where the model's gain is small (the single "
        "model): without it one flipped dead-band decision of the estimator showed as tens "
        "of mA between the float32 twin and float64; at 2e-6, with the slower trajectory, "
        "the current stays within §9 on every hold (issue 27). The estimators' defaults "
        "were retuned for the new law (ug: gamma 0.15; kf: cov_init 2; ff: cov_init 0.5, "
        "cov_max 5).",
        "- **Float32 twin.** Near-ties between hypotheses go to the lower index "
        "(`TIE_MARGIN`) and errors are compared above a floor of (0.01 bar)^2, so that "
        "rounding cannot pick another hypothesis (on the noise-free reference plants the "
        "errors of all hypotheses decay to zero together). The move is continuous in the "
        "measurement: below the dead zone the model is linear, with no jump to 0 mA. "
        "`make sil-test` reports the twin's largest difference from float64 per "
        "controller (its report's *float32 twin* line; `tests/sil/test_closed_loop.py` "
        "holds it within one driver step, 1 mA).",
        "",
    ]


def calibration_section() -> list[str]:
    """The fields an integrator sets, and what the defaults do on another valve."""
    return [
        "## Calibration an integrator sets",
        "",
        "The bank's base models are the valve's identification. By default they are the "
        "thesis's two models, and the rates above are for a valve anywhere in the envelope "
        "around either. For another valve, `k2gen identify` its logs and generate with "
        "`k2gen codegen --model FILE`: the bank then has that model's regions as its one "
        "base, the envelope's delays on top of the file's delay and the lags on top of its "
        "lag (`k2gen/controllers/for_model.py`). The fields, per base `m<b>` and region "
        "`r<j>`:",
        "",
        *integrator_fields(),
        "",
        "Left at the defaults on a valve unlike both models, the bank uses the closer one "
        "and the estimator corrects its gain by at most `gain_factor_min`..`gain_factor_max` "
        "(0.5..2) and its pole by `pole_offset_max` (0.03); beyond that, the one-step error "
        "stays large and the output bias carries the rest: no offset, but the transients "
        "of a model that is wrong. The lag poles, `switch_ratio`, `ref_pole` and "
        "`move_weight` are tuning, not valve data. k2_mmpc's switch takes its pressure "
        "thresholds from the file's region boundaries (three regions needed); its "
        "hysteresis and each controller's tuning are tuning too.",
        "",
    ]
