"""The campaign's summary.md and PNG maps, from its results table."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pyarrow as pa  # noqa: E402

from k2gen.actuator.envelope import HYDRAULIC_RANGES, RANGES  # noqa: E402
from k2gen.actuator.plant import Perturbations  # noqa: E402
from k2gen.sil.metrics import SS_WINDOW_S  # noqa: E402

WORST = 10


def _columns(table: pa.Table) -> dict[str, np.ndarray]:
    return {name: table.column(name).to_numpy(zero_copy_only=False)
            for name in table.column_names}


def _badness(c: dict[str, np.ndarray]) -> np.ndarray:
    """How far a run is from passing: the worst of its ratios to the allowed values."""
    rise_lim = np.maximum(120.0, 1.5 * c["optimal_rise_ms"])
    settle_lim = np.maximum(120.0, 2.0 * c["optimal_t90_ms"])
    with np.errstate(invalid="ignore"):
        ratios = np.stack([c["overshoot_pct"] / 10.0, c["ess_pct_pmax"] / 0.5,
                           np.nan_to_num(c["rise_ms"] / rise_lim, nan=1e3),
                           np.nan_to_num(c["settle_ms"] / settle_lim, nan=1e3)])
    return np.max(ratios, axis=0)


def summary_markdown(table: pa.Table, title: str = "Campaign") -> str:
    """Pass rate per controller and level, and the worst runs with their parameters."""
    c = _columns(table)
    lines = [f"# {title}", "",
             "Pass criterion: docs/requirements.md §7 (overshoot <= 10 %, steady-state error "
             f"<= 0.5 % P_max over the last {SS_WINDOW_S * 1e3:.0f} ms, rise <= max(120 ms, "
             "1.5 x the time-optimal rise of the plant), settling <= max(120 ms, 2 x its time "
             "to 90 % at U_max)). A level the plant cannot hold at U_max with 5 % margin is out "
             "of reach: reported, not counted.", "",
             "Beside it, over the reachable runs: stable (docs/requirements.md §8: after "
             "settling, the true pressure's peak-to-peak within 6 sigma + one quantization step "
             "+ 0.2 bar; and back in the band within 120 ms of a leak change), quiet (§9: the "
             "hold's RMS of u(k) - u(k-1) within 5 mA at sigma <= 0.02 bar .. 10 mA at 0.05 "
             "bar), and all of them.", "",
             "| controller | level % | runs | out of reach | passed | pass rate % | stable % "
             "| quiet % | RMS du median / worst mA | all % |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for ctrl in sorted(set(c["controller"])):
        for level in sorted(set(c["level_pct"])):
            sel = (c["controller"] == ctrl) & (c["level_pct"] == level)
            reach = sel & c["reachable"]
            n_reach = max(int(np.sum(reach)), 1)
            n_pass = int(np.sum(c["passed"][reach]))
            rate = 100.0 * n_pass / n_reach
            extra = "| n/a | n/a | n/a | n/a"
            if "activity_ok" in c:  # tables from before §8 and §9 lack them
                du = c["du_rms_ma"][reach]
                stable = c["stable"][reach] & c["leak_ok"][reach]
                extra = (f"| {100.0 * np.mean(stable):.1f} "
                         f"| {100.0 * np.mean(c['activity_ok'][reach]):.1f} "
                         f"| {np.nanmedian(du):.1f} / {np.nanmax(du):.0f} "
                         f"| {100.0 * np.mean(c['passed_all'][reach]):.1f}") if len(du) else extra
            lines.append(f"| {ctrl} | {level} | {int(np.sum(sel))} | "
                         f"{int(np.sum(sel & ~c['reachable']))} | {n_pass} | {rate:.1f} "
                         f"{extra} |")
    bad = _badness(c)
    bad[~c["reachable"]] = -np.inf
    worst = np.argsort(-bad, kind="stable")[:WORST]
    lines += ["", f"## The {WORST} worst runs", "",
              "Each line's JSON is the plant: `python -m k2gen sil --controllers <controller> "
              "--plant '<JSON>'` runs the SIL on it (1 s steps instead of the campaign's "
              "1.5 s).", "",
              "| controller | level % | overshoot % | rise ms | settle ms | e_ss % | plant |",
              "|---|---|---|---|---|---|---|"]
    for i in worst:
        pert = {name: float(c[name][i]) for name, _, _ in RANGES}
        default = Perturbations()
        pert.update({name: float(c[name][i]) for name, _, _ in HYDRAULIC_RANGES
                     if name in c and float(c[name][i]) != getattr(default, name)})
        pert.update(delay_samples=int(c["delay_samples"][i]), seed=int(c["seed"][i]))
        plant = json.dumps({"base": str(c["base"][i]), "pert": pert}, sort_keys=True)
        lines.append(f"| {c['controller'][i]} | {c['level_pct'][i]} | "
                     f"{c['overshoot_pct'][i]:.1f} | {c['rise_ms'][i]:.0f} | "
                     f"{c['settle_ms'][i]:.0f} | {c['ess_pct_pmax'][i]:.3f} | `{plant}` |")
    return "\n".join(lines) + "\n"


def _rate_map(ax, x, y, ok, xbins, ybins, xlabel, ylabel, title) -> None:
    total, _, _ = np.histogram2d(x, y, bins=[xbins, ybins])
    good, _, _ = np.histogram2d(x[ok], y[ok], bins=[xbins, ybins])
    with np.errstate(invalid="ignore"):
        rate = 100.0 * good / total
    mesh = ax.pcolormesh(xbins, ybins, rate.T, vmin=0, vmax=100, cmap="RdYlGn")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    return mesh


def plot_maps(table: pa.Table, out_dir: Path) -> list[Path]:
    """One PNG per controller: pass-rate maps and the distributions of the metrics.

    Pass rate over delay x lag and over gain x time constant; overshoot and settling time;
    where the controller chatters (docs/requirements.md §9's verdict over noise x delay, and the
    hold's RMS command change against its limit), when the table has them.
    """
    c = _columns(table)
    paths = []
    activity = "activity_ok" in c
    for ctrl in sorted(set(c["controller"])):
        sel = (c["controller"] == ctrl) & c["reachable"]
        ok = c["passed"][sel]
        fig, axes = plt.subplots(3 if activity else 2, 2, figsize=(10, 12 if activity else 8))
        _rate_map(axes[0, 0], c["delay_samples"][sel] + 0.0, c["current_lag_s"][sel] * 1e3, ok,
                  np.arange(-0.5, 4.0, 1.0), np.linspace(0, 5, 6), "delay, samples",
                  "current lag, ms", "pass rate %: delay x lag")
        mesh = _rate_map(axes[0, 1], c["gain_factor"][sel], c["time_constant_factor"][sel], ok,
                         np.linspace(0.7, 1.3, 7), np.linspace(0.7, 1.3, 7), "gain factor",
                         "time-constant factor", "pass rate %: gain x time constant")
        fig.colorbar(mesh, ax=axes[0, :].tolist(), label="pass rate %")
        axes[1, 0].hist(np.minimum(c["overshoot_pct"][sel], 50.0), bins=50)
        axes[1, 0].axvline(10.0, color="k", ls="--")
        axes[1, 0].set_xlabel("overshoot %, clipped at 50")
        settle = np.nan_to_num(c["settle_ms"][sel], nan=1500.0)
        axes[1, 1].hist(np.minimum(settle, 1500.0), bins=50)
        axes[1, 1].axvline(120.0, color="k", ls="--")
        axes[1, 1].set_xlabel("settling ms (never: 1500)")
        if activity:
            _rate_map(axes[2, 0], c["noise_sigma_bar"][sel], c["delay_samples"][sel] + 0.0,
                      c["activity_ok"][sel], np.linspace(0, 0.05, 6), np.arange(-0.5, 4.0, 1.0),
                      "noise sigma, bar", "delay, samples", "quiet (§9) %: noise x delay")
            ratio = np.nan_to_num(c["du_rms_ma"][sel] / c["du_limit_ma"][sel], nan=10.0)
            axes[2, 1].hist(np.minimum(ratio, 10.0), bins=50)
            axes[2, 1].axvline(1.0, color="k", ls="--")
            axes[2, 1].set_xlabel("hold RMS du / its limit, clipped at 10")
        fig.suptitle(f"{ctrl}: {int(np.sum(ok))} of {int(np.sum(sel))} reachable runs pass")
        path = out_dir / f"{ctrl}_maps.png"
        out_dir.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=80)
        plt.close(fig)
        paths.append(path)
    return paths
