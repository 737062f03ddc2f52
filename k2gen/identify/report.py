"""How well a model simulates a log: the thesis's figures, residual whiteness, the static map.

Every figure is of the *simulation* (output) error: the model is driven by the log's current
alone, from the log's first pressure, and never sees another measurement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from k2gen.actuator.model import HammersteinModel  # noqa: E402
from k2gen.identify.logs import ActuatorLog  # noqa: E402
from k2gen.identify.simulate import simulate_model  # noqa: E402

ACF_LAGS = 20
#: a held current counts as a static point when held this long; its last 20 % are averaged
STATIC_HOLD_S = 0.1


@dataclass(frozen=True)
class FitFigures:
    """The figures of one model on one log.

    Attributes
    ----------
    source : str
        The log.
    nrmse_pct : float
        ``100 (1 - ||p - p_sim|| / ||p - mean(p)||)``.
    max_abs_error_pct_pmax : float
        Largest ``|p - p_sim|`` in % of P_max (the thesis's 5.625 % and 80.85 %).
    residual_acf : numpy.ndarray
        Normalised autocorrelation of ``p - p_sim`` at lags 1..20.
    acf_band : float
        The 95 % band of a white residual, ``1.96 / sqrt(N)``.
    static_u_ma, static_p_bar, static_model_bar : numpy.ndarray
        Held currents, the pressure measured at the end of each hold, the model's.

    """

    source: str
    nrmse_pct: float
    max_abs_error_pct_pmax: float
    residual_acf: np.ndarray
    acf_band: float
    static_u_ma: np.ndarray
    static_p_bar: np.ndarray
    static_model_bar: np.ndarray
    p_sim_bar: np.ndarray


def nrmse_pct(p_bar: np.ndarray, p_sim_bar: np.ndarray) -> float:
    """The fit figure of MATLAB's ``compare``: 100 % is perfect, 0 % is the mean."""
    spread = float(np.linalg.norm(p_bar - np.mean(p_bar)))
    return 100.0 * (1.0 - float(np.linalg.norm(p_bar - p_sim_bar)) / spread) if spread else 0.0


def _acf(e: np.ndarray, lags: int) -> np.ndarray:
    e = e - np.mean(e)
    r0 = float(e @ e)
    if r0 == 0.0:
        return np.zeros(lags)
    return np.array([float(e[:-k] @ e[k:]) / r0 for k in range(1, lags + 1)])


def _static_points(log: ActuatorLog, p_sim: np.ndarray) -> tuple[np.ndarray, ...]:
    hold = max(int(round(STATIC_HOLD_S / log.ts_s)), 5)
    edges = np.flatnonzero(np.diff(log.u_ma) != 0.0) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges, [len(log)]])
    u, pm, ps = [], [], []
    for a, b in zip(starts, ends, strict=True):
        if b - a >= hold:
            tail = slice(b - max((b - a) // 5, 1), b)
            u.append(log.u_ma[a])
            pm.append(float(np.mean(log.p_bar[tail])))
            ps.append(float(np.mean(p_sim[tail])))
    return np.array(u), np.array(pm), np.array(ps)


def fit_figures(model: HammersteinModel, log: ActuatorLog) -> FitFigures:
    """Simulate ``model`` on the current of ``log`` and measure the fit."""
    p_sim = simulate_model(model, log.u_ma, float(log.p_bar[0]))
    err = log.p_bar - p_sim
    su, sp, sm = _static_points(log, p_sim)
    return FitFigures(
        source=log.source, nrmse_pct=nrmse_pct(log.p_bar, p_sim),
        max_abs_error_pct_pmax=100.0 * float(np.max(np.abs(err))) / model.limits.p_max_bar,
        residual_acf=_acf(err, ACF_LAGS), acf_band=1.96 / math.sqrt(len(err)),
        static_u_ma=su, static_p_bar=sp, static_model_bar=sm, p_sim_bar=p_sim)


def plot_fit(model: HammersteinModel, log: ActuatorLog, fig_: FitFigures, path: Path) -> Path:
    """Measured against simulated pressure, the error, and the static map, in one PNG."""
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), gridspec_kw={"height_ratios": [3, 1.3, 2]})
    t = log.t_s - log.t_s[0]
    axes[0].plot(t, log.p_bar, lw=0.7, label="measured")
    axes[0].plot(t, fig_.p_sim_bar, lw=0.9, label=f"{model.name} (simulated)")
    axes[0].set_ylabel("pressure, bar")
    axes[0].set_title(f"{log.source}: fit {fig_.nrmse_pct:.1f} %, max error "
                      f"{fig_.max_abs_error_pct_pmax:.2f} % P_max")
    axes[0].legend(loc="upper right")
    axes[1].plot(t, log.p_bar - fig_.p_sim_bar, lw=0.6, color="C3")
    axes[1].set_ylabel("error, bar")
    axes[1].set_xlabel("time, s")
    u_axis = np.linspace(0.0, model.limits.u_max_ma, 400)
    axes[2].plot(u_axis, [static_pressure_bar(model, u) for u in u_axis], label="model")
    axes[2].plot(fig_.static_u_ma, fig_.static_p_bar, "o", ms=4, label="measured holds")
    axes[2].set_xlabel("current, mA")
    axes[2].set_ylabel("steady pressure, bar")
    axes[2].legend(loc="upper left")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def static_pressure_bar(model: HammersteinModel, u_ma: float) -> float:
    """Where the model settles for a constant current from rest (regions followed upwards)."""
    p = 0.0
    for reg in model.regions:
        p = reg.steady_pressure_bar(u_ma)
        if p < reg.p_upper_bar:
            return p
        # it would settle above this region: it passes into the next one
    return p


def figures_markdown(model: HammersteinModel, figures: list[tuple[str, FitFigures]]) -> str:
    """The table of figures per log, and the model."""
    lines = ["| log | role | fit (NRMSE) % | max abs error % P_max | residual ACF max, lags "
             "1-20 (95 % band) |", "|---|---|---|---|---|"]
    for role, f in figures:
        lines.append(f"| {f.source} | {role} | {f.nrmse_pct:.2f} | "
                     f"{f.max_abs_error_pct_pmax:.3f} | {np.max(np.abs(f.residual_acf)):.3f} "
                     f"({f.acf_band:.3f}) |")
    lines += ["", f"Model `{model.name}`: Ts {model.limits.ts_s * 1e3:g} ms, delay "
              f"{model.delay_samples} samples, current lag {model.lag_s * 1e3:.3f} ms.", "",
              "| region | p upper, bar | dead zone, mA | pole | gain, bar/mA | steady gain, "
              "bar/mA | time constant, ms |", "|---|---|---|---|---|---|---|"]
    for k, r in enumerate(model.regions):
        tau_ms = -model.limits.ts_s / math.log(r.pole) * 1e3
        lines.append(f"| {k} | {r.p_upper_bar:.4g} | {r.u_dz_ma:.3f} | {r.pole:.6f} | "
                     f"{r.gain_bar_per_ma:.4e} | {r.gain_bar_per_ma / (1 - r.pole):.5f} | "
                     f"{tau_ms:.2f} |")
    for role, f in figures:
        if len(f.static_u_ma):
            lines += ["", f"Static map, {f.source} ({role}): held current -> measured / "
                      "simulated pressure at the end of the hold, bar", "",
                      "| u, mA | measured | model |", "|---|---|---|"]
            lines += [f"| {u:.1f} | {pm:.3f} | {ps:.3f} |" for u, pm, ps in
                      zip(f.static_u_ma, f.static_p_bar, f.static_model_bar, strict=True)]
    return "\n".join(lines) + "\n"
