"""The ECU report: builds, sizes, stack, instructions on target, MISRA counts, A2L."""

from __future__ import annotations

import csv

from k2gen.budgets import Budget
from k2gen.codegen.context import state_bytes
from k2gen.controllers.catalogue import controller, get_spec
from k2gen.ecu.results import EcuResult
from k2gen.native.build import COMMON_FLAGS, CROSS_FLAGS, CROSS_TARGETS, REPO_ROOT, STRICT_FLAGS

#: the same figures measured before the calibration contract (issue 24) by make ecu at
#: commit 98e86cb: that code is gone, so they cannot be rerun; kept to show the cost
BEFORE_CONTRACT_CSV = REPO_ROOT / "docs" / "data" / "ecu_before_contract.csv"


def _yes(ok: bool) -> str:
    return "pass" if ok else "FAIL"


def _limit(budget: Budget | None, *attrs: str) -> str:
    if budget is None:
        return "(no budget: not measured yet)"
    return f"(≤ {' / '.join(str(getattr(budget, a)) for a in attrs)})"


def _contract_cost_table(result: EcuResult) -> list[str]:
    """What the calibration contract costs: today's figures beside those before it."""
    if not BEFORE_CONTRACT_CSV.is_file():
        return []
    with BEFORE_CONTRACT_CSV.open(encoding="utf-8") as f:
        before = {row["controller"]: row for row in csv.DictReader(f)}
    lines = ["", "## What the calibration contract costs", "",
             "Around the step the C reads the calibration once per sample into one of two "
             "slots of the state, checks it, goes on with the last valid one, and checks the "
             "state for NaN, infinities and entries out of range (the guide's *Calibration in "
             "the vehicle*). Before: the same figures at commit 98e86cb, kept in "
             "`docs/data/ecu_before_contract.csv`; now: this run. RAM is `sizeof` the state "
             "(two calibration copies, the command sent last, four 32-bit words).", "",
             "| controller | instr/step mean, before / now | code bytes, before / now "
             "| static stack, before / now | RAM per instance, before / now |",
             "|---|---|---|---|---|"]
    for c in result.controllers:
        old = before.get(c.prefix)
        if old is None or c.pil is None:
            continue
        lines.append(
            f"| {c.prefix} | {old['mean_instructions_per_step']} / "
            f"{c.pil.instructions_per_step:.0f} | {old['code_bytes']} / "
            f"{c.size['text'] + c.size['data']} | {old['static_stack_bytes']} / "
            f"{c.static_stack_bytes} | {old['ram_bytes']} / {state_bytes(get_spec(c.prefix))} |")
    return lines


def _baseline_table(result: EcuResult) -> list[str]:
    """Generated against hand-written (c_harness/k2_ampc_baseline.c), same PIL run."""
    rows = [c for c in result.controllers if c.baseline_pil is not None]
    lines = ["", "## Generated against hand-written, on target", "",
             "The hand-written twin of each adaptive MPC (`c_harness/k2_ampc_baseline.c`, one "
             "variant per estimator, as in `docs/bench.md`) runs the same recorded inputs on "
             "the same emulated core, built with the same flags. Target: generated / "
             "hand-written <= 1.2 in mean instructions per step. The generated step does the "
             "same work every sample; the hand-written one skips learning inside the dead "
             "band and prediction steps beyond the delay, so its maximum is further above its "
             "mean.", "",
             "| controller | target | generated mean / max | hand-written mean / max "
             "| ratio mean / max | baseline hash = host |",
             "|---|---|---|---|---|---|"]
    for c in rows:
        g, b = c.pil, c.baseline_pil
        assert g is not None and b is not None and c.baseline_ratio is not None
        lines.append(f"| {c.prefix} | {c.target} | {g.instructions_per_step:.0f} / "
                     f"{g.max_instructions_per_step:.0f} | {b.instructions_per_step:.0f} / "
                     f"{b.max_instructions_per_step:.0f} | {c.baseline_ratio:.2f} / "
                     f"{g.max_instructions_per_step / b.max_instructions_per_step:.2f} "
                     f"| {_yes(b.hash_matches)} |")
    return lines


def _calibration_table(result: EcuResult) -> list[str]:
    """Both calibration patterns and the integrator's self-test, on the emulated core."""
    lines = ["", "## Calibration and self-test on target", "",
             "Page switching: the committed A2L, its addresses filled from the PIL image by "
             "a2ltool (the MEMORY_SEGMENT from `nm`); every CHARACTERISTIC must lie in "
             "`<prefix>_calib_default` at its field's offset (`offsetof` from the same cross "
             "compiler) and the MEMORY_SEGMENT span it. RAM instance: the PIL image built "
             "with a RAM instance `k2_calib_ram` the step reads, the A2L generated with "
             "`--calib-symbol k2_calib_ram`, checked the same way; then QEMU's gdb stub "
             "(`gdb-multiarch`) writes the self-test's calibration change through its A2L "
             "address halfway through the run, as a calibration tool does over XCP: the "
             "output hash must change, to the hash of the same write made in C on the host. "
             "Self-test: the generated `test/<prefix>_selftest.c`, built bare-metal "
             "(`-D<PREFIX>_SELFTEST_NO_MAIN`), 0 = every group passed.", "",
             "| controller | page switching: CHARACTERISTICs in the default | RAM instance: "
             "in `k2_calib_ram` | write through the A2L address | hash unwritten -> written "
             "(host) | self-test |",
             "|---|---|---|---|---|---|"]
    for c in result.controllers:
        page, ram = c.page_addresses, c.ram_instance
        if page is None or ram is None:
            continue
        a = ram.addresses
        lines.append(
            f"| {c.prefix} | {page.characteristics} at 0x{page.base:X}, "
            f"{_yes(not page.findings)} | {a.characteristics} at 0x{a.base:X}, "
            f"{_yes(not a.findings)} | `{ram.field_name}` = {ram.value} at "
            f"0x{ram.address:X} | {ram.hash_unwritten} -> {ram.hash_written} "
            f"({ram.host_hash_written}) {_yes(ram.changes_behaviour)} "
            f"| {_yes(c.selftest == 0)} ({c.selftest}) |")
    return lines


def ecu_markdown(result: EcuResult) -> str:
    """The report text (deterministic: instruction counts come from the emulator)."""
    lines = [
        "# ECU report",
        "",
        "Written by `make ecu`. Instructions are counted on QEMU with `-icount shift=0` "
        "(SysTick, calibrated against a loop of known length): exact and repeatable. Stack: "
        "static = own frames from `-fstack-usage`/`-fcallgraph-info` (libm leaves not "
        "included), measured = stack painting over the PIL run (libm included).",
        "",
        f"Host strict builds: `{' '.join(COMMON_FLAGS + STRICT_FLAGS)}` "
        "(plus `-Wdouble-promotion` on the `_f32` twins), with gcc and clang.",
        "",
        "| controller | target | cross flags |",
        "|---|---|---|",
    ]
    for c in result.controllers:
        t = next(t for t in CROSS_TARGETS.values() if t.name == c.target)
        lines.append(f"| {c.prefix} | {c.target} (QEMU {t.qemu_machine}) "
                     f"| `{' '.join(COMMON_FLAGS + t.cpu_flags + CROSS_FLAGS)}` |")
    lines += ["", "## Results against the budgets", "",
              "| controller | strict gcc / clang / arm | symbols | recursion | code bytes "
              "| stack static / measured bytes | instr/step mean / max | PIL hash = host "
              "| A2L check / update | verdict |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for c in result.controllers:
        b = controller(c.prefix).budget
        builds = " / ".join(_yes(ok) for ok in c.strict_builds.values())
        p = c.pil
        assert p is not None and c.a2l_update is not None
        a2l_ok = not c.a2l_update.other_changes and not c.a2l_update.addresses_left_zero
        lines.append(
            f"| {c.prefix} | {builds} | {_yes(not c.symbol_findings)} | {_yes(not c.cycles)} "
            f"| {c.size['text'] + c.size['data']} {_limit(b, 'code_bytes')} "
            f"| {c.static_stack_bytes} / {p.controller_stack_bytes} {_limit(b, 'stack_bytes')} "
            f"| {p.instructions_per_step:.0f} / {p.max_instructions_per_step:.0f} "
            f"{_limit(b, 'mean_instructions_per_step', 'max_instructions_per_step')} "
            f"| {p.hash_hex} {_yes(p.hash_matches)} "
            f"| {_yes(c.a2l_check[0])} / {c.a2l_update.addresses_filled} addresses, "
            f"{_yes(a2l_ok)} | {'pass' if not c.failures else 'FAIL'} |")
    lines += _baseline_table(result)
    lines += _contract_cost_table(result)
    lines += _calibration_table(result)
    lines += ["", "Stack frames reached outside the controller (libm): "
              + ", ".join(sorted({e for c in result.controllers for e in c.stack_externals}))
              + ".", "", "## MISRA C:2012 (cppcheck addon)", "",
              "| rule | findings | deviated |", "|---|---|---|"]
    undeviated = {f.rule for f in result.misra.undeviated}
    for rule, count in result.misra.counts.items():
        lines.append(f"| {rule} | {count} | {'no' if rule in undeviated else 'yes'} |")
    lines += ["", "Deviations and their reasons: `c_harness/misra_deviations.toml`.", ""]
    if result.failures:
        lines += ["## Failures", "", *[f"- {f}" for f in result.failures], ""]
    return "\n".join(lines)
