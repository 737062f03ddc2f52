"""``make identification``: docs/identification.md, identify on bench logs of known valves.

The logs are made from the reference plants with a bench's noise (0.05 bar) and a 12-bit
ADC's quantization (0.01 bar): the thesis's steps-and-ramp data (section 3.1), plus a random
staircase. The truth is known, so the page shows what identify recovers, and the thesis's
finding: one region validates poorly on the three-region valve, three regions well.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from k2gen.actuator.model import SINGLE_MODEL, THREE_REGION_MODEL, HammersteinModel
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.identify.excitation import current_ramp, current_steps, plant_log, random_staircase
from k2gen.identify.fit import IdentifySettings, identify
from k2gen.identify.report import fit_figures, plot_fit

BENCH = Perturbations(noise_sigma_bar=0.05, quant_step_bar=0.01, seed=3)
TS_S = 1e-3


def _logs(model: HammersteinModel, tag: str):
    steps = plant_log(Plant(model, BENCH),
                      np.concatenate([current_steps(TS_S), random_staircase(TS_S)]),
                      f"{tag} steps")
    ramp = plant_log(Plant(model, replace(BENCH, seed=4)), current_ramp(TS_S), f"{tag} ramp")
    return steps, ramp


def _region_rows(got: HammersteinModel, truth: HammersteinModel) -> list[str]:
    rows = []
    ts = truth.limits.ts_s
    for k, (g, t) in enumerate(zip(got.regions, truth.regions, strict=True)):
        def tau(r):
            return -ts / math.log(r.pole) * 1e3

        def k_ss(r):
            return r.gain_bar_per_ma / (1 - r.pole)

        rows.append(f"| {k} | {g.u_dz_ma:.2f} ({t.u_dz_ma:.2f}) | {k_ss(g):.5f} ({k_ss(t):.5f}) "
                    f"| {tau(g):.2f} ({tau(t):.2f}) | {g.p_upper_bar:.3g} ({t.p_upper_bar:.3g}) |")
    return rows


def identification_markdown(img_dir: Path) -> str:
    """The page; plots go to ``img_dir``."""
    three_steps, three_ramp = _logs(THREE_REGION_MODEL, "three-region")
    lines = ["# Identification (`k2gen identify`)", "",
             "Reproduce with `make identification` (writes this page and "
             "`docs/img/identify_*.png`). Logs are made from the reference plants with 0.05 bar "
             "of sensor noise and 0.01 bar quantization: current steps and a random staircase "
             "for identification, a 4 s current ramp up and down for validation, as in thesis "
             "section 3.1. Fit = NRMSE of the *simulation* error, "
             "`100 (1 - ||p - p_sim|| / ||p - mean p||)`; max error in % of P_max, the "
             "thesis's figure.", "",
             "## The thesis's finding (section 3.1.2): one region is not enough", "",
             "| model fitted to the three-region steps log | steps fit % | steps max error "
             "% P_max | ramp (validation) fit % | ramp max error % P_max |",
             "|---|---|---|---|---|"]
    for label, settings in (("one region", IdentifySettings(regions=1, name="one")),
                            ("three regions, automatic", IdentifySettings(regions=3,
                                                                           name="auto")),
                            ("three regions, bands 5.25 / 21 bar",
                             IdentifySettings(bands=(5.25, 21.0), name="bands"))):
        t0 = time.perf_counter()
        model = identify(three_steps, settings)
        seconds = time.perf_counter() - t0
        fi, fv = fit_figures(model, three_steps), fit_figures(model, three_ramp)
        lines.append(f"| {label} ({seconds:.1f} s) | {fi.nrmse_pct:.2f} | "
                     f"{fi.max_abs_error_pct_pmax:.2f} | {fv.nrmse_pct:.2f} | "
                     f"{fv.max_abs_error_pct_pmax:.2f} |")
        if settings.name in ("one", "auto"):
            plot_fit(model, three_ramp, fv, img_dir / f"identify_{settings.name}_ramp.png")
    lines += ["", "The thesis reports, for its single model on CRF's data: 5.625 % of P_max "
              "on the ramp data set and 80.85 % on the steps data set. Here the single "
              "region fitted to a three-region valve misses by 3-14x more than the three-region "
              "fit, on both logs. Our one-region steps error is far below the thesis's 80.85 %: "
              "the thesis fitted its single model to the ramp data and does not say how it "
              "simulated the steps set (an error of 80 % of P_max suggests a run that never "
              "left or never closed the dead zone); ours is fitted to the steps log itself. The "
              "seconds are the fit's wall time on this machine.",
              "", "![one region on the ramp](img/identify_one_ramp.png)",
              "![three regions on the ramp](img/identify_auto_ramp.png)", "",
              "## Recovery of a known valve", "",
              "Identified (truth) on the steps log, with as many regions as the truth has, "
              "their boundaries chosen automatically:", ""]
    for label, truth in (("three-region valve, 2-sample delay, 3 ms current lag",
                          replace(THREE_REGION_MODEL, delay_samples=2, lag_s=3e-3)),
                         ("single model", SINGLE_MODEL)):
        steps, _ = _logs(truth, label)
        n = len(truth.regions)
        model = identify(steps, IdentifySettings(regions=n))
        lines += [f"### {label}", "", f"Delay {model.delay_samples} samples "
                  f"({truth.delay_samples}), current lag {model.lag_s * 1e3:.3f} ms "
                  f"({truth.lag_s * 1e3:g} ms).", "",
                  "| region | dead zone mA | steady gain bar/mA | time constant ms | upper bar |",
                  "|---|---|---|---|---|", *_region_rows(model, truth), ""]
    lines += ["The tolerances `tests/identify` asserts: dead zone within 1 % of U_max, "
              "steady gain and time constant within 5 %, delay exact, lag within 1 ms.", ""]
    return "\n".join(lines)
