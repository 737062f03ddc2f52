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
from k2gen.sil.suite import run_sil_suite  # noqa: E402
from k2gen.studies.estimators import (  # noqa: E402
    PREFIXES,
    THESIS_VARIANTS,
    DataSet,
    EstimatorTrace,
    data_sets,
    run_estimator,
)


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


def _closed_loop_rows() -> list[str]:
    rows = ["| controller | plant | 25 % ŝ / T_s / e_ss | 50 % ŝ / T_s / e_ss "
            "| 75 % ŝ / T_s / e_ss | ramp RMS % | stairs RMS % | fast ramp RMS % |",
            "|---|---|---|---|---|---|---|---|"]
    for key, prefix in PREFIXES.items():
        result = run_sil_suite(prefix)
        for plant in ("single", "three-region", "single perturbed"):
            steps = {r.level_pct: r.metrics for r in result.step_rows if r.plant == plant}
            track = {r.scenario: r.metrics for r in result.tracking_rows if r.plant == plant}
            cells = [f"{_fmt(m.overshoot_pct, 1)} / {_fmt(m.settle_ms, 0)} / "
                     f"{_fmt(m.ess_pct_pmax, 3)}" for m in (steps[25], steps[50], steps[75])]
            rows.append(f"| {prefix} ({key}) | {plant} | {' | '.join(cells)} "
                        f"| {track['ramp'].rms_pct_pmax:.2f} | {track['stairs'].rms_pct_pmax:.2f}"
                        f" | {track['fast ramp'].rms_pct_pmax:.2f} |")
    return rows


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
    text = "\n".join([
        "# Estimator study",
        "",
        "Reproduce with `make study` (this page and `docs/img/estimators_*.png`). The four "
        "estimators of thesis section 4.2 run open loop on identification data like the two "
        "CRF data sets: a slow current ramp (10 s up, 10 s down) and a sequence of current "
        "steps (0.5 s each), applied to both reference plants with 0.05 bar of measurement "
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
        *_closed_loop_rows(),
        "",
        "## Do we agree with the thesis?",
        "",
        f"Without projection, at the thesis's own settings, the estimated pole leaves the unit "
        f"circle in {left_thesis['kf']} of {3 * n_sets} Kalman-filter runs and "
        f"{left_thesis['ff']} of {3 * n_sets} forgetting-factor runs, as the thesis reports "
        f"(large R1, λ = 0.98); but also in {left_thesis['ng']} of {3 * n_sets} "
        f"normalized-gradient runs, which the thesis did not see. With our calibrations and "
        f"no projection: NG {left_ours['ng']}, UG {left_ours['ug']}, KF {left_ours['kf']}, "
        f"FF {left_ours['ff']} of {n_sets}. The normalized gradient divides by ‖ψ‖² + ε: "
        "where the regressor is small (valve closed, pressure near zero) sensor noise is "
        "amplified into large steps, and with a small ε (the thesis leaves it unspecified; "
        "1e-6 here before) the pole is pushed out of the circle. So the thesis's reason for "
        "its choice — only the normalized gradient stays inside the unit circle — does not "
        "hold on these plants. Its choice is still a good one for the ECU, for other "
        "reasons: it is the cheapest update with a step size that does not depend on the "
        "operating point, and with the safeguards every estimator needs anyway (projection "
        "into a box strictly inside the unit circle, a dead band, ε = 0.01, a bounded "
        "covariance for KF and FF) all four meet the same closed-loop requirements, as the "
        "table above shows. The closed loop depends far less on the estimator than on the law "
        "(R and the integral action), which is what made the thesis settings fail "
        "(docs/tuning.md). The covariance estimators identify best on rich data (steps) at "
        "about 1.5x the instructions of the gradients (docs/bench.md).",
        "",
    ])
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text(text, encoding="utf-8")
    return text
