"""``make mmpc``: docs/mmpc.md, the thesis's multi-MPC bank run exactly, beside Table 1."""

from __future__ import annotations

import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from k2gen.actuator.model import THREE_REGION_MODEL, time_optimal_rise_s  # noqa: E402
from k2gen.actuator.plant import Plant  # noqa: E402
from k2gen.controllers import catalogue, mmpc_table  # noqa: E402
from k2gen.sil.loop import Trajectory, run_closed_loop  # noqa: E402
from k2gen.sil.metrics import StepMetrics, step_metrics  # noqa: E402
from k2gen.sil.scenarios import STEP_LEVELS, step  # noqa: E402
from k2gen.studies.mmpc_bank import ExactBank  # noqa: E402
from k2gen.studies.mmpc_tuning import tuning_section  # noqa: E402

#: Table 1 of the thesis: overshoot %, rise ms, settling ms
THESIS_TABLE_1 = catalogue.THESIS_MULTI_MPC.steps
#: k2_mmpc_f32's budget on the Cortex-M4F (the catalogue's: k2_mmpc ships with one)
F32_BUDGET = catalogue.controller("k2_mmpc_f32").budget


def run_table_1(bank: ExactBank | None = None
                ) -> tuple[dict[int, tuple[StepMetrics, Trajectory, list[int]]], float]:
    """The three steps on the three-region plant; returns the runs and the wall time, s."""
    bank = bank or ExactBank()
    runs = {}
    t0 = time.perf_counter()
    for level in STEP_LEVELS:
        sc = step(level)
        tr = run_closed_loop(bank, Plant(THREE_REGION_MODEL), sc)
        runs[round(level * 100)] = (step_metrics(tr.p_bar, sc.steps[0], sc.ts_s,
                                                 THREE_REGION_MODEL.limits.p_max_bar),
                                    tr, list(bank.active_log))
    return runs, time.perf_counter() - t0


def plot_run(tr: Trajectory, active: list[int], path: Path, title: str) -> Path:
    """Pressure and reference, command, and the active controller over time."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True,
                             gridspec_kw={"height_ratios": [2, 1, 1]})
    axes[0].plot(tr.t_s, tr.r_bar, "k--", lw=1, label="reference")
    axes[0].plot(tr.t_s, tr.p_bar, lw=1.2, label="pressure")
    for bound in mmpc_table.REGION_BOUNDS_BAR:
        axes[0].axhline(bound, color="0.8", lw=0.8)
    axes[0].set_ylabel("bar")
    axes[0].legend(loc="lower right")
    axes[0].set_title(title)
    axes[1].plot(tr.t_s, tr.u_ma, lw=1)
    axes[1].set_ylabel("u, mA")
    axes[2].step(tr.t_s, active, where="post", lw=1.2, color="C3")
    axes[2].set_ylabel("active #")
    axes[2].set_yticks(range(1, 12))
    axes[2].set_xlabel("time, s")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _table_rows(runs, img_dir: Path, tag: str, title: str) -> list[str]:
    rows = []
    for level, (m, tr, active) in runs.items():
        plot_run(tr, active, img_dir / f"mmpc_{tag}_step{level}.png",
                 f"{title}, step to {level} % P_max")
        th = THESIS_TABLE_1[level]
        limit = time_optimal_rise_s(THREE_REGION_MODEL, level / 100 * 42.0) * 1e3
        used = " -> ".join(str(a) for i, a in enumerate(active) if i == 0 or a != active[i - 1])
        settle = "not settled" if np.isnan(m.settle_ms) else f"{m.settle_ms:.0f}"
        rows.append(f"| {level} | {m.overshoot_pct:.2f} / {m.rise_ms:.0f} / {settle} "
                    f"| {th[0]} / {th[1]:.0f} / {th[2]:.0f} | {m.ess_pct_pmax:.2f} | "
                    f"{limit:.0f} | {used} |")
    return rows


def mmpc_markdown(img_dir: Path) -> str:
    """The page; one plot per step and bank goes to ``img_dir``."""
    from k2gen.controllers import qp_stage

    runs, wall_s = run_table_1()
    rows = _table_rows(runs, img_dir, "thesis", "exact multi-MPC bank, thesis weights")
    retuned, _ = run_table_1(ExactBank(mmpc_table.RETUNED_BANK))
    retuned_rows = _table_rows(retuned, img_dir, "retuned", "exact multi-MPC bank, retuned")
    changed = [(a, b) for a, b in zip(mmpc_table.THESIS_BANK, mmpc_table.RETUNED_BANK,
                                      strict=True) if a != b]
    doc = mmpc_table.__doc__.split("\n\n", 1)[1]
    lines = [
        "# The thesis's multi-MPC (chapter 3): the exact bank", "",
        "Reproduce with `make mmpc` (this page and `docs/img/mmpc_*.png`). The bank is "
        "`k2gen/studies/mmpc_bank.py`: the 11 controllers of docs/requirements.md §5.2, each "
        "a condensed QP over its full horizon (Hp = Hc = 150, 20 for the 10th) in the "
        "increments of the virtual input, solved exactly by DAQP every sample; the table and "
        "the switch are `k2gen/controllers/mmpc_table.py`.", "",
        "## The thesis's two objections, measured", "",
        f"- *The simulation took about 24 hours*: the exact bank below (11 QPs of up to 151 "
        f"variables, every sample, solved by DAQP) runs the whole of Table 1 in "
        f"**{wall_s:.1f} s** on this machine.",
        "- *It can not be implemented on a real vehicle's hardware*: the generated `k2_mmpc` "
        "(below, the bank behind k2_ampc's valve bank) solves the active controller's QP in "
        f"a bounded number of operations (at most {qp_stage.N_ITERATIONS} dual active-set "
        "steps); `make ecu` runs its float32 twin on an emulated Cortex-M4F "
        "within a budget of "
        f"{F32_BUDGET.max_instructions_per_step:,} "
        "instructions per step (the measured mean and maximum are in `docs/ecu-report.md`): "
        f"about {F32_BUDGET.max_instructions_per_step / 168e3:.2f} ms of a 1 ms "
        "task at 168 MHz and one instruction per cycle.", "",
        "## How the thesis's text is read", "", doc.strip(), "",
        "## Table 1 reproduced (three-region plant, steps from 0)", "",
        "| step % P_max | bank: overshoot % / T_r ms / T_s ms | thesis Table 1 | e_ss % P_max "
        "| time-optimal T_r ms | controllers used |", "|---|---|---|---|---|---|", *rows, "",
        f"Wall time of the whole table on this machine: **{wall_s:.1f} s** (3 runs of 1 s "
        f"simulated, 3 x 1000 exact QP solves of up to 151 variables), against the thesis's "
        "about 24 hours.", "",
        "At 25 % the bank lands near Table 1 (overshoot within 0.2 points, faster rise). At "
        "50 % and 75 % it does not: the pressure passes 21 bar, the switch hands over to "
        "controller 10, and controller 10's printed weights (Q_p = 0.0415 on bar^2 against "
        "R = 6.73 on mA^2, over 20 samples) make its moves so small that the current above "
        "the target is taken back at about 0.01 mA per sample: the overshoot stays and the "
        "pressure does not settle within the run. The thesis's 581 ms rise at 75 % points the "
        "same way, a slow controller near the top. What the text leaves open and would change "
        "these rows: the sampling period (not given; 1 ms here), the MPC Toolbox's scale "
        "factors (with the weights on signals scaled by U_max and P_max instead, every step "
        "overshoots 17-37 %: Δw_min then limits a far more aggressive rise), the observer, "
        "and the switching logic, which the thesis does not state.", "",
        *[f"![step {lv} %](img/mmpc_thesis_step{lv}.png)" for lv in runs], "",
        "## A retuned bank that meets docs/requirements.md §3", "",
        "`RETUNED_BANK` in `k2gen/controllers/mmpc_table.py`, same switch, same horizons. "
        "Changed rows (thesis -> retuned, Q_p / R / dw_min):", "",
        *[f"- controller {a.number}: {a.q_p:g} / {a.r:g} / {a.dw_min_ma:g} -> {b.q_p:g} / "
          f"{b.r:g} / {b.dw_min_ma:g}" for a, b in changed], "",
        "| step % P_max | bank: overshoot % / T_r ms / T_s ms | thesis Table 1 | e_ss % P_max "
        "| time-optimal T_r ms | controllers used |", "|---|---|---|---|---|---|",
        *retuned_rows, "",
        *[f"![step {lv} %](img/mmpc_retuned_step{lv}.png)" for lv in retuned], "",
        *generated_section(retuned, img_dir), "",
    ]
    return "\n".join(lines)


def generated_section(exact_runs, img_dir: Path) -> list[str]:
    """The generated k2_mmpc on the Table 1 steps beside the exact bank, and its tuning."""
    from k2gen.controllers import mmpc, qp_stage
    from k2gen.native.ffi import CController
    from k2gen.sil.suite import recorded_outputs

    rows = []
    recorder = CController("k2_mmpc")  # recorded_outputs resets it for every run
    for level in STEP_LEVELS:
        sc = step(level)
        tr = run_closed_loop(CController("k2_mmpc"), Plant(THREE_REGION_MODEL), sc)
        lv = round(level * 100)
        m = step_metrics(tr.p_bar, sc.steps[0], sc.ts_s, THREE_REGION_MODEL.limits.p_max_bar)
        ex = exact_runs[lv][0]
        th = THESIS_TABLE_1[lv]
        active = [int(a) for a in
                  recorded_outputs(recorder, tr)[recorder.spec.measurement("active")]]
        used = " -> ".join(str(a) for i, a in enumerate(active) if i == 0 or a != active[i - 1])
        rows.append(f"| {lv} | {m.overshoot_pct:.2f} / {m.rise_ms:.0f} / {m.settle_ms:.0f} | "
                    f"{ex.overshoot_pct:.2f} / {ex.rise_ms:.0f} / {ex.settle_ms:.0f} | "
                    f"{th[0]} / {th[1]:.0f} / {th[2]:.0f} | {used} |")
        plot_run(tr, active, img_dir / f"mmpc_generated_step{lv}.png",
                 f"generated k2_mmpc, step to {lv} % P_max")
    budget = F32_BUDGET
    return [
        "## The generated multi-MPC, `k2_mmpc` (fixed-step C)", "",
        "The exact bank above predicts with three fixed region models, one output disturbance "
        "each. On the actuator envelope of docs/requirements.md §7 that is not enough: the "
        "generated form of this bank met the criterion on 26.09 % of the 28,328 campaign runs (the "
        "'before' of `docs/robustness.md`), overshooting on every single-model valve at 25 % "
        "and 50 % and wherever a delay, a lag or a drifted gain made its fixed model wrong.", "",
        f"`k2gen/controllers/mmpc.py` therefore keeps the thesis's structure, 11 controllers "
        f"handed over by the same switch (`mmpc_table.py`, with its hysteresis), and takes the "
        f"model from k2_ampc's front end: the valve bank's base model, delay and current lag, "
        f"the estimator's correction and the output bias, the pressure predicted through the "
        f"delay. The model is shared, so a hand-over is bumpless by construction. Each of "
        f"controllers 1-10 has its own slew bound `dw_max_ma_k`, the thesis's per-controller "
        f"Δw_min, on k2_cmpc's QP (Hp = {mmpc.HORIZONS.hp}, Hc = {mmpc.HORIZONS.hc}, "
        f"one slack), whose weights and reference trajectory the ten share, solved exactly "
        f"by dual active-set steps that end once it is solved (at most "
        f"{qp_stage.N_ITERATIONS}); controller 11 releases the clutch (valve closed at or "
        "below `r_open_bar`). Float64 C equals its CasADi reference bit for bit "
        "(`make sil-test`).", "",
        "### Table 1 steps (three-region plant)", "",
        "| step % P_max | generated: overshoot % / T_r ms / T_s ms | exact retuned bank | "
        "thesis Table 1 | controllers used |", "|---|---|---|---|---|", *rows, "",
        *tuning_section(), "",
        f"On target: `make ecu` runs k2_mmpc_f32 on the emulated Cortex-M4F; its budget is "
        f"{budget.max_instructions_per_step:,} instructions per step "
        "(`docs/ecu-report.md` has the measured figure).", "",
        *[f"![generated step {lv} %](img/mmpc_generated_step{lv}.png)" for lv in (25, 50, 75)],
    ]
