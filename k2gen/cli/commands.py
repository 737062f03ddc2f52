"""The commands of ``python -m k2gen``: each parses nothing, runs one job, returns its exit code."""

from __future__ import annotations

import argparse
import math
import re
import sys
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from k2gen.controllers import get_spec
from k2gen.errors import K2GenError
from k2gen.native.build import GENERATED_DIR, build_dir_for, build_shared

if TYPE_CHECKING:  # the spec needs CasADi: not imported before the arguments are checked
    from k2gen.controllers.spec import ControllerSpec

#: sil: a run fails its verdict or differs from its reference; codegen-check, ecu: a check
EXIT_VERDICT = 1
EXIT_USAGE = 2
#: identify: the fit is below --min-fit (nothing written unless --force), or refused
#: (k2gen.errors.RefusedFitError: a time constant the log is too short to show)
EXIT_POOR_FIT = 3


def _parse_calibration(spec: ControllerSpec, pairs: list[str],
                       loaded: Mapping[str, Any] | None) -> dict[str, float]:
    values: dict[str, Any] = dict(loaded or {})
    for pair in pairs:
        name, sep, text = pair.partition("=")
        if not sep:
            raise K2GenError("--calib", "FIELD=NUMBER", pair)
        try:
            values[name] = float(text)
        except ValueError as exc:
            raise K2GenError(f"--calib {name}", "a number", text) from exc
    return spec.calibration(values)


def _parse_bands(text: str | None) -> tuple[float, ...]:
    if not text:
        return ()
    try:
        bands = tuple(float(x) for x in text.split(","))
    except ValueError:
        bands = (math.nan,)
    if not all(math.isfinite(b) for b in bands):
        raise K2GenError("--bands", "comma-separated pressures in bar, e.g. 5.25,21",
                         text)
    return bands


def _cmd_identify(args: argparse.Namespace) -> int:
    if args.regions is not None and args.bands:
        raise K2GenError("--regions with --bands", "one of them: --bands fixes the regions' "
                         "boundaries, --regions lets the fit choose them",
                         f"--regions {args.regions} --bands {args.bands}")
    bands = _parse_bands(args.bands)
    from k2gen.actuator.model import MODEL_NAME, MODEL_NAME_ALLOWED

    for log in (args.log, args.validate):  # a model written over its own log loses the log
        if log is not None and Path(args.out).resolve() == Path(log).resolve():
            raise K2GenError("--out", "another file than the logs read", args.out)
    name = args.name or Path(args.out).stem
    if not MODEL_NAME.fullmatch(name):
        raise K2GenError("--name" if args.name else "--name (default: the --out file's stem)",
                         MODEL_NAME_ALLOWED, name[:80])
    from k2gen.identify.logs import read_log

    names = {"time": args.time, "input": args.input, "output": args.output}
    # both logs read (and refused) before the fit's scipy is imported
    logs = [read_log(path, u_max_ma=args.u_max, **names)
            for path in (args.log, args.validate) if path is not None]
    from k2gen.identify.admissible import check_log, region_count

    # what the logs cannot identify is refused before the fit's scipy is imported too
    check_log(logs[0], region_count(args.regions or 1, bands), args.u_max, args.p_max)
    from k2gen.identify.fit import IdentifySettings
    from k2gen.identify.report import figures_markdown
    from k2gen.identify.run import run_identification, write_outputs

    out = Path(args.out)
    settings = IdentifySettings(regions=args.regions or 1, bands=bands,
                                u_max_ma=args.u_max, p_max_bar=args.p_max,
                                name=name,
                                max_delay_samples=args.max_delay)
    result = run_identification(logs[0], logs[1] if len(logs) > 1 else None, settings, names)
    print(figures_markdown(result.model, result.figures))
    judged = result.judged
    if judged.nrmse_pct < args.min_fit and not args.force:
        print(f"k2gen: identify: fit {judged.nrmse_pct:.1f} % on {judged.source} is below "
              f"--min-fit {args.min_fit:g} %: nothing written (--force writes it anyway)",
              file=sys.stderr)
        return EXIT_POOR_FIT
    write_outputs(result, out, Path(args.report) if args.report else None)
    print(f"k2gen: wrote {out}" + (f" and the report in {args.report}" if args.report else ""))
    return 0


def _for_the_valve(model_path: str, prefixes: list[str], defaulted: bool) -> list[str]:
    """The controllers that apply to the valve of ``model_path``.

    When the user named none, those that do not apply (the multi-model bank on a valve
    without three regions) are left out with a note; a named one is an error instead.
    """
    from k2gen.actuator.model import read_model_file
    from k2gen.controllers.for_model import applicable

    model = read_model_file(model_path)
    if not defaulted:
        return prefixes
    kept = [p for p in prefixes if applicable(p, model)]
    if len(kept) != len(prefixes):
        print(f"k2gen: {', '.join(sorted(set(prefixes) - set(kept)))} left out: "
              f"{Path(model_path).name} has {len(model.regions)} region(s), the multi-model "
              "bank needs 3", file=sys.stderr)
    return kept


def _cmd_codegen(args: argparse.Namespace) -> int:
    from k2gen.codegen.write import all_files, write_tree

    if args.model and args.out == str(GENERATED_DIR):
        raise K2GenError("--out", "a folder other than generated/ with --model (generated/ "
                         "holds the built-in controllers)", args.out)
    from k2gen.codegen.options import CodegenOptions

    options = CodegenOptions(calib_symbol=args.calib_symbol, big_endian=args.big_endian)
    out = Path(args.out)
    specs = None
    extra = {}
    if args.model:
        from k2gen.controllers.for_model import specs_for_model_file

        args.controllers = _for_the_valve(args.model, args.controllers, args.all_controllers)
        model, specs = specs_for_model_file(args.model, args.controllers)
        extra["model"] = model
    files = all_files(args.controllers, specs, options, **extra)
    write_tree(out, files)
    print(f"k2gen: wrote {len(files)} files to {out}")
    return 0


def _cmd_codegen_check(args: argparse.Namespace) -> int:
    from k2gen.codegen.write import all_files, diff_dirs, write_tree

    if not Path(args.out).is_dir():  # nothing to compare: a usage error, not a stale tree
        raise K2GenError("--out", "a folder written by k2gen codegen", args.out)
    files = all_files(args.controllers)
    with tempfile.TemporaryDirectory() as tmp:
        write_tree(Path(tmp), files)
        differing = diff_dirs(Path(tmp), Path(args.out))
    if differing:
        print(f"k2gen: {args.out} differs from a fresh codegen in: " + ", ".join(differing),
              file=sys.stderr)
        return 1
    print(f"k2gen: {args.out} is up to date ({len(files)} files)")
    return 0


def _cmd_build(args: argparse.Namespace) -> int:
    generated = Path(args.generated)
    for prefix in args.controllers:  # another folder than generated/ builds beside it
        try:
            built = build_shared(prefix, generated, build_dir_for(generated))
        except K2GenError as exc:  # a folder without the sources, or sources that fail
            if exc.field == "compiler":  # none on PATH: not the folder's fault
                raise
            raise exc.within("--generated ") from None
        print(f"k2gen: built {built}")
    return 0


def _plant_case(doc: Mapping[str, Any], model=None):
    """The plant of a campaign row: ``{"base": ..., "pert": {...}}`` (summary.md's JSON).

    ``base`` names a built-in model, or ``model`` (a ``--model`` file's) when given; the
    row's ``pert`` carries the campaign's own noise seed, so the run is the campaign's.
    """
    from k2gen.actuator.model import MODELS
    from k2gen.actuator.plant import Perturbations, Plant
    from k2gen.sil.suite import PlantCase

    bases = {model.name: model} if model is not None else MODELS
    allowed = ('JSON {"base": ' + " | ".join(f'"{b}"' for b in bases)
               + ', "pert": {Perturbations fields}} as a campaign\'s summary.md prints it'
               + (" (--model's valve)" if model is not None else ""))
    try:
        base, pert = bases[doc["base"]], Perturbations(**doc["pert"])
    except K2GenError as exc:  # a perturbation out of its range names its own field
        raise exc.within("--plant ") from None
    except (KeyError, TypeError, ValueError):
        raise K2GenError("--plant", allowed, doc) from None
    return PlantCase(f"{doc['base']} campaign plant", lambda: Plant(base, pert))


#: what a ``--model`` file's stem may hold in the name of its ``out/sil/<stem>`` folder
_SAFE_STEM = re.compile(r"[^A-Za-z0-9._-]+")


def sil_out_dir(out: str | None, model_path: str | None) -> Path:
    """``--out``, else ``out/sil`` or ``out/sil/<model file stem>`` (a safe file name)."""
    if out is not None:
        return Path(out)
    if model_path is None:
        return Path("out/sil")
    stem = _SAFE_STEM.sub("_", Path(model_path).stem).strip("._") or "model"
    return Path("out/sil") / stem[:64]


def _cmd_sil(args: argparse.Namespace) -> int:
    if (args.calib or args.calib_file) and len(args.controllers) != 1:
        raise K2GenError("--controllers", "exactly one controller with --calib or "
                         "--calib-file", " ".join(args.controllers))
    from k2gen.sil.suite import (
        HYDRAULIC_CASES,
        PLANT_CASES,
        Generated,
        failing_steps,
        generated_for_model,
        run_sil_suite,
        verdict_line,
    )

    generated, plants, model = Generated(), PLANT_CASES + HYDRAULIC_CASES, None
    if args.model:
        from k2gen.actuator.model import read_model_file

        model = read_model_file(args.model)
    if args.plant is not None:  # checked before anything is generated ('{}' too)
        plants = (_plant_case(args.plant, model),)
    specs = {}
    if args.model:
        args.controllers = _for_the_valve(args.model, args.controllers, args.all_controllers)
        generated, model_plants = generated_for_model(args.model, args.controllers)
        plants = plants if args.plant is not None else model_plants
    for prefix in args.controllers:  # every calibration checked before the first run
        specs[prefix] = generated.specs.get(prefix) or get_spec(prefix)
        _parse_calibration(specs[prefix], args.calib, args.calib_file)
    out_root = sil_out_dir(args.out, args.model)
    not_exact, rows, tracking = [], [], []
    for prefix in args.controllers:
        calibration = _parse_calibration(specs[prefix], args.calib, args.calib_file)
        out = out_root / prefix
        result = run_sil_suite(prefix, out, plant_cases=plants, calibration=calibration,
                               generated=generated,
                               mdf_dir=Path(args.mdf) / prefix if args.mdf else None,
                               thesis=model is None)
        print(result.report_md)
        print(f"k2gen: report and {len(result.plots)} plots in {out}"
              + (f", {len(result.mdf_files)} MDF4 files in {args.mdf}" if args.mdf else ""))
        not_exact += [f"{prefix}: {k}" for k, ok in result.bit_exact.items() if not ok]
        rows += result.step_rows
        tracking += result.tracking_rows
    from k2gen.sil.report import step_table, tracking_table

    rows.sort(key=lambda r: (r.plant, r.level_pct, r.controller))
    # the hydraulic plants' steps are judged and reported, not yet counted in the exit code:
    # no shipped controller is tuned for them yet (docs/requirements.md §8, issue 27)
    hydraulic = {c.name for c in HYDRAULIC_CASES}
    failed = [r for r in failing_steps(rows) if r.plant not in hydraulic]
    open_point = [r for r in failing_steps(rows) if r.plant in hydraulic]
    note = (f"Hydraulic plants (docs/requirements.md §8): {len(open_point)} step run(s) fail "
            "the verdict and are not counted in the exit code, the controllers not being tuned "
            "for these plants yet: " + "; ".join(f"{r.controller} on {r.plant} at "
                                                 f"{r.level_pct} %" for r in open_point)
            + ".\n\n") if open_point else ""
    summary = ("# SIL summary: every controller, every run\n\n## Steps from 0\n\n"
               + step_table(rows, thesis=model is None) + "\n" + verdict_line(rows) + "\n\n"
               + note + "## Ramps, stairs, step sequence (no verdict)\n\n"
               + tracking_table(sorted(tracking, key=lambda r: (r.plant, r.scenario,
                                                                r.controller))))
    out_root.mkdir(parents=True, exist_ok=True)
    (out_root / "summary.md").write_text(summary, encoding="utf-8")
    print(summary)
    code = 0
    if failed:
        print(f"k2gen sil: {len(failed)} run(s) fail the verdict: "
              + "; ".join(f"{r.controller} on {r.plant} at {r.level_pct} % ({r.verdict[6:]})"
                          for r in failed), file=sys.stderr)
        code = EXIT_VERDICT
    if not_exact:
        print(f"k2gen sil: float64 C differs from the reference in: {', '.join(not_exact)}",
              file=sys.stderr)
        code = EXIT_VERDICT
    print(f"k2gen: summary in {out_root / 'summary.md'}")
    return code


def _cmd_campaign(args: argparse.Namespace) -> int:
    from k2gen.campaign.report import plot_maps, summary_markdown
    from k2gen.campaign.run import run_campaign

    if args.scheduler:
        from k2gen.cli.checks import SCHEDULER_TIMEOUT_S, check_scheduler_reachable

        why = check_scheduler_reachable(args.scheduler)
        if why is not None:
            raise K2GenError("--scheduler", "a Dask scheduler that answers within "
                             f"{SCHEDULER_TIMEOUT_S:g} s ({why})", args.scheduler)
    out = Path(args.out)
    result = run_campaign(args.controllers, args.samples, args.seed, out,
                          scheduler=args.scheduler, workers=args.workers,
                          model_path=args.model, progress=not args.quiet,
                          soak_s=args.soak_s, envelope=args.envelope, engine=args.engine)
    import pyarrow.parquet as pq

    table = pq.read_table(result.results)
    text = summary_markdown(table, f"Campaign: {args.samples} samples, seed {args.seed}"
                            + ("" if args.envelope == "standard"
                               else f", envelope {args.envelope}"))
    if args.soak_s:
        from k2gen.campaign.soak import run_soak, soak_markdown

        text += "\n" + soak_markdown([run_soak(p, args.soak_s, args.seed)
                                      for p in args.controllers])
    (out / "summary.md").write_text(text, encoding="utf-8")
    maps = plot_maps(table, out)
    print(text)
    print(f"k2gen: {result.runs} runs in {result.results} ({result.computed_chunks} chunks "
          f"computed in {result.wall_s:.1f} s, {result.reused_chunks} kept), "
          f"{len(maps)} maps in {out}")
    return 0


def _cmd_ecu(args: argparse.Namespace) -> int:
    from k2gen.ecu.run import run_ecu

    result = run_ecu(args.controllers, Path(args.out))
    print(result.report_md)
    for failure in result.failures:
        print(f"k2gen: ecu: {failure}", file=sys.stderr)
    return 1 if result.failures else 0


def _cmd_study(args: argparse.Namespace) -> int:
    from k2gen.studies.estimators_report import run_study

    run_study(Path(args.out), Path(args.img))
    print(f"k2gen: estimator study written to {args.out}")
    return 0


#: ``make <page>``: subcommand -> (help, module and function that return the page, the page,
#: whether the function takes the image folder)
DOC_PAGES = {
    "cmpc-validation": ("k2_cmpc's QP solver against OSQP and DAQP",
                        "k2gen.studies.qp_validation:validation_markdown", "docs/cmpc.md", False),
    "identification": ("identify on logs of known valves",
                       "k2gen.studies.identification:identification_markdown",
                       "docs/identification.md", True),
    "mmpc": ("the thesis's multi-MPC bank, exact, beside Table 1, and k2_mmpc against it",
             "k2gen.studies.mmpc:mmpc_markdown", "docs/mmpc.md", True),
    "alqr-check": ("k2_alqr's Riccati solve against scipy's DARE",
                   "k2gen.studies.alqr_report:alqr_markdown", "docs/alqr.md", False),
    "campaign-doc": ("every shipped controller over the envelope, and the soak",
                     "k2gen.studies.campaign_doc:campaign_page", "docs/campaign.md", True),
    "robustness": ("the shipped controllers over the envelope, before and after the valve "
                   "bank, with the corners", "k2gen.studies.robustness:robustness_page",
                   "docs/robustness.md", True),
    "hydraulics": ("the shipped controllers on the clutch's hydraulics and their command "
                   "activity (docs/requirements.md §8, §9)",
                   "k2gen.studies.hydraulics:hydraulics_markdown", "docs/hydraulics.md", False),
}


def _write_page(path: Path, text: str) -> None:
    """A page to ``path``, its folder made if missing (``--out`` was checked as a file)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")


def _cmd_doc_page(args: argparse.Namespace) -> int:
    import importlib

    _, target, _, with_img = DOC_PAGES[args.command]
    module, function = target.split(":")
    page = getattr(importlib.import_module(module), function)
    text = page(Path(args.img)) if with_img else page()
    _write_page(Path(args.out), text)
    print(text)
    return 0


def _cmd_qp_bench(args: argparse.Namespace) -> int:
    from k2gen.studies.qp_bench import qp_bench_markdown, run_qp_bench

    text = qp_bench_markdown(run_qp_bench())
    _write_page(Path(args.out), text)
    print(text)
    return 0


def _cmd_readme(args: argparse.Namespace) -> int:
    from k2gen.studies.readme_table import write_readme_table

    try:
        write_readme_table(Path(args.out))
    except K2GenError as exc:  # the file given is not a README this can rewrite
        raise exc.within("--out ") from None
    print(f"k2gen: the controllers table of {args.out} rewritten from the catalogue")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from k2gen.studies.bench import run_bench

    print(run_bench(Path(args.out)))
    return 0
