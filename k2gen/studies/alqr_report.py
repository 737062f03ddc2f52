"""docs/alqr.md: k2_alqr's Riccati solve checked against scipy, its cost and its steps."""

from __future__ import annotations

from k2gen.actuator.model import SINGLE_MODEL, THREE_REGION_MODEL
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.budgets import BUDGETS
from k2gen.controllers import get_spec
from k2gen.controllers.alqr import N_DOUBLINGS
from k2gen.sil.report import step_table
from k2gen.sil.scenarios import STEP_LEVELS, ramp, stairs, step, step_sequence
from k2gen.sil.suite import run_sil_suite
from k2gen.studies.alqr_check import (
    F32_GAIN_TOLERANCE,
    GAIN_TOLERANCE,
    Reconvergence,
    closed_loop_spectral_radius,
    cold_start,
    plain_iterations,
    reconvergence,
    settled_gain,
)
from k2gen.studies.bench import BENCH_STEPS, per_step

SINGLE = SINGLE_MODEL.regions[0]
REGIONS = THREE_REGION_MODEL.regions
#: (label, model before, model after): pole, gain in bar/mA
MODEL_STEPS = [
    ("single model -> upper region", (SINGLE.pole, SINGLE.gain_bar_per_ma),
     (REGIONS[2].pole, REGIONS[2].gain_bar_per_ma)),
    ("upper region -> single model", (REGIONS[2].pole, REGIONS[2].gain_bar_per_ma),
     (SINGLE.pole, SINGLE.gain_bar_per_ma)),
    ("lower -> middle region", (REGIONS[0].pole, REGIONS[0].gain_bar_per_ma),
     (REGIONS[1].pole, REGIONS[1].gain_bar_per_ma)),
    ("box corner to corner (0.5, 1e-5) -> (0.9995, 1e-2)", (0.5, 1e-5), (0.9995, 1e-2)),
    ("to the slowest corner (0.9995, 1e-2) -> (0.9995, 1e-5)", (0.9995, 1e-2),
     (0.9995, 1e-5)),
]


def _samples(result: Reconvergence) -> str:
    """Samples to the tolerance, or that it was not reached within the 2000 tried."""
    return "> 2000" if result.samples is None else str(result.samples)


def _settled_lines() -> list[str]:
    lines = ["| controller | run | relative gain error | tolerance |", "|---|---|---|---|"]
    runs = [("single model, steps", Plant(SINGLE_MODEL), step_sequence()),
            ("three-region model, stairs", Plant(THREE_REGION_MODEL), stairs()),
            ("three-region model, ramp, 0.05 bar noise",
             Plant(THREE_REGION_MODEL, Perturbations(noise_sigma_bar=0.05, seed=8)), ramp())]
    for prefix, tol in (("k2_alqr", GAIN_TOLERANCE), ("k2_alqr_f32", F32_GAIN_TOLERANCE)):
        for label, plant, sc in runs:
            result = settled_gain(prefix, label, plant, sc)
            lines.append(f"| {prefix} | {label} | {result.relative_error:.2g} | {tol:g} |")
    return lines


def _reconvergence_lines() -> list[str]:
    spec = get_spec("k2_alqr")
    weights = {"default": {}, "thesis (5.8)": spec.presets["thesis"]}
    lines = ["| weights | model step | closed-loop radius after | samples to 1e-6 "
             "| error after one sample | plain iterations (1 a sample: samples) |",
             "|---|---|---|---|---|---|"]
    for name, overrides in weights.items():
        cal = spec.calibration(overrides)
        for label, before, after in MODEL_STEPS:
            radius_before = closed_loop_spectral_radius(*before, cal)
            if radius_before > 1.0 - 1e-6:
                lines.append(f"| {name} | {label} | – | not run: the first model's loop "
                             f"(radius {radius_before:.8f}) does not converge in practice "
                             "| – | – |")
                continue
            r = reconvergence(*before, *after, overrides)
            plain = plain_iterations(*before, *after, cal)
            lines.append(f"| {name} | {label} | {r.spectral_radius:.5f} | {_samples(r)} "
                         f"| {r.first_error:.2g} | {plain} |")
    return lines


def _cold_start_lines() -> list[str]:
    spec = get_spec("k2_alqr")
    lines = ["| weights | model | closed-loop radius | samples to 1e-6 | error after one sample |",
             "|---|---|---|---|---|"]
    for name, overrides in (("default", {}), ("thesis (5.8)", spec.presets["thesis"])):
        for label, (pole, gain) in (("single model", (SINGLE.pole, SINGLE.gain_bar_per_ma)),
                                    ("upper region", (REGIONS[2].pole,
                                                      REGIONS[2].gain_bar_per_ma)),
                                    ("slowest box corner", (0.9995, 1e-5))):
            r = cold_start(pole, gain, overrides)
            lines.append(f"| {name} | {label} | {r.spectral_radius:.5f} | {_samples(r)} "
                         f"| {r.first_error:.2g} |")
    return lines


def _step_lines() -> list[str]:
    spec = get_spec("k2_alqr")
    out = []
    for name, overrides in (("default", {}), ("thesis (5.8)", spec.presets["thesis"]),
                            ("thesis weights with the feed-forward",
                             {**spec.presets["thesis"], "ff_frac": 1.0})):
        result = run_sil_suite("k2_alqr", scenarios=[step(f) for f in STEP_LEVELS],
                              calibration=overrides)
        rows = [r for r in result.step_rows if r.plant != "single perturbed"]
        out += [f"### {name}", "", step_table(rows), ""]
    return out


def _method_lines() -> list[str]:
    x86 = {p: per_step(p, "gen", BENCH_STEPS) for p in ("k2_alqr", "k2_alqr_f32")}
    return [
        "## How the Riccati equation fits a 1 ms task",
        "",
        "The model of the estimator, augmented with the integral state (5.3), is a 2x2 system "
        "with one input. Plain Riccati iterations converge only as fast as the closed loop "
        "settles, and at 1 ms sampling its poles sit near 1: more than a hundred iterations "
        "after a model step even with the default weights (last column below). The doubling "
        "algorithm composes the Riccati map with itself, so each of its steps doubles the "
        f"number of iterations: every sample runs {N_DOUBLINGS} doublings "
        f"({2 ** N_DOUBLINGS} Riccati iterations) and applies the result to the previous "
        "sample's solution (the warm start). No loop depends on the data and there is no "
        "branch. In C the doubling is one small function called in a loop. Init leaves the "
        "solution at zero: with the default weights the first sample's iterations give the "
        "DARE's gain to a few 1e-6, the second to 1e-6 (cold start below).",
        "",
        "Cost per step (whole controller: guards, estimator, Riccati, law, dead-zone inverse): "
        f"{x86['k2_alqr']:.0f} x86-64 instructions (float32 twin {x86['k2_alqr_f32']:.0f}) "
        "under callgrind (`docs/bench.md`); on the ECU targets the enforced budgets are "
        f"{BUDGETS['k2_alqr'].mean_instructions_per_step} (Cortex-M7, float64) and "
        f"{BUDGETS['k2_alqr_f32'].mean_instructions_per_step} (Cortex-M4F, float32) "
        "instructions per step (measured values in `docs/ecu-report.md`).",
        "",
    ]


def alqr_markdown() -> str:
    """Run every check and return the page."""
    lines = [
        "# k2_alqr: adaptive LQR with its Riccati equation solved on the ECU",
        "",
        "Reproduce with `make alqr-check` (writes this page). Law: `k2gen/controllers/alqr.py`;"
        " Riccati solve: `k2gen/symbolic/riccati.py`.",
        "",
        *_method_lines(),
        "## Settled gain against scipy.linalg.solve_discrete_are",
        "",
        "At the end of each closed-loop run of the generated C, the gain that the Riccati "
        "solution in the state gives for the estimate in the state, against scipy's for the "
        "same estimate (relative norm of the gain row):",
        "",
        *_settled_lines(),
        "",
        "## Re-convergence after a step change of the model",
        "",
        "The estimate is converged on one model, then jumps to another and is held (learning "
        "off); counted are the samples until the gain is within 1e-6 of the new model's DARE "
        "gain. The thesis weights (5.8), in bar, bar*s and mA, leave the integral mode with a "
        "closed-loop radius of 0.9998, which is why they re-converge slowly.",
        "",
        *_reconvergence_lines(),
        "",
        "## Cold start",
        "",
        "From init (Riccati solution zero), estimate held:",
        "",
        *_cold_start_lines(),
        "",
        "## Steps from 0 against the thesis's adaptive LQR (Table 3)",
        "",
        "The thesis's law `u = -K x` (5.7) with its weights (5.8) does not leave the dead "
        "zone within the 1 s hold in our units: the integral has to build the whole move. "
        "With the reference feed-forward (`ff_frac = 1`) its weights track, slowly. The "
        "default is tuned (Q_x = 3e3, Q_int = 1e7, R = 1).",
        "",
        *_step_lines(),
    ]
    return "\n".join(lines)
