"""The SIL suite behind ``make sil-test``: every plant x scenario, C against its reference."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from k2gen.actuator.model import (
    SINGLE_MODEL,
    THREE_REGION_MODEL,
    HammersteinModel,
    time_optimal_rise_s,
)
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.controllers import catalogue
from k2gen.controllers.reference import ReferenceController
from k2gen.controllers.spec import ControllerSpec
from k2gen.identify.logs import write_mdf
from k2gen.native.build import BUILD_DIR, GENERATED_DIR
from k2gen.native.ffi import CController
from k2gen.sil.criterion import plant_limits
from k2gen.sil.loop import Trajectory, run_closed_loop
from k2gen.sil.metrics import hold_metrics, leak_window, step_metrics, tracking_metrics
from k2gen.sil.report import StepRow, TrackingRow, plot_trajectory, step_table, tracking_table
from k2gen.sil.scenarios import Scenario, all_scenarios, step

#: the perturbed plant of the robustness requirement: noise, delay, current lag, dead zone off
PERTURBED = Perturbations(noise_sigma_bar=0.05, delay_samples=2, current_lag_s=3e-3,
                          dead_zone_factor=1.1, seed=1)


@dataclass(frozen=True)
class PlantCase:
    """A named plant configuration of the suite.

    ``levels``: run only the steps to these fractions of P_max on it (all scenarios: None).
    """

    name: str
    make: Callable[[], Plant]
    levels: tuple[float, ...] | None = None


PLANT_CASES = (
    PlantCase("single", lambda: Plant(SINGLE_MODEL)),
    PlantCase("three-region", lambda: Plant(THREE_REGION_MODEL)),
    PlantCase("single perturbed", lambda: Plant(SINGLE_MODEL, PERTURBED)),
)

#: sensor noise on the hydraulic plants: docs/requirements.md §9's lower bound, so each run's
#: command activity is measured where its limit is 5 mA
HYDRAULIC_NOISE_BAR = 0.02
#: one plant per effect of docs/requirements.md §8, at a hard end of its range, with one step:
#: (name, base model, the effect, step level)
HYDRAULIC_EFFECTS = (
    ("fill 40 mA*s", SINGLE_MODEL, {"fill_volume_ma_s": 40.0}, 0.25),
    ("dump x0.4", THREE_REGION_MODEL, {"dump_ratio": 0.4}, 0.5),
    ("flow 300 bar/s", THREE_REGION_MODEL, {"flow_limit_bar_per_s": 300.0}, 0.5),
    ("line 40 Hz z 0.3", THREE_REGION_MODEL, {"line_freq_hz": 40.0, "line_damping": 0.3},
     0.75),
    ("filter 5 ms", SINGLE_MODEL, {"sensor_filter_s": 5e-3}, 0.5),
    ("leak -20 % at 0.6 s", THREE_REGION_MODEL, {"leak_drop_frac": 0.2, "leak_time_s": 0.6},
     0.5),
)


def _hydraulic_case(name: str, model: HammersteinModel, effect: dict, level: float
                    ) -> PlantCase:
    pert = Perturbations(noise_sigma_bar=HYDRAULIC_NOISE_BAR, seed=27, **effect)
    return PlantCase(f"{model.name} + {name}", lambda: Plant(model, pert), (level,))


#: the plants of docs/requirements.md §8 that ``k2gen sil`` runs beside :data:`PLANT_CASES`
HYDRAULIC_CASES = tuple(_hydraulic_case(*e) for e in HYDRAULIC_EFFECTS)


def optimal_rise_ms(plant: Plant, p_target_bar: float) -> float:
    """10-90 % rise of ``plant``'s true pressure with the current at U_max from rest, ms.

    Every effect of the plant is in it (delay, lag, hydraulics); NaN when 90 % is not
    reached within 2 s.
    """
    plant.reset()
    u_max, ts = plant.model.limits.u_max_ma, plant.model.limits.ts_s
    k10 = None
    for k in range(int(round(2.0 / ts))):
        if k10 is None and plant.p_bar >= 0.1 * p_target_bar:
            k10 = k
        if plant.p_bar >= 0.9 * p_target_bar:
            return (k - k10) * ts * 1e3
        plant.step(u_max)
    return float("nan")


def model_plant_cases(model: HammersteinModel) -> tuple[PlantCase, ...]:
    """The plants of ``k2gen sil --model``: the model itself, and perturbed as above."""
    return (PlantCase(model.name, lambda: Plant(model)),
            PlantCase(f"{model.name} perturbed", lambda: Plant(model, PERTURBED)))


def recorded_outputs(controller: CController, traj: Trajectory) -> dict[str, np.ndarray]:
    """Every output field of ``controller`` over ``traj``, by its A2L measurement name.

    Each status bit is a channel of its own too (0 or 1), named as the A2L's MEASUREMENT
    of that bit (``<prefix>_out_inst.status.<BIT>``).
    """
    controller.reset()
    rows = []
    for pm, r in zip(traj.p_meas_bar, traj.r_bar, strict=True):
        controller.step(float(pm), float(r))
        rows.append(controller.outputs())
    spec = controller.spec
    out = {spec.measurement(name): np.array([row[name] for row in rows],
                                            dtype=np.uint32 if name == "status" else float)
           for name in rows[0]}
    word = spec.measurement("status")
    out.update({b.measurement(word): ((out[word] >> b.bit) & 1).astype(np.uint8)
                for b in spec.status_bits})
    return out


def write_run_mdf(path: Path, controller: CController, traj: Trajectory) -> Path:
    """One closed-loop run as MDF4, the controller's measurements by their A2L names.

    Beside them: the measured and the true pressure and the reference, in bar.
    """
    spec = controller.spec
    units = {spec.measurement(s.name): s.unit for s in spec.outputs}
    units[spec.measurement("u")] = "mA"
    channels = {"p_meas_bar": traj.p_meas_bar, "p_ref_bar": traj.r_bar, "p_bar": traj.p_bar,
                **recorded_outputs(controller, traj)}
    units.update(p_meas_bar="bar", p_ref_bar="bar", p_bar="bar")
    return write_mdf(path, traj.t_s, channels, units,
                     comment=f"k2gen SIL: {controller.spec.prefix} on {traj.plant}, "
                             f"{traj.scenario}")


def trajectories_identical(a: Trajectory, b: Trajectory) -> bool:
    """True when two runs agree bit for bit in pressure, command and status."""
    return (a.p_bar.tobytes() == b.p_bar.tobytes() and a.u_ma.tobytes() == b.u_ma.tobytes()
            and a.status.tobytes() == b.status.tobytes())


def effective_current(u_ma: np.ndarray, u_dz_ma: float) -> np.ndarray:
    """The part of the command above the calibrated dead zone, mA.

    Commands at or below the dead zone all leave the valve shut: 0 mA and 389 mA are
    the same to the clutch, so float32 and float64 are compared on this, not on ``u``.
    """
    return np.maximum(u_ma - u_dz_ma, 0.0)


def closed_below_ma(calibration: Mapping[str, float]) -> float:
    """The current below which the valve is shut: the calibrated dead zone.

    The multi-MPC has a dead zone per model (of the three-region valve), the valve bank of
    the adaptive controllers one per region of each base model: below the smallest, every
    model's valve is shut.
    """
    if "u_dz_ma" in calibration:
        return calibration["u_dz_ma"]
    bank = [v for k, v in calibration.items() if k.endswith("_u_dz_ma")]
    return min(bank) if bank else min(r.u_dz_ma for r in THREE_REGION_MODEL.regions)


def replay(controller: CController | ReferenceController, traj: Trajectory) -> np.ndarray:
    """Commands of ``controller`` fed the measurements and references of ``traj``."""
    controller.reset()
    return np.array([controller.step(float(pm), float(r))[0]
                     for pm, r in zip(traj.p_meas_bar, traj.r_bar, strict=True)])


@dataclass
class SuiteResult:
    """What the suite measured; ``report_md`` is the text written to disk."""

    step_rows: list[StepRow] = field(default_factory=list)
    #: whether the reports set the thesis's result beside the steps (not for a user's valve)
    thesis: bool = True
    tracking_rows: list[TrackingRow] = field(default_factory=list)
    bit_exact: dict[str, bool] = field(default_factory=dict)
    f32_max_dw_ma: dict[str, float] = field(default_factory=dict)
    plots: list[Path] = field(default_factory=list)
    mdf_files: list[Path] = field(default_factory=list)
    report_md: str = ""


def _record(result: SuiteResult, label: str, case: PlantCase, sc: Scenario, tr: Trajectory
            ) -> StepRow | None:
    """Judge a step run (its row, also returned) or measure the tracking of another."""
    plant = case.make()
    model_for_limit, pert = plant.model, plant.pert
    p_max = model_for_limit.limits.p_max_bar
    if sc.name.startswith("step "):
        seg = sc.steps[0]
        leak = leak_window(pert.leak_time_s, pert.leak_drop_frac, sc.ts_s)
        m = step_metrics(tr.p_bar, seg, sc.ts_s, p_max, exclude=leak)
        hold = hold_metrics(tr.p_bar, tr.u_ma, seg, sc.ts_s, m.settle_ms, exclude=leak)
        level = int(round(seg.to_bar / p_max * 100))
        # the hydraulic plants' limit is their own (fill, line and all); the others' is
        # the model's, as docs/requirements.md §2 defines it
        limit_ms = (optimal_rise_ms(plant, seg.to_bar) if pert.hydraulics
                    else time_optimal_rise_s(model_for_limit, seg.to_bar) * 1e3)
        # the verdict's bounds: the plant's own, every effect included (§7)
        row = StepRow(label, case.name, level, m, limit_ms, hold.du_rms_ma,
                      plant_limits(plant, seg.to_bar))
        result.step_rows.append(row)
        return row
    result.tracking_rows.append(
        TrackingRow(label, case.name, sc.name, tracking_metrics(tr.p_bar, tr.r_bar, tr.u_ma,
                                                           p_max)))
    return None


@dataclass(frozen=True)
class Generated:
    """Where the controllers come from: built-in ``generated/``, or a ``--model`` folder.

    ``specs`` are the specs a ``--model`` folder was generated from.
    """

    directory: Path = GENERATED_DIR
    specs: Mapping[str, ControllerSpec] = field(default_factory=dict)


def generated_for_model(model_path: str | Path, prefixes: Sequence[str]
                        ) -> tuple[Generated, tuple[PlantCase, ...]]:
    """Generate ``prefixes`` and their float32 twins for a model file, below ``build/``.

    Returns where they are, with their specs, and the plants of that model.
    """
    from k2gen.codegen.write import all_files, write_tree
    from k2gen.controllers.for_model import specs_for_model_file

    with_twins = [q for p in prefixes for q in catalogue.controller(p).architecture.prefixes]
    model, specs = specs_for_model_file(model_path, with_twins)
    directory = BUILD_DIR / f"model-{model.name}" / "generated"
    write_tree(directory, all_files(with_twins, specs))
    return Generated(directory, specs), model_plant_cases(model)


def run_sil_suite(prefix: str = "k2_ampc", out_dir: Path | None = None,
                  scenarios: Sequence[Scenario] | None = None,
                  plant_cases: Sequence[PlantCase] = PLANT_CASES,
                  calibration: Mapping[str, float] | None = None,
                  generated: Generated = Generated(), mdf_dir: Path | None = None,
                  thesis: bool = True) -> SuiteResult:
    """Closed loop of ``prefix`` (C) and its Python reference on every plant and scenario.

    The float64 C build must equal the reference bit for bit; the float32 twin is fed
    the same measurements and references and its largest command difference is kept.
    Writes ``report.md`` and one PNG per run into ``out_dir`` when given, and every run
    as an ``.mf4`` into ``mdf_dir``. Every step gets the verdict of docs/requirements.md §7
    (:mod:`k2gen.sil.criterion`); ``thesis`` False leaves the thesis's column out.
    """
    def controller(p: str) -> CController:
        return CController(p, calibration, generated.directory, generated.specs.get(p))

    c64, c32 = controller(prefix), controller(catalogue.controller(prefix).twin("float"))
    ref = ReferenceController(prefix, calibration, generated.specs.get(prefix))
    scenarios = list(scenarios or all_scenarios(c64.spec.limits))
    result = SuiteResult(thesis=thesis)
    u_dz = closed_below_ma(c64.calibration)
    for case in plant_cases:
        case_scenarios = (scenarios if case.levels is None else
                          [step(level, c64.spec.limits) for level in case.levels])
        for sc in case_scenarios:
            tr = run_closed_loop(c64, case.make(), sc)
            tr_ref = run_closed_loop(ref, case.make(), sc)
            key = f"{case.name} / {sc.name}"
            result.bit_exact[key] = trajectories_identical(tr, tr_ref)
            result.f32_max_dw_ma[key] = float(np.max(np.abs(
                effective_current(replay(c32, tr), u_dz) - effective_current(tr.u_ma, u_dz))))
            row = _record(result, prefix, case, sc, tr)
            name = f"{prefix}_{case.name}_{sc.name}".replace(" ", "_").replace("%", "pct")
            if mdf_dir is not None:
                result.mdf_files.append(write_run_mdf(mdf_dir / f"{name}.mf4", c64, tr))
            if out_dir is not None:
                result.plots.append(plot_trajectory(
                    tr, out_dir / f"{name}.png", f"{prefix} on {case.name}: {sc.name}",
                    step=sc.steps[0] if row is not None else None, row=row))
    result.report_md = suite_markdown(prefix, result)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "report.md").write_text(result.report_md, encoding="utf-8")
    return result


def failing_steps(rows: Sequence[StepRow]) -> list[StepRow]:
    """The step runs that fail the verdict (out-of-reach levels are not counted)."""
    return [r for r in rows if r.passed is False]


def verdict_line(rows: Sequence[StepRow]) -> str:
    """One sentence: how many judged steps pass, and which fail."""
    judged = [r for r in rows if r.passed is not None]
    failed = failing_steps(rows)
    text = f"Verdict: {len(judged) - len(failed)} of {len(judged)} judged steps pass"
    if len(judged) != len(rows):
        text += f" ({len(rows) - len(judged)} out of reach, not counted)"
    if failed:
        text += "; failing: " + "; ".join(f"{r.controller} on {r.plant} at {r.level_pct} %"
                                          for r in failed)
    return text + "."


def suite_markdown(prefix: str, result: SuiteResult) -> str:
    """The SIL report: step metrics, tracking metrics, bit-exactness and float32 deviation."""
    n_exact = sum(result.bit_exact.values())
    worst_key = max(result.f32_max_dw_ma, key=result.f32_max_dw_ma.get)
    lines = [
        f"# SIL report: {prefix}",
        "",
        "Closed loop of the generated C (float64) against the reference plants, with the "
        "Python reference (the same CasADi function) run alongside. Physical limit: "
        "10-90 % rise with u held at U_max (docs/requirements.md §2). Verdict: "
        "docs/requirements.md §7's criterion, the rise and settling bounds the plant's own "
        "(max(120 ms, 1.5 x its time-optimal rise), max(120 ms, 2 x its time to 90 % at "
        "U_max)), every effect of the plant included."
        + (" Thesis: the result of the same architecture (Table 4, adaptive MPC; Table 1, "
           "multi-MPC for the constrained MPC)." if result.thesis else ""),
        "The perturbed plant: noise sigma 0.05 bar, 2-sample delay, 3 ms current lag, "
        "dead zone +10 %. A plant named `+ effect` has one effect of the clutch's hydraulics "
        f"(docs/requirements.md §8) and {HYDRAULIC_NOISE_BAR} bar of noise; its time-optimal rise "
        "is its own. RMS du: the RMS of u(k) - u(k-1) over the hold after settling, mA "
        "(docs/requirements.md §9: <= 5 mA at sigma <= 0.02 bar, 10 mA at 0.05 bar).",
        "",
        "## Steps from 0",
        "",
        step_table(result.step_rows, thesis=result.thesis),
        verdict_line(result.step_rows),
        "",
        "## Ramps, stairs, step sequence",
        "",
        "Tracking errors over the whole run, reported without a verdict.",
        "",
        tracking_table(result.tracking_rows),
        "## Bit-exactness and float32",
        "",
        f"- float64 C equals the Python reference bit for bit in {n_exact} of "
        f"{len(result.bit_exact)} runs.",
        f"- float32 twin, fed the same inputs: largest difference of the current above the "
        f"dead zone {result.f32_max_dw_ma[worst_key]:.3g} mA ({worst_key}).",
        "",
    ]
    return "\n".join(lines)
