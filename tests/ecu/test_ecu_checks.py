"""make ecu: cross builds, PIL on QEMU, MISRA and A2L, on every generated controller; and the
checks themselves catch what they are for.

``make test`` checks one controller per architecture and real type and runs MISRA on one
controller; ``make check`` checks all of them and runs the whole gate (``run_ecu``, as
``make ecu`` does) over every controller."""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from k2gen.controllers import catalogue
from k2gen.ecu import a2l
from k2gen.ecu.misra import Deviation, Finding, load_deviations
from k2gen.ecu.results import ControllerResult
from k2gen.ecu.run import check_controller
from k2gen.ecu.static_checks import CallGraph, Symbol, call_graph, symbol_findings
from tests.conftest import need_tool, sample_prefixes, tiered

TOOLS = ("arm-none-eabi-gcc", "qemu-system-arm", "cppcheck", "clang")
PREFIXES = catalogue.prefixes()
#: the controller whose C cppcheck's MISRA addon reads in ``make test``
MISRA_SAMPLE = sample_prefixes()[0]


@pytest.fixture(scope="session")
def ecu_checked() -> dict[str, ControllerResult]:
    """``check_controller``'s result per prefix, each computed once per session."""
    for tool in TOOLS:
        need_tool(tool)
    return {}


def checked(cache: dict[str, ControllerResult], prefix: str) -> ControllerResult:
    if prefix not in cache:
        cache[prefix] = check_controller(prefix)
    return cache[prefix]


@pytest.mark.parametrize("prefix", tiered(PREFIXES))
def test_controller_passes_every_check(ecu_checked, prefix: str) -> None:
    c = checked(ecu_checked, prefix)
    assert c.prefix == prefix and c.failures == []


@pytest.mark.parametrize("prefix", tiered(PREFIXES))
def test_pil_hash_equals_host_and_counts_are_within_budget(ecu_checked, prefix: str) -> None:
    c, b = checked(ecu_checked, prefix), catalogue.controller(prefix).budget
    assert c.pil.hash_matches and c.pil.steps > 4000
    assert 100 < c.pil.instructions_per_step <= b.mean_instructions_per_step
    assert c.pil.max_instructions_per_step <= b.max_instructions_per_step
    assert 0 < c.pil.controller_stack_bytes <= b.stack_bytes


@pytest.mark.parametrize("prefix", tiered(PREFIXES))
def test_every_adaptive_mpc_is_within_1_2x_its_hand_written_twin_on_target(
        ecu_checked, prefix: str) -> None:
    c = checked(ecu_checked, prefix)
    # exactly the architectures the catalogue gives a hand-written twin have one on target
    assert (c.baseline_pil is not None) == (
        catalogue.controller(prefix).architecture.hand_written is not None)
    if c.baseline_pil is not None:
        assert c.baseline_pil.hash_matches and c.baseline_pil.steps == c.pil.steps
        assert c.baseline_ratio <= 1.2


@pytest.mark.parametrize("prefix", tiered(PREFIXES))
def test_float32_objects_have_no_double_helpers_and_nothing_is_recursive(
        ecu_checked, prefix: str) -> None:
    c = checked(ecu_checked, prefix)
    assert c.symbol_findings == [] and c.cycles == []
    assert c.size["data"] == 0 and c.size["bss"] == 0


@pytest.mark.parametrize("prefix", tiered(PREFIXES))
def test_a2l_is_strict_clean_and_the_update_fills_only_addresses(ecu_checked,
                                                                 prefix: str) -> None:
    c = checked(ecu_checked, prefix)
    assert c.a2l_check[0]
    assert c.a2l_update.other_changes == [] and c.a2l_update.addresses_left_zero == 0
    assert c.a2l_update.addresses_filled > 20


def _files_below(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}


def test_misra_findings_of_one_controller_are_all_deviated_and_counted(ecu_checked) -> None:
    from k2gen.ecu import misra
    from k2gen.ecu.report import ecu_markdown
    from k2gen.ecu.results import EcuResult
    from k2gen.native.build import GENERATED_DIR

    # cppcheck's addon files must not appear in generated/ while it runs (the golden test
    # of another worker reads the folder then): watched every 50 ms during the run
    folder = GENERATED_DIR / MISRA_SAMPLE
    committed, done = _files_below(folder), threading.Event()

    def watch() -> set[str]:
        seen: set[str] = set()
        while not done.wait(0.05):
            seen |= _files_below(folder) - committed
        return seen

    with ThreadPoolExecutor(max_workers=1) as pool:
        watcher = pool.submit(watch)
        try:
            result = misra.check_misra([MISRA_SAMPLE])
        finally:
            done.set()
        # the watcher's own failure is raised here; and nothing may stay after the run
        seen = watcher.result() | (_files_below(folder) - committed)
    assert seen == set()
    assert result.undeviated == []
    assert sum(result.counts.values()) > 0
    report = ecu_markdown(EcuResult([checked(ecu_checked, p) for p in sample_prefixes()],
                                    result))
    assert "| rule | findings | deviated |" in report
    assert "## Generated against hand-written, on target" in report


@pytest.mark.slow
def test_the_whole_gate_over_every_controller(ecu_checked, monkeypatch, tmp_path) -> None:
    """``run_ecu`` as ``make ecu`` runs it: every controller, MISRA on all of them, the
    report; the per-controller checks are the ones the tests above computed."""
    from k2gen.ecu import run

    monkeypatch.setattr(run, "check_controller", lambda p: checked(ecu_checked, p))
    ecu = run.run_ecu(report_path=tmp_path / "ecu-report.md")
    assert sorted(c.prefix for c in ecu.controllers) == PREFIXES
    assert ecu.failures == []
    assert ecu.misra.undeviated == [] and sum(ecu.misra.counts.values()) > 0
    assert "| rule | findings | deviated |" in ecu.report_md
    assert "## Generated against hand-written, on target" in ecu.report_md
    assert (tmp_path / "ecu-report.md").read_text() == ecu.report_md


def test_symbol_check_catches_what_it_is_for() -> None:
    bad = [Symbol("D", "k2_ampc_f32_counter"), Symbol("T", "helper"), Symbol("U", "malloc"),
           Symbol("U", "__aeabi_dadd"), Symbol("U", "sin")]
    findings = symbol_findings("k2_ampc_f32", "float", bad)
    assert len(findings) == 5
    assert symbol_findings("k2_ampc", "double", [Symbol("U", "__aeabi_dadd")]) == []


def test_call_graph_finds_recursion_and_the_deepest_path(tmp_path: Path) -> None:
    ci = tmp_path / "x.ci"
    ci.write_text('graph: { title: "x.c"\n'
                  'node: { title: "a" label: "a\\nx.c:1:1\\n16 bytes (static)" }\n'
                  'node: { title: "b" label: "b\\nx.c:2:1\\n32 bytes (static)" }\n'
                  'edge: { sourcename: "a" targetname: "b" label: "x.c:1:5" }\n'
                  'edge: { sourcename: "b" targetname: "fminf" label: "x.c:2:5" }\n}\n')
    graph = call_graph(ci)
    assert graph.worst_stack("a") == (48, ["fminf"])
    assert graph.cycles() == []
    loop = CallGraph({"a": 8, "b": 8}, {"a": {"b"}, "b": {"a"}})
    assert loop.cycles() == [["a", "b", "a"]]


def test_deviations_all_have_reasons_and_match_by_rule_and_file() -> None:
    devs = load_deviations()
    assert devs and all(d.why.strip() for d in devs)
    d = Deviation("2.5", "generated/*/*.h", "why")
    assert d.covers(Finding("generated/k2_ampc/k2_ampc.h", 3, "2.5"))
    assert not d.covers(Finding("generated/k2_ampc/k2_ampc.c", 3, "2.5"))
    assert not d.covers(Finding("generated/k2_ampc/k2_ampc.h", 3, "10.4"))


def test_a2l_update_diff_accepts_addresses_only() -> None:
    before = "  VALUE 0x0 s 0 cm 0 1000\n  ECU_ADDRESS 0x0\n  PHYS_UNIT \"mA\"\n"
    good = "/* a2ltool 3.4.2 */\n" + before.replace("0x0", "0x2000001C")
    assert a2l.diff_update(before, good) == a2l.UpdateResult(2, 0, [])
    changed_limit = good.replace(" 0 1000", " 0 999")
    assert a2l.diff_update(before, changed_limit).other_changes
    left_zero = "  VALUE 0x0 s 0 cm 0 1000\n  ECU_ADDRESS 0x1234\n  PHYS_UNIT \"mA\"\n"
    assert a2l.diff_update(before, left_zero).addresses_left_zero == 1
    assert a2l.diff_update(before, left_zero).addresses_filled == 1
    assert a2l.diff_update(before, before + "extra\n").other_changes
