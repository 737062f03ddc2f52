"""``make ecu``: every integrator check over every generated controller, and the report."""

from __future__ import annotations

import subprocess
from pathlib import Path

from k2gen.budgets import BASELINE_RATIO, Budget
from k2gen.codegen.options import DEFAULT_OPTIONS
from k2gen.controllers import catalogue, controller, get_spec
from k2gen.ecu import a2l, calibration, misra, pil, static_checks
from k2gen.ecu.report import ecu_markdown
from k2gen.ecu.results import ControllerResult, EcuResult
from k2gen.native.build import (
    BUILD_DIR,
    COMMON_FLAGS,
    CROSS_TARGETS,
    GENERATED_DIR,
    controller_sources,
    cross_compile,
    has_baseline,
    require_tool,
    strict_flags,
)

HOST_COMPILERS = (("gcc", "gcc"), ("clang", "clang"))


def _strict_host_build(cc: str, package: str, prefix: str, out_dir: Path) -> bool:
    real = get_spec(prefix).real
    for source in controller_sources(prefix):
        cmd = [require_tool(cc, package), *COMMON_FLAGS, *strict_flags(real), "-c",
               str(source), "-o", str(out_dir / f"{source.stem}.{cc}.o")]
        if subprocess.run(cmd, capture_output=True, text=True).returncode != 0:
            return False
    return True


def _check_budget(r: ControllerResult, budget: Budget | None) -> None:
    """Add a failure per budget exceeded (a controller without budgets has none yet)."""
    assert r.pil is not None
    if budget is None:
        return
    checks = [
        ("mean instructions per step", r.pil.instructions_per_step,
         budget.mean_instructions_per_step),
        ("max instructions per step", r.pil.max_instructions_per_step,
         budget.max_instructions_per_step),
        ("code bytes", r.size["text"] + r.size["data"], budget.code_bytes),
        ("stack bytes (measured)", r.pil.controller_stack_bytes, budget.stack_bytes),
        ("stack bytes (static)", r.static_stack_bytes, budget.stack_bytes),
    ]
    for what, got, limit in checks:
        if got > limit:
            r.failures.append(f"{what}: {got:.0f} > budget {limit}")


def _check_baseline(r: ControllerResult) -> None:
    assert r.baseline_pil is not None and r.baseline_ratio is not None
    if not r.baseline_pil.hash_matches:
        r.failures.append("hand-written baseline: PIL hash differs from its host build")
    if r.baseline_ratio > BASELINE_RATIO:
        r.failures.append(f"{r.baseline_ratio:.3f}x the hand-written step on target "
                          f"(> {BASELINE_RATIO})")


def check_controller(prefix: str, build_dir: Path = BUILD_DIR) -> ControllerResult:
    """Strict builds, cross build, symbols, call graph, size, PIL, A2L, budget."""
    real = get_spec(prefix).real
    out_dir = build_dir / "ecu" / prefix
    out_dir.mkdir(parents=True, exist_ok=True)
    r = ControllerResult(prefix, CROSS_TARGETS[real].name)
    for cc, package in HOST_COMPILERS:
        r.strict_builds[cc] = _strict_host_build(cc, package, prefix, out_dir)
    obj = cross_compile(prefix, real, out_dir / "cross")
    r.strict_builds["arm-none-eabi-gcc"] = True  # cross_compile uses the strict flags
    # the default calibration is an object of its own (<prefix>_calib.c), counted with the code
    calib_obj = obj.with_name(f"{prefix}_calib.o")
    r.symbol_findings = static_checks.symbol_findings(
        prefix, real, static_checks.symbols(obj) + static_checks.symbols(calib_obj))
    graph = static_checks.call_graph(obj.with_suffix(".ci"))
    r.cycles = graph.cycles()
    depths = [graph.worst_stack(f"{prefix}_{fn}") for fn in ("init", "step")]
    r.static_stack_bytes = max(d for d, _ in depths)
    r.stack_externals = sorted({e for _, ext in depths for e in ext})
    sizes = [static_checks.code_size(o) for o in (obj, calib_obj)]
    r.size = {key: sum(sz[key] for sz in sizes) for key in sizes[0]}
    r.pil = pil.run_pil(prefix, build_dir)
    if has_baseline(prefix):
        r.baseline_pil = pil.run_pil(prefix, build_dir, baseline=True)
        _check_baseline(r)
    a2l_file = GENERATED_DIR / prefix / f"{prefix}.a2l"
    r.a2l_check = a2l.strict_check(a2l_file)
    elf = build_dir / "pil" / prefix / f"{prefix}_{r.target}.elf"
    r.a2l_update = a2l.update_from_elf(a2l_file, elf, out_dir / f"{prefix}.updated.a2l",
                                       nm="arm-none-eabi-nm")
    # the calibration as a tool sees it: both patterns' addresses, a write through the RAM
    # instance's, and the integrator's self-test on the emulated core
    r.page_addresses = calibration.check_addresses(
        prefix, elf, DEFAULT_OPTIONS, calibration.cross_cc(prefix), "arm-none-eabi-nm",
        out_dir / "page")
    r.ram_instance = calibration.check_ram_instance(prefix, build_dir)
    r.selftest = pil.run_selftest(prefix, build_dir)

    r.failures += [f"strict build with {cc} failed" for cc, ok in r.strict_builds.items()
                   if not ok]
    r.failures += r.symbol_findings
    r.failures += [f"recursion: {' -> '.join(c)}" for c in r.cycles]
    if not r.pil.hash_matches:
        r.failures.append(f"PIL hash {r.pil.hash_hex} differs from host {r.pil.host_hash_hex}")
    if not r.a2l_check[0]:
        r.failures.append(f"a2ltool --strict --check: {r.a2l_check[1]}")
    if r.a2l_update.other_changes or r.a2l_update.addresses_left_zero:
        r.failures.append(f"A2L update changed more than addresses: {r.a2l_update}")
    r.failures += [f"page switching: {f}" for f in r.page_addresses.findings]
    r.failures += r.ram_instance.failures
    if r.selftest != 0:
        r.failures.append(f"self-test on {r.target}: group {r.selftest} failed")
    _check_budget(r, controller(prefix).budget)
    return r


def run_ecu(prefixes: list[str] | None = None, report_path: Path | None = None) -> EcuResult:
    """Run every check; write the report when ``report_path`` is given."""
    prefixes = prefixes or catalogue.prefixes()
    result = EcuResult([check_controller(p) for p in prefixes], misra.check_misra(prefixes))
    result.report_md = ecu_markdown(result)
    if report_path is not None:
        report_path.parent.mkdir(parents=True, exist_ok=True)
        report_path.write_text(result.report_md, encoding="utf-8")
    return result
