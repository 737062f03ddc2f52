"""docs/alqr.md: k2_alqr's Riccati solve checked against scipy, its cost and its steps."""

from __future__ import annotations

import math

from k2gen.actuator.model import SINGLE_MODEL, THREE_REGION_MODEL
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.controllers import catalogue, get_spec
from k2gen.controllers.alqr import N_DOUBLINGS
from k2gen.sil.report import step_table
from k2gen.sil.scenarios import STEP_LEVELS, ramp, stairs, step, step_sequence
from k2gen.sil.suite import run_sil_suite
from k2gen.studies.alqr_check import (
    F32_GAIN_TOLERANCE,
    GAIN_TOLERANCE,
    Reconvergence,
    cold_start,
    plain_iterations,
    reconvergence,
    settled_gain,
)
from k2gen.studies.bench import BENCH_STEPS, per_step

SINGLE = SINGLE_MODEL.regions[0]
REGIONS = THREE_REGION_MODEL.regions
#: the bank's longest lag hypothesis, 8 ms at 1 ms sampling
LAG_8MS = math.exp(-1.0 / 8.0)
#: (label, model before, model after): pole, lag pole
MODEL_STEPS = [
    ("single model -> upper region", (SINGLE.pole, 0.0), (REGIONS[2].pole, 0.0)),
    ("upper region -> single model", (REGIONS[2].pole, 0.0), (SINGLE.pole, 0.0)),
    ("lower -> middle region", (REGIONS[0].pole, 0.0), (REGIONS[1].pole, 0.0)),
    ("no lag -> 8 ms lag (single model)", (SINGLE.pole, 0.0), (SINGLE.pole, LAG_8MS)),
    ("fastest to slowest: (0.5, no lag) -> (0.9995, 8 ms)", (0.5, 0.0), (0.9995, LAG_8MS)),
]



def _budget(prefix: str) -> str:
    """The mean instructions per step ``prefix`` may take on its target."""
    budget = catalogue.controller(prefix).budget
    return "not measured yet" if budget is None else str(budget.mean_instructions_per_step)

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
    cal = get_spec("k2_alqr").default_calibration()
    lines = ["| model step (pole, lag pole) | closed-loop radius after | samples to 1e-6 "
             "| error after one sample | plain iterations (1 a sample: samples) |",
             "|---|---|---|---|---|"]
    for label, before, after in MODEL_STEPS:
        r = reconvergence(before, after)
        plain = plain_iterations(before, after, cal, factor=r.factor)
        lines.append(f"| {label} | {r.spectral_radius:.5f} | {_samples(r)} "
                     f"| {r.first_error:.2g} | {plain} |")
    return lines


def _cold_start_lines() -> list[str]:
    lines = ["| model | closed-loop radius | samples to 1e-6 | error after one sample |",
             "|---|---|---|---|"]
    for label, model in (("single model", (SINGLE.pole, 0.0)),
                         ("upper region", (REGIONS[2].pole, 0.0)),
                         ("slowest: pole 0.9995, 8 ms lag", (0.9995, LAG_8MS))):
        r = cold_start(model)
        lines.append(f"| {label} | {r.spectral_radius:.5f} | {_samples(r)} "
                     f"| {r.first_error:.2g} |")
    return lines


def _step_lines() -> list[str]:
    result = run_sil_suite("k2_alqr", scenarios=[step(f) for f in STEP_LEVELS])
    rows = [r for r in result.step_rows if r.plant != "single perturbed"]
    return [step_table(rows), ""]


def _method_lines() -> list[str]:
    x86 = {p: per_step(p, "gen", BENCH_STEPS) for p in ("k2_alqr", "k2_alqr_f32")}
    return [
        "## How the Riccati equation fits a 1 ms task",
        "",
        "The regulated deviation of the bank's model (pressure and lagged current, the input "
        "measured by the pressure it drives) is a 2x2 system with one input. Plain Riccati "
        "iterations converge only as fast as the closed loop settles: tens of iterations "
        "after a model step with the default weights (last column below), more with a "
        "small pressure weight, whose loop is as slow as the valve. The doubling "
        "algorithm composes the Riccati map with itself, so each of its steps doubles the "
        f"number of iterations: every sample runs {N_DOUBLINGS} doublings "
        f"({2 ** N_DOUBLINGS} Riccati iterations) and applies the result to the previous "
        "sample's solution (the warm start). No loop depends on the data and there is no "
        "branch. In C the doubling is one small function called in a loop. Init leaves the "
        "solution at zero: with the default weights the first sample's iterations give the "
        "DARE's gain to rounding level (cold start below).",
        "",
        "Cost per step (whole controller: guards, valve bank, estimator, Riccati, law): "
        f"{x86['k2_alqr']:.0f} x86-64 instructions (float32 twin {x86['k2_alqr_f32']:.0f}) "
        "under callgrind (`docs/bench.md`); on the ECU targets the enforced budgets are "
        f"{_budget('k2_alqr')} (Cortex-M7, float64) and "
        f"{_budget('k2_alqr_f32')} (Cortex-M4F, float32) "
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
        "solution in the state gives for the model it was solved for (also in the state: "
        "`lqr_pole`, `lqr_lag_pole`), against scipy's for the same model (relative norm of "
        "the gain row):",
        "",
        *_settled_lines(),
        "",
        "## Re-convergence after a step change of the model",
        "",
        "The model is held at one (pole, lag pole) until the gain has converged, then jumps "
        "to another and is held there (every region and lag hypothesis set to it, learning "
        "off); counted are the samples until the gain is within 1e-6 of the new model's DARE "
        "gain. The held models keep the calibrated gains, so at the check's 10 bar the "
        "three-region model's middle region is in use: the DARE is solved for the weights "
        "the controller uses at that gain, `q_x` and `q_i` times (g / q_gain_ref)^2 = "
        f"{cold_start((SINGLE.pole, 0.0)).factor:.3f} (the state's `lqr_q_factor`, "
        "`tests/unit/test_alqr_riccati.py` checks it against the region's gain).",
        "",
        *_reconvergence_lines(),
        "",
        "## Cold start",
        "",
        "From init (Riccati solution zero), model held:",
        "",
        *_cold_start_lines(),
        "",
        "## Steps from 0 against the thesis's adaptive LQR (Table 3)",
        "",
        "The thesis's law `u = -K x` (5.7) with its integral state and weights (5.8) does "
        "not leave the dead zone within the 1 s hold in our units: the integral has to build "
        "the whole move. The law here regulates the deviation from the model's steady state "
        "instead, and the output bias of the front end is its integral action "
        "(`docs/robustness.md`). Default weights Q_x = 0.7, Q_i = 4:",
        "",
        *_step_lines(),
    ]
    return "\n".join(lines)
