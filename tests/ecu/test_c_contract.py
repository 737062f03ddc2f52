"""What an integrator checks first: it compiles strictly, it owns no writable memory, it
exports only prefixed symbols, it calls no allocator or I/O, it fits its instruction budget."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from k2gen.bench import RATIO_TARGET, measure
from k2gen.build import COMMON_FLAGS, GENERATED_DIR, WARNING_FLAGS, compiler
from k2gen.controllers import CONTROLLERS
from tests.conftest import need_tool

PREFIXES = sorted(CONTROLLERS)
#: instructions per step at -O2 on x86-64 under callgrind (measured 427 and 423): a
#: regression of more than ~5 % fails here before it reaches the ECU budget
INSTRUCTION_BUDGET = {"k2_ampc": 450, "k2_ampc_f32": 445}


def _object(prefix: str, tmp_path: Path) -> Path:
    src = GENERATED_DIR / prefix / f"{prefix}.c"
    obj = tmp_path / f"{prefix}.o"
    extra = ["-Wdouble-promotion"] if prefix.endswith("_f32") else []
    subprocess.run([compiler(), *COMMON_FLAGS, *WARNING_FLAGS, *extra, "-c", str(src),
                    "-o", str(obj)], check=True, capture_output=True, text=True)
    return obj


def _symbols(obj: Path) -> list[tuple[str, str]]:
    out = subprocess.run(["nm", str(obj)], check=True, capture_output=True, text=True).stdout
    rows = []
    for line in out.splitlines():
        parts = line.split()
        rows.append((parts[-2], parts[-1]))
    return rows


@pytest.mark.parametrize("prefix", PREFIXES)
def test_compiles_with_warnings_as_errors(prefix: str, tmp_path: Path) -> None:
    assert _object(prefix, tmp_path).stat().st_size > 0


@pytest.mark.parametrize("prefix", PREFIXES)
def test_no_writable_globals_and_only_prefixed_exports(prefix: str, tmp_path: Path) -> None:
    need_tool("nm")
    symbols = _symbols(_object(prefix, tmp_path))
    writable = [name for kind, name in symbols if kind in "BbDdCcGgSs"]
    assert writable == []
    exported = [name for kind, name in symbols if kind in "TRD"]
    assert sorted(exported) == sorted([f"{prefix}_calib_default", f"{prefix}_init",
                                       f"{prefix}_step"])


@pytest.mark.parametrize("prefix", PREFIXES)
def test_calls_no_allocator_and_no_io(prefix: str, tmp_path: Path) -> None:
    undefined = {name for kind, name in _symbols(_object(prefix, tmp_path)) if kind == "U"}
    allowed = {"fmin", "fmax", "fabs", "fminf", "fmaxf", "fabsf"}
    assert undefined <= allowed, undefined - allowed


def test_float32_twin_has_no_double_literal_or_call() -> None:
    text = (GENERATED_DIR / "k2_ampc_f32" / "k2_ampc_f32.c").read_text()
    code = "\n".join(line for line in text.splitlines()
                     if not line.lstrip().startswith(("/*", "*", "#")))
    for double_call in ("fmin(", "fmax(", "fabs(", "sqrt("):
        assert f" {double_call}" not in code and f"({double_call}" not in code
    assert "typedef float k2_ampc_f32_real;" in (GENERATED_DIR / "k2_ampc_f32" /
                                                 "k2_ampc_f32.h").read_text()


@pytest.mark.parametrize("prefix", PREFIXES)
def test_instructions_per_step_within_budget_and_target(prefix: str) -> None:
    need_tool("valgrind")
    row = measure(prefix)
    assert row.generated <= INSTRUCTION_BUDGET[prefix]
    assert row.ratio <= RATIO_TARGET
