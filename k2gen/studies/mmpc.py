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
from k2gen.budgets import BUDGETS  # noqa: E402
from k2gen.controllers import mmpc_table  # noqa: E402
from k2gen.controllers.mmpc_bank import ExactBank  # noqa: E402
from k2gen.sil.loop import Trajectory, run_closed_loop  # noqa: E402
from k2gen.sil.metrics import StepMetrics, step_metrics  # noqa: E402
from k2gen.sil.scenarios import STEP_LEVELS, step  # noqa: E402

#: Table 1 of the thesis: overshoot %, rise ms, settling ms
THESIS_TABLE_1 = {25: (4.7, 111.0, 111.0), 50: (3.19, 192.0, 192.0), 75: (2.7, 581.0, 581.0)}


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
        "`k2gen/controllers/mmpc_bank.py`: the 11 controllers of SPEC.md section 5.2, each "
        "a condensed QP over its full horizon (Hp = Hc = 150, 20 for the 10th) in the "
        "increments of the virtual input, solved exactly by DAQP every sample; the table and "
        "the switch are `k2gen/controllers/mmpc_table.py`.", "",
        "## The thesis's two objections, measured", "",
        f"- *The simulation took about 24 hours*: the exact bank below (11 QPs of up to 151 "
        f"variables, every sample, solved by DAQP) runs the whole of Table 1 in "
        f"**{wall_s:.1f} s** on this machine.",
        "- *It can not be implemented on a real vehicle's hardware*: the generated `k2_mmpc` "
        "(below) keeps every controller's estimate and solves the active QP in a fixed "
        "number of operations; `make ecu` runs its float32 twin on an emulated Cortex-M4F "
        "within a budget of "
        f"{BUDGETS['k2_mmpc_f32'].max_instructions_per_step:,} "
        "instructions per step (the measured mean and maximum are in `docs/ecu-report.md`): "
        "about 0.2 ms of a 1 ms task at 168 MHz.", "",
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
        "## A retuned bank that meets SPEC.md section 3", "",
        "`RETUNED_BANK` in `k2gen/controllers/mmpc_table.py`, same switch, same horizons. "
        "Changed rows (thesis -> retuned, Q_p / R / dw_min):", "",
        *[f"- controller {a.number}: {a.q_p:g} / {a.r:g} / {a.dw_min_ma:g} -> {b.q_p:g} / "
          f"{b.r:g} / {b.dw_min_ma:g}" for a, b in changed], "",
        "| step % P_max | bank: overshoot % / T_r ms / T_s ms | thesis Table 1 | e_ss % P_max "
        "| time-optimal T_r ms | controllers used |", "|---|---|---|---|---|---|",
        *retuned_rows, "",
        *[f"![step {lv} %](img/mmpc_retuned_step{lv}.png)" for lv in retuned], "",
        *ecu_form_section(retuned, img_dir), "",
    ]
    return "\n".join(lines)


def _blocks_rows(levels=(0.25, 0.5, 0.75)) -> list[str]:
    """Per block count: x86 instructions per step (callgrind) and the Table 1 metrics."""
    import tempfile

    from k2gen.codegen.write import all_files, write_tree
    from k2gen.controllers import mmpc
    from k2gen.controllers.reference import ReferenceController
    from k2gen.studies.bench import BENCH_STEPS, build_bench, per_step
    from k2gen.symbolic.blocked_mpc import Blocks

    rows = []
    for n in (1, 2, 3, 4, 5):
        spec = mmpc.make_spec("k2_mmpc", "double", n_blocks=n)
        with tempfile.TemporaryDirectory() as tmp:
            gen, build = Path(tmp) / "generated", Path(tmp) / "build"
            write_tree(gen, all_files(["k2_mmpc"], {"k2_mmpc": spec}))
            binary = build_bench("k2_mmpc", build, gen, "double")
            instructions = per_step("k2_mmpc", "gen", BENCH_STEPS, binary)
        cells = []
        for level in levels:
            sc = step(level)
            tr = run_closed_loop(ReferenceController("k2_mmpc", spec=spec),
                                 Plant(THREE_REGION_MODEL), sc)
            m = step_metrics(tr.p_bar, sc.steps[0], sc.ts_s, THREE_REGION_MODEL.limits.p_max_bar)
            cells.append(f"{m.overshoot_pct:.2f} / {m.rise_ms:.0f} / {m.settle_ms:.0f}")
        default = " (default)" if n == mmpc.N_BLOCKS else ""
        rows.append(f"| {n}{default} | {Blocks.spread(150, n).starts} | {instructions:,.0f} | "
                    + " | ".join(cells) + " |")
    return rows


def ecu_form_section(exact_runs, img_dir: Path) -> list[str]:
    """The generated k2_mmpc against the exact retuned bank, and the cost of the blocks."""
    from k2gen.controllers import mmpc
    from k2gen.native.ffi import CController
    from k2gen.sil.suite import closed_below_ma, effective_current, recorded_outputs

    generated, gen_wall_s = {}, 0.0
    rows, worst_ma = [], 0.0
    for level in STEP_LEVELS:
        sc = step(level)
        t0 = time.perf_counter()
        tr = run_closed_loop(CController("k2_mmpc"), Plant(THREE_REGION_MODEL), sc)
        gen_wall_s += time.perf_counter() - t0
        lv = round(level * 100)
        m = step_metrics(tr.p_bar, sc.steps[0], sc.ts_s, THREE_REGION_MODEL.limits.p_max_bar)
        generated[lv] = m
        ex, ex_tr, _ = exact_runs[lv]
        # the exact bank fed what the generated one measured: the difference of the commands
        bank = ExactBank(mmpc_table.RETUNED_BANK)
        bank.reset()
        u_exact = np.array([bank.step(float(pm), float(r))[0]
                            for pm, r in zip(tr.p_meas_bar, tr.r_bar, strict=True)])
        closed = closed_below_ma({})
        diff = float(np.max(np.abs(effective_current(u_exact, closed)
                                   - effective_current(tr.u_ma, closed))))
        worst_ma = max(worst_ma, diff)
        rows.append(f"| {lv} | {m.overshoot_pct:.2f} / {m.rise_ms:.0f} / {m.settle_ms:.0f} | "
                    f"{ex.overshoot_pct:.2f} / {ex.rise_ms:.0f} / {ex.settle_ms:.0f} | "
                    f"{m.overshoot_pct - ex.overshoot_pct:+.2f} pp / "
                    f"{100 * (m.rise_ms / ex.rise_ms - 1):+.1f} % / "
                    f"{100 * (m.settle_ms / ex.settle_ms - 1):+.1f} % | {diff:.2f} |")
        active = recorded_outputs(CController("k2_mmpc"), tr)["k2_mmpc_out_inst.active"]
        plot_run(tr, [int(a) for a in active], img_dir / f"mmpc_generated_step{lv}.png",
                 f"generated k2_mmpc, step to {lv} % P_max")
    budget = BUDGETS["k2_mmpc_f32"]
    return [
        "## The generated bank, `k2_mmpc` (fixed-step C)", "",
        f"`k2gen/controllers/mmpc.py`: every controller's estimate every sample, the switch, "
        f"and the active controller's QP over Hp = 150 (20 for controller 10) with "
        f"{mmpc.N_BLOCKS} blocked increments and one slack "
        "(`k2gen/symbolic/blocked_mpc.py`), solved by "
        f"{mmpc.N_ITERATIONS} interior-point iterations (k2_cmpc's solver), then the "
        "dead-zone inverse of the active model. Default calibration: the retuned bank; "
        "`--preset thesis` the thesis's. Float64 C equals its CasADi reference bit for bit "
        "(`make sil-test`), the float32 twin stays within a few hundredths of a mA of it.", "",
        "### Against the exact retuned bank (Table 1 steps, three-region plant)", "",
        "| step % P_max | generated: overshoot % / T_r ms / T_s ms | exact bank | difference "
        "(target 1 pp / 10 % / 10 %) | largest command difference, mA |",
        "|---|---|---|---|---|", *rows, "",
        "The command difference is the exact bank's command fed the same measurements and "
        "references, on the current above the smallest dead zone.", "",
        f"Wall time of the three generated runs (C through cffi): **{gen_wall_s:.2f} s**.",
        "", "### Blocks: cost and closed loop", "",
        "x86 instructions per step (`valgrind --tool=callgrind`, the `make bench` loop), and "
        "the Table 1 steps with the CasADi reference of each layout:", "",
        "| blocks | block starts (Hp = 150) | instr/step x86 | 25 % | 50 % | 75 % |",
        "|---|---|---|---|---|---|", *_blocks_rows(), "",
        "With held-input blocks (the input constant between starts) every layout rose 20-25 % "
        "faster than the exact bank: a block could then take the current down by only one "
        "`dw_min` step. Blocking the increments keeps the thesis's per-sample descent.", "",
        f"On target: `make ecu` runs k2_mmpc_f32 on the emulated Cortex-M4F; its budget is "
        f"{budget.max_instructions_per_step:,} instructions per step "
        "(`docs/ecu-report.md` has the measured figure), against the 60,000 asked.", "",
        *[f"![generated step {lv} %](img/mmpc_generated_step{lv}.png)" for lv in generated],
    ]
