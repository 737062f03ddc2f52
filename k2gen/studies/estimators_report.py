"""``make study``: runs the estimator study and writes docs/estimators.md with its plots."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from k2gen.actuator.model import LIMITS  # noqa: E402
from k2gen.controllers.estimator_options import ESTIMATORS  # noqa: E402
from k2gen.sil.report import StepRow  # noqa: E402
from k2gen.sil.suite import SuiteResult, run_sil_suite  # noqa: E402
from k2gen.studies.bench import BENCH_STEPS, per_step  # noqa: E402
from k2gen.studies.estimators import (  # noqa: E402
    NOISE,
    PREFIXES,
    THESIS_VARIANTS,
    DataSet,
    EstimatorTrace,
    data_sets,
    run_estimator,
)

#: the plants of the closed-loop table, in its order
CLOSED_LOOP_PLANTS = ("single", "three-region", "single perturbed")


def _fmt(v: float, digits: int = 2) -> str:
    return "n/a" if math.isnan(v) else ("inf" if math.isinf(v) else f"{v:.{digits}f}")


def _plot(data: DataSet, traces: list[EstimatorTrace], path: Path) -> Path:
    t = np.arange(1, len(data.u_ma)) * LIMITS.ts_s
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    axes[0].plot(t, data.p_meas_bar[1:], color="0.5", lw=0.6)
    axes[0].set_ylabel("p meas [bar]")
    axes[1].plot(t, data.true_pole[1:], "k--", lw=1, label="true")
    axes[2].plot(t, data.true_gain[1:] * 1e3, "k--", lw=1, label="true")
    for tr in traces:
        axes[1].plot(t, tr.pole, lw=1, label=ESTIMATORS[tr.key].title)
        axes[2].plot(t, tr.gain * 1e3, lw=1, label=ESTIMATORS[tr.key].title)
    axes[1].set_ylabel("pole")
    axes[1].set_ylim(0.9, 1.01)
    axes[2].set_ylabel("gain [bar/A]")
    axes[2].set_xlabel("t [s]")
    axes[1].legend(fontsize=7, loc="lower right")
    axes[0].set_title(f"{data.name} on the {data.plant} plant, projected, default calibration",
                      fontsize=10)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80, metadata={"Software": None})
    plt.close(fig)
    return path


def _open_loop_rows(traces: list[EstimatorTrace]) -> list[str]:
    rows = ["| estimator | settings | projection | data | max pole | leaves unit circle "
            "| converged after s | RMS pole err % | RMS gain err % |",
            "|---|---|---|---|---|---|---|---|---|"]
    for tr in traces:
        rows.append(f"| {tr.key} | {tr.settings} | {'yes' if tr.projected else 'no'} "
                    f"| {tr.data} | {_fmt(tr.max_abs_pole, 4)} "
                    f"| {'**yes**' if tr.left_unit_circle else 'no'} "
                    f"| {_fmt(tr.convergence_s, 1)} | {_fmt(tr.rms_pole_err_pct)} "
                    f"| {_fmt(tr.rms_gain_err_pct)} |")
    return rows


def closed_loop_results() -> dict[str, SuiteResult]:
    """The SIL suite of every estimator's controller, by estimator key."""
    return {key: run_sil_suite(prefix) for key, prefix in PREFIXES.items()}


def _closed_loop_rows(results: dict[str, SuiteResult]) -> list[str]:
    rows = ["| controller | plant | 25 % ŝ / T_s / e_ss | 50 % ŝ / T_s / e_ss "
            "| 75 % ŝ / T_s / e_ss | ramp RMS % | stairs RMS % | fast ramp RMS % |",
            "|---|---|---|---|---|---|---|---|"]
    for key, result in results.items():
        prefix = PREFIXES[key]
        for plant in CLOSED_LOOP_PLANTS:
            steps = {r.level_pct: r.metrics for r in result.step_rows if r.plant == plant}
            track = {r.scenario: r.metrics for r in result.tracking_rows if r.plant == plant}
            cells = [f"{_fmt(m.overshoot_pct, 1)} / {_fmt(m.settle_ms, 0)} / "
                     f"{_fmt(m.ess_pct_pmax, 3)}" for m in (steps[25], steps[50], steps[75])]
            rows.append(f"| {prefix} ({key}) | {plant} | {' | '.join(cells)} "
                        f"| {track['ramp'].rms_pct_pmax:.2f} | {track['stairs'].rms_pct_pmax:.2f}"
                        f" | {track['fast ramp'].rms_pct_pmax:.2f} |")
    return rows


def closed_loop_spread(results: dict[str, SuiteResult]) -> dict[str, float]:
    """How much the estimator changes the closed loop, over every plant and step level.

    ``overshoot_pct`` and ``settle_ms``: the largest difference between the four
    controllers on one plant and level; ``max_overshoot_pct`` and ``max_ess_pct_pmax``: the
    worst of all their steps.
    """
    by_case: dict[tuple[str, int], list[StepRow]] = {}
    for result in results.values():
        for row in result.step_rows:
            if row.plant in CLOSED_LOOP_PLANTS:
                by_case.setdefault((row.plant, row.level_pct), []).append(row)

    def spread(values: list[float]) -> float:
        return max(values) - min(values)

    rows = [r for case in by_case.values() for r in case]
    return {
        "overshoot_pct": max(spread([r.metrics.overshoot_pct for r in case])
                             for case in by_case.values()),
        "settle_ms": max(spread([r.metrics.settle_ms for r in case])
                         for case in by_case.values()),
        "max_overshoot_pct": max(r.metrics.overshoot_pct for r in rows),
        "max_ess_pct_pmax": max(r.metrics.ess_pct_pmax for r in rows),
    }


def step_costs() -> dict[str, float]:
    """x86 instructions per generated step of every estimator's controller (callgrind)."""
    return {key: per_step(prefix, "gen", BENCH_STEPS) for key, prefix in PREFIXES.items()}


def best_on_steps(traces: list[EstimatorTrace]) -> dict[str, str]:
    """Per plant, the estimator with the smallest RMS gain error on the steps (projected)."""
    best: dict[str, EstimatorTrace] = {}
    for tr in traces:
        if tr.projected and tr.data.startswith("steps ") and not math.isnan(tr.rms_gain_err_pct):
            plant = tr.data[len("steps ("):-1]
            if plant not in best or tr.rms_gain_err_pct < best[plant].rms_gain_err_pct:
                best[plant] = tr
    return {plant: tr.key for plant, tr in best.items()}


def _leaving_settings(variants: list[EstimatorTrace], key: str) -> str:
    """The thesis settings of ``key`` under which the pole left the unit circle at least once."""
    seen = [t.settings.replace(", est_deadband_bar=0", "") for t in variants
            if t.key == key and t.left_unit_circle]
    return "; ".join(dict.fromkeys(seen)) or "none"


def run_study(doc: Path, img_dir: Path) -> str:
    """Run everything, write the markdown and the plots, return the markdown."""
    sets = data_sets()
    ours, variants, plots = [], [], []
    for data in sets:
        projected = [run_estimator(k, data, True) for k in ESTIMATORS]
        ours += projected + [run_estimator(k, data, False) for k in ESTIMATORS]
        name = f"estimators_{data.name}_{data.plant}".replace(" ", "_")
        plots.append(_plot(data, projected, img_dir / f"{name}.png"))
    for key, settings in THESIS_VARIANTS.items():
        for s in settings:
            for data in sets:
                variants.append(run_estimator(key, data, False, {**s, "est_deadband_bar": 0.0}))
    left_ours = {k: sum(t.left_unit_circle for t in ours if t.key == k and not t.projected)
                 for k in ESTIMATORS}
    left_thesis = {k: sum(t.left_unit_circle for t in variants if t.key == k) for k in ESTIMATORS}
    n_sets = len(sets)
    results = closed_loop_results()
    spread = closed_loop_spread(results)
    cost = step_costs()
    best = best_on_steps(ours)
    eps_thesis = THESIS_VARIANTS["ng"][0]["eps_norm"]
    eps_ours = next(f.default for f in ESTIMATORS["ng"].fields if f.name == "eps_norm")
    cheapest = min(cost, key=cost.get)
    covariance = [k for k in ESTIMATORS if ESTIMATORS[k].has_covariance]
    cov_ratio = max(cost[k] for k in covariance) / cost["ng"]
    text = "\n".join([
        "# Estimator study",
        "",
        "Reproduce with `make study` (this page and `docs/img/estimators_*.png`). The four "
        "estimators of thesis section 4.2 run open loop on identification data like the two "
        "CRF data sets: a slow current ramp (10 s up, 10 s down) and a sequence of current "
        "steps (0.5 s each), applied to both reference plants with "
        f"{NOISE.noise_sigma_bar:g} bar of measurement "
        "noise. Each starts from the identified single model; the regressor uses the "
        "calibrated dead zone. 'Converged' = pole within 2 % and gain within 5 % for the rest "
        "of the run; RMS errors are over the second half where the valve is open; "
        "'leaves unit circle' is the thesis's criterion (4.20): |pole| ≥ 1 (or not finite).",
        "",
        "## Our calibrations (with the dead band of the controllers)",
        "",
        *_open_loop_rows(ours),
        "",
        *[f"![{p.stem}](img/{p.name})" for p in plots],
        "",
        "## The settings the thesis compares (figures 25-33), no projection, no dead band",
        "",
        *_open_loop_rows(variants),
        "",
        "## Closed loop of each controller (ŝ %, T_s ms, e_ss % P_max)",
        "",
        *_closed_loop_rows(results),
        "",
        "## Do we agree with the thesis?",
        "",
        f"Without projection, at the thesis's own settings, the estimated pole leaves the unit "
        f"circle in {left_thesis['kf']} of {3 * n_sets} Kalman-filter runs "
        f"({_leaving_settings(variants, 'kf')}) and {left_thesis['ff']} of {3 * n_sets} "
        f"forgetting-factor runs ({_leaving_settings(variants, 'ff')}), as the thesis reports "
        f"for these estimators; but also in {left_thesis['ng']} of {3 * n_sets} "
        f"normalized-gradient runs ({_leaving_settings(variants, 'ng')}), which the thesis did "
        f"not see. With our calibrations and no projection: NG {left_ours['ng']}, "
        f"UG {left_ours['ug']}, KF {left_ours['kf']}, FF {left_ours['ff']} of {n_sets}. "
        "The normalized gradient divides by ‖ψ‖² + ε: where the regressor is small (valve "
        "closed, pressure near zero) sensor noise is amplified into large steps, and with a "
        f"small ε (the thesis leaves it unspecified; {eps_thesis:g} in the runs above) the pole "
        "is pushed out of the circle. So the thesis's reason for its choice (only the "
        "normalized gradient stays inside the unit circle) does not hold on these plants.",
        "",
        "With the safeguards every estimator needs anyway (projection into a box strictly "
        f"inside the unit circle, a dead band, ε = {eps_ours:g}, a bounded covariance for "
        "KF and FF), the four controllers, each with its shipped calibration (NG and FF "
        "with the quieter trajectory and move weight of docs/tuning.md §3 and the valve "
        "bank judging the base model not in use as identified, §2; UG and KF with those of "
        "before), differ in closed loop by this much: on the same "
        "plant and step their overshoot differs by at most "
        f"{spread['overshoot_pct']:.1f} points and the 5 % settling time by at most "
        f"{spread['settle_ms']:.0f} ms; the largest overshoot of any of them is "
        f"{spread['max_overshoot_pct']:.1f} % and the largest steady-state error "
        f"{spread['max_ess_pct_pmax']:.3f} % of P_max. On the step data the smallest "
        "RMS gain error is "
        + ", ".join(f"{ESTIMATORS[k].title} on the {plant} plant" for plant, k in best.items())
        + ". Generated steps, x86 instructions per step (callgrind, "
        f"{BENCH_STEPS} closed-loop steps as in `make bench`): "
        + ", ".join(f"{k.upper()} {cost[k]:.0f}" for k in ESTIMATORS)
        + f"; the cheapest is {cheapest.upper()}, and the covariance estimators cost at most "
        f"{cov_ratio:.2f}x the normalized gradient's. The thesis's choice, the normalized "
        "gradient, remains a sound one for the ECU because its step size does not depend on "
        "the operating point; how the controllers' laws are tuned is docs/tuning.md.",
        "",
    ])
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text(text, encoding="utf-8")
    return text
