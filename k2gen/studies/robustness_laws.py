"""docs/robustness.md's sections per law: the tunings that lost, and what changed in each.

k2_ampc's alternatives (one calibration field changed at a time, on a smaller draw and the
32 corners), and for k2_cmpc, k2_alqr and k2_mmpc what their law changed to get the front
end's robustness, with their own alternatives. :mod:`k2gen.studies.robustness` assembles
the page.
"""

from __future__ import annotations

from k2gen.actuator.envelope import sample_envelope
from k2gen.campaign.corners import corner_samples
from k2gen.campaign.runner import run_chunk
from k2gen.controllers import qp_stage

#: k2_ampc's default and the alternatives measured against it (1000 plants, seed 7)
ALTERNATIVES = (
    ("default", {}),
    ("reference trajectory pole 0.6", {"ref_pole": 0.6}),
    ("reference trajectory pole 0.8", {"ref_pole": 0.8}),
    ("hypothesis switch at half the error (0.5)", {"switch_ratio": 0.5}),
    ("slower output bias (0.02)", {"bias_gain": 0.02}),
    ("no move weight", {"move_weight": 0.0}),
    ("lags 2.5 and 5 ms instead of 4 and 8 ms", {"lag_pole_2": 0.6703, "lag_pole_3": 0.8187}),
    ("sharp region boundaries (blend 0.01 bar)", {"blend_width_bar": 0.01}),
    ("faster estimator (gamma 0.2)", {"gamma": 0.2}),
)
#: k2_cmpc's default and the alternatives measured against it
CMPC_ALTERNATIVES = (
    ("default", {}),
    ("increment weight 3e4", {"r_dw": 3e4}),
    ("increment weight 3e5 (the old default)", {"r_dw": 3e5}),
    ("reference trajectory pole 0.8", {"ref_pole": 0.8}),
    ("the reference itself at every step (ref_pole 0)", {"ref_pole": 0.0}),
    ("pressure ceiling 3 % above the reference", {"overshoot_frac": 0.03}),
    ("no trajectory bound (ref_rate_max_per_s 1e4, the default before issue 27)",
     dict(qp_stage.LAW_BEFORE)),
    ("the same move weight at every gain (r_dw_gain_ref 0)", {"r_dw_gain_ref": 0.0}),
)
#: k2_alqr's default and the alternatives measured against it
ALQR_ALTERNATIVES = (
    ("default", {}),
    ("no weight on the lagged current (q_i 0)", {"q_i": 0.0}),
    ("slower: pressure weight 0.2", {"q_x": 0.2}),
    ("faster: pressure weight 3", {"q_x": 3.0}),
    ("lagged current weighted 10", {"q_i": 10.0}),
)
ALT_SAMPLES, ALT_SEED = 1000, 7


def pass_rate(rows: list[dict]) -> tuple[int, int]:
    """Passed and reachable runs of a campaign's or a chunk's rows."""
    reach = [r for r in rows if r["reachable"]]
    return sum(r["passed"] for r in reach), len(reach)


def pct(passed: int, runs: int) -> str:
    """``passed`` of ``runs`` in percent, two decimals ("n/a" without runs)."""
    return f"{100.0 * passed / runs:.2f}" if runs else "n/a"


def alternatives_table(prefix: str = "k2_ampc",
                       alternatives: tuple = ALTERNATIVES) -> list[str]:
    """``prefix`` with one calibration field changed at a time."""
    samples = sample_envelope(ALT_SAMPLES, ALT_SEED)
    lines = [f"| {prefix} variant | pass % | corners passed |", "|---|---|---|"]
    for name, cal in alternatives:
        passed, runs = pass_rate(run_chunk(prefix, samples, calibration=cal))
        c_pass, c_runs = pass_rate(run_chunk(prefix, corner_samples(), calibration=cal))
        lines.append(f"| {name} | {pct(passed, runs)} | {c_pass} / {c_runs} |")
    return lines



def cmpc_section() -> list[str]:
    """What changed in k2_cmpc, and its alternatives."""
    return [
        "## What changed in k2_cmpc",
        "",
        "k2_cmpc now has the same front end as k2_ampc (guards, valve bank, "
        "normalized-gradient correction, output bias, prediction through the delay; "
        "`k2gen/controllers/front_end.py`). Its QP (`k2gen/symbolic/qp.py`, Hp = 20, Hc = 2, "
        "one slack) starts from the predicted pressure and the acting current of the "
        "hypothesis in use, with its current lag. Three things changed in the QP itself:",
        "",
        "- **The decision is the valve current.** The model is linear in the current, with "
        "the dead zone and the output bias as a constant drive, so there is no dead-zone "
        "inverse after the QP. The calibrated delay and lag of the old actuator model "
        "(`model_delay_samples`, `model_lag_s`) are gone: the bank finds both.",
        "- **The output bias is the integral action.** The explicit integral state and its "
        "weight are gone, and so is the input weight (`r_w`).",
        "- **A reference trajectory.** The pressure tracks `r - ref_pole^i (r - p)` over "
        "the horizon instead of `r` at every step, as the coincidence move of k2_ampc "
        "does. The overshoot ceiling stays 4 % above `r`.",
        "",
        "Its QP is now solved exactly, by dual active-set steps that end once it is solved, "
        "at most 21 (issues 15 and 28, `docs/cmpc.md`): the interior-point iterations it "
        "had, 10 and then 12, had let the float32 twin part from float64 once the bank "
        "picked another hypothesis on a solver difference of a few mA. Its move weight is "
        "`r_dw` times `(r_dw_gain_ref / g)^2` at the valve's local gain `g` (issue 27): the "
        "single valve, with 3 to 8.5 times less gain, weighs its moves more and keeps "
        "docs/requirements.md §9's command activity (the hydraulics section below). The "
        "trajectory closes an error at most `ref_rate_max_per_s` (80/s) faster than the "
        "valve alone, except within `fold_band_bar` of a boundary where the valve model "
        "folds (issue 27, docs/tuning.md §3): the oil line and the sensor filter of "
        "docs/requirements.md §8 make a loop much faster than the valve ring, and the fold "
        "needs the fast one (docs/hydraulics.md).",
        "",
        f"Alternatives, one field changed at a time ({ALT_SAMPLES} plants, seed {ALT_SEED}, "
        "and the 32 corners):",
        "",
        *alternatives_table("k2_cmpc", CMPC_ALTERNATIVES),
        "",
    ]


def alqr_section() -> list[str]:
    """What changed in k2_alqr, and its alternatives."""
    return [
        "## What changed in k2_alqr",
        "",
        "k2_alqr has the same front end too. Its LQR regulates the deviation of the "
        "predicted pressure and of the lagged current from the model's steady state for the "
        "reference, `u_ss = u_dz + ((1 - a) r - bias) / g`, with the current lag of the "
        "hypothesis in use in its model. Three things changed in the law:",
        "",
        "- **The input is weighted by the pressure it drives per sample** (`g (u - u_ss)`), "
        "not in mA, and the state weights by `(g / q_gain_ref)^2` below a valve gain of "
        "`q_gain_ref` (2e-3 bar/mA; issue 27). Weighted in mA, one weight cannot suit "
        "valves of 3 to 9 times each other's gain: it makes the loop slow on the single "
        "model or so fast on the three-region one that a delay makes it overshoot. Weighted "
        "by the pressure alone, the gain drops out of the Riccati equation and the loop is "
        "as fast on the single model as on the three-region one, which turns sensor noise "
        "into `1 / g` times more current there: the scaled weights keep it slower where "
        "the gain is small (docs/hydraulics.md has the candidates).",
        "- **The second state is the lagged current, not the integral.** The output bias "
        "is the integral action, as in k2_ampc. The thesis's integral state wound up during "
        "every saturated rise. Its weight `q_i` damps the current lag: without it the "
        "corners with a 3-sample delay and a 5 ms lag overshoot (table below).",
        "- **Saturation only.** The valve current is clamped to [0, U_max]; there is no "
        "dead-zone inverse and no anti-windup logic, since there is no integral to wind up.",
        "",
        "The Riccati equation is still solved every sample by 8 doublings warm-started "
        "from the previous solution (`docs/alqr.md` checks it against scipy's DARE).",
        "",
        f"Alternatives, one field changed at a time ({ALT_SAMPLES} plants, seed {ALT_SEED}, "
        "and the 32 corners):",
        "",
        *alternatives_table("k2_alqr", ALQR_ALTERNATIVES),
        "",
    ]


def mmpc_section() -> list[str]:
    """What changed in k2_mmpc."""
    return [
        "## What changed in k2_mmpc",
        "",
        "The thesis's bank predicted with three fixed region models and one output "
        "disturbance each: it failed on every single-model valve at 25 % and 50 % (the "
        "three-region models' gains are 3 to 9 times the single model's), and on the "
        "three-region valve wherever a delay, a lag or a drifted gain made the fixed model "
        "wrong. k2_mmpc now takes its model from the same front end as the others, and keeps "
        "of the thesis the switch (its thresholds and hysteresis) and the 11 controllers: "
        "each of 1-10 has its own slew bound `dw_max_ma_k` (the thesis's per-controller "
        "Δw_min) on k2_cmpc's QP, whose weights and reference trajectory they share, and 11 "
        "is the release. By default every slew bound is k2_cmpc's, so k2_mmpc sends "
        "k2_cmpc's commands (the same rates above); `docs/mmpc.md` (`make mmpc`) has the "
        "campaign of the scheduled slew bounds tried against it.",
        "",
    ]
