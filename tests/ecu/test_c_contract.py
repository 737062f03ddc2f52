"""What an integrator checks first on the host: it compiles strictly with gcc and clang, owns
no writable memory, exports only prefixed symbols, calls no allocator or I/O, and fits its
instruction budget against the hand-written baseline. ``make test`` checks one controller
per architecture and real type, ``make check`` every one."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from k2gen.budgets import BASELINE_RATIO, MMPC_OVER_CMPC
from k2gen.controllers import catalogue, get_spec
from k2gen.ecu.static_checks import symbol_findings, symbols
from k2gen.native.build import COMMON_FLAGS, GENERATED_DIR, strict_flags
from k2gen.studies.bench import SWITCH_PAIRS, measure, switch_cost
from tests.conftest import need_tool, tiered

PREFIXES = catalogue.prefixes()


def _object(prefix: str, tmp_path: Path, cc: str = "gcc", source: str = "") -> Path:
    """The object of ``<prefix><source>.c`` (``source="_calib"``: the default calibration)."""
    need_tool(cc)
    obj = tmp_path / f"{prefix}{source}.{cc}.o"
    subprocess.run([cc, *COMMON_FLAGS, *strict_flags(get_spec(prefix).real), "-c",
                    str(GENERATED_DIR / prefix / f"{prefix}{source}.c"), "-o", str(obj)],
                   check=True, capture_output=True, text=True)
    return obj


@pytest.mark.parametrize("cc", ["gcc", "clang"])
@pytest.mark.parametrize("prefix", tiered(PREFIXES))
def test_strict_build_with_gcc_and_clang(prefix: str, cc: str, tmp_path: Path) -> None:
    assert _object(prefix, tmp_path, cc).stat().st_size > 0
    assert _object(prefix, tmp_path, cc, "_calib").stat().st_size > 0


@pytest.mark.parametrize("prefix", tiered(PREFIXES))
def test_host_object_symbols(prefix: str, tmp_path: Path) -> None:
    syms = symbols(_object(prefix, tmp_path), nm="nm")
    syms += symbols(_object(prefix, tmp_path, source="_calib"), nm="nm")
    assert symbol_findings(prefix, get_spec(prefix).real, syms) == []
    exported = sorted(s.name for s in syms if s.kind in "TRD")
    assert exported == sorted([f"{prefix}_calib_default", f"{prefix}_init", f"{prefix}_step"])


@pytest.mark.parametrize("prefix", tiered(PREFIXES))
def test_readme_ram_figure_is_the_struct_size(prefix: str) -> None:
    from k2gen.codegen.context import state_bytes
    from k2gen.native.ffi import CController

    ctrl = CController(prefix)
    assert state_bytes(get_spec(prefix)) == ctrl.ffi.sizeof(f"{prefix}_state")


def test_float32_twin_has_no_double_literal_or_call() -> None:
    text = (GENERATED_DIR / "k2_ampc_f32" / "k2_ampc_f32.c").read_text()
    code = "\n".join(line for line in text.splitlines()
                     if not line.lstrip().startswith(("/*", "*", "#")))
    for double_call in ("fmin(", "fmax(", "fabs(", "sqrt("):
        assert f" {double_call}" not in code and f"({double_call}" not in code
    header = (GENERATED_DIR / "k2_ampc_f32" / "k2_ampc_f32.h").read_text()
    assert "typedef float k2_ampc_f32_real;" in header


@pytest.mark.parametrize("prefix", tiered(PREFIXES))
def test_instructions_per_step_within_budget_and_target(prefix: str) -> None:
    need_tool("valgrind")
    row = measure(prefix)
    assert row.generated <= catalogue.controller(prefix).cost.x86_instructions_per_step
    # every adaptive MPC has a hand-written twin and keeps within 1.2x of it (issue 16)
    assert row.same_law == (catalogue.controller(prefix).architecture.hand_written is not None)
    if row.same_law:
        assert row.ratio <= BASELINE_RATIO


@pytest.mark.parametrize("pair", [SWITCH_PAIRS[0],
                                  *(pytest.param(p, marks=pytest.mark.slow)
                                    for p in SWITCH_PAIRS[1:])])
def test_the_switch_costs_at_most_its_share_over_k2_cmpc(pair: tuple[str, str]) -> None:
    # issue 27: the thesis's switch and the per-controller slew bounds within 6.5 % of the
    # QP's own step; instruction counts are repeatable, so the ratio is asserted
    need_tool("valgrind")
    [(_, _, ratio)] = switch_cost([measure(p, n_steps=1000) for p in pair])
    assert ratio <= MMPC_OVER_CMPC, ratio


def test_cost_split_adds_up_to_the_measured_step() -> None:
    need_tool("valgrind")
    row = measure("k2_ampc", n_steps=400, with_costs=True)
    split = dict(row.costs)
    assert abs(sum(split.values()) - row.generated) < 1e-6 * row.generated
    assert split["calibration range check (every sample)"] > 50
    assert split["selections (if_else)"] > 0 and not any(k.startswith("other") for k in split)
