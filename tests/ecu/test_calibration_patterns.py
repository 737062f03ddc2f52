"""Both calibration patterns on a host ELF: ``codegen --calib-symbol NAME`` names NAME in every
CHARACTERISTIC, the guide's example and the header; a program that defines NAME links, a2ltool
fills the A2L's addresses from it, and every CHARACTERISTIC lies inside NAME at its field's
offset. The page-switching A2L does the same at ``<prefix>_calib_default``."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from k2gen.cli import main
from k2gen.codegen.options import DEFAULT_OPTIONS, CodegenOptions
from k2gen.controllers import get_spec
from k2gen.ecu import a2l
from k2gen.ecu.calibration import check_addresses
from k2gen.native.build import BUILD_FLAGS, GENERATED_DIR, REPO_ROOT, compiler
from tests.conftest import need_tool

SYMBOL = "k2_calib_ram"
MODEL_FILE = REPO_ROOT / "k2gen" / "actuator" / "models" / "single.toml"

PROGRAM = """
#include "{p}.h"
{p}_out {p}_out_inst;
{calib_decl}
int main(void)
{{
    static {p}_state state;
    {copy}
    {p}_init(&state, {calib});
    {p}_step(&state, {calib}, ({p}_real)1, ({p}_real)2, &{p}_out_inst);
    return (int)({p}_out_inst.status & 1u);
}}
"""


def _program(prefix: str, folder: Path, exe: Path, symbol: str | None,
             cc: list[str] | None = None, extra: tuple[str, ...] = ()) -> Path:
    """Link an integrator's program: the step reads ``symbol`` (a RAM instance) or the default."""
    main_c = exe.with_suffix(".c")
    main_c.write_text(PROGRAM.format(
        p=prefix, calib_decl=f"{prefix}_calib {symbol};" if symbol else "",
        copy=f"{symbol} = {prefix}_calib_default;" if symbol else "",
        calib=f"&{symbol}" if symbol else f"&{prefix}_calib_default"))
    sources = [folder / f"{prefix}.c", folder / f"{prefix}_calib.c", main_c]
    subprocess.run([*(cc or [compiler()]), *BUILD_FLAGS, "-g", f"-I{folder}",
                    *map(str, sources), *extra, "-o", str(exe), "-lm"], check=True,
                   capture_output=True, text=True)
    return exe


def _codegen(out: Path, *args: str) -> None:
    assert main(["codegen", "--controllers", "k2_ampc", "k2_ampc_f32", "--out", str(out),
                 *args]) == 0


@pytest.fixture(scope="module")
def ram_generated(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ram")
    _codegen(out, "--calib-symbol", SYMBOL)
    return out


@pytest.mark.parametrize("prefix", ["k2_ampc", "k2_ampc_f32"])
def test_calib_symbol_names_the_instance_everywhere(prefix: str, ram_generated: Path) -> None:
    folder = ram_generated / prefix
    text = (folder / f"{prefix}.a2l").read_text()
    names = re.findall(r"/begin CHARACTERISTIC (\S+) ", text)
    assert names == [f"{SYMBOL}.{f.name}" for f in get_spec(prefix).calib]
    assert f"/begin MEMORY_SEGMENT {SYMBOL} " in text and "DATA RAM INTERN" in text
    assert "BYTE_ORDER MSB_LAST" in text
    assert a2l.strict_check(folder / f"{prefix}.a2l")[0]
    header = (folder / f"{prefix}.h").read_text()
    assert f"`{prefix}_calib {SYMBOL};`" in header and f"{SYMBOL}.<field>" in header
    guide = (ram_generated / "README.md").read_text()
    assert f"k2_ampc_calib {SYMBOL};" in guide and f"{SYMBOL} = k2_ampc_calib_default;" in guide
    assert "static k2_ampc_calib calib;" not in guide


@pytest.mark.parametrize("prefix", ["k2_ampc", "k2_ampc_f32"])
def test_ram_instance_addresses_from_the_host_elf(prefix: str, ram_generated: Path,
                                                  tmp_path: Path) -> None:
    folder = ram_generated / prefix
    exe = _program(prefix, folder, tmp_path / "app", SYMBOL)
    check = check_addresses(prefix, exe, CodegenOptions(calib_symbol=SYMBOL), [compiler()],
                            "nm", tmp_path, source=folder / f"{prefix}.a2l", include_dir=folder)
    assert check.findings == []
    assert check.characteristics == len(get_spec(prefix).calib)
    # the symbol's address from nm, independently of the check
    nm = subprocess.run(["nm", str(exe)], capture_output=True, text=True, check=True).stdout
    assert int(re.search(rf"^(\w+) B {SYMBOL}$", nm, re.MULTILINE).group(1), 16) == check.base


@pytest.mark.parametrize("prefix", ["k2_ampc", "k2_ampc_f32"])
def test_page_switching_addresses_from_the_host_elf(prefix: str, tmp_path: Path) -> None:
    folder = GENERATED_DIR / prefix
    exe = _program(prefix, folder, tmp_path / "app", None)
    check = check_addresses(prefix, exe, DEFAULT_OPTIONS, [compiler()], "nm", tmp_path,
                            source=folder / f"{prefix}.a2l")
    assert check.findings == [] and check.symbol == f"{prefix}_calib_default"
    text = (folder / f"{prefix}.a2l").read_text()
    assert f"/begin MEMORY_SEGMENT {prefix}_calib_default " in text
    assert "DATA FLASH INTERN" in text


def test_an_address_outside_the_object_is_found(tmp_path: Path) -> None:
    prefix = "k2_ampc"
    exe = _program(prefix, GENERATED_DIR / prefix, tmp_path / "app", None)
    check = check_addresses(prefix, exe, DEFAULT_OPTIONS, [compiler()], "nm", tmp_path,
                            source=GENERATED_DIR / prefix / f"{prefix}.a2l")
    text = (tmp_path / f"{prefix}.{prefix}_calib_default.updated.a2l").read_text()
    moved = text.replace(f"VALUE 0x{check.base:X} ", f"VALUE 0x{check.base + 4:X} ", 1)
    offsets = {f.name: 8 * i for i, f in enumerate(get_spec(prefix).calib)}
    found = a2l.address_findings(moved, check.symbol, check.base, offsets, check.size)
    assert len(found) == 1 and "gamma" in found[0]


def test_calib_symbol_with_a_model_file_and_big_endian(tmp_path: Path) -> None:
    assert main(["codegen", "--controllers", "k2_ampc", "--model", str(MODEL_FILE),
                 "--calib-symbol", "ecu_k2_calib", "--big-endian", "--out",
                 str(tmp_path)]) == 0
    text = (tmp_path / "k2_ampc" / "k2_ampc.a2l").read_text()
    assert "BYTE_ORDER MSB_FIRST" in text and "/begin MEMORY_SEGMENT ecu_k2_calib " in text
    assert "CHARACTERISTIC ecu_k2_calib.gamma " in text
    assert "k2_ampc_calib_default." not in text
    assert a2l.strict_check(tmp_path / "k2_ampc" / "k2_ampc.a2l")[0]


@pytest.mark.parametrize("name", ["2calib", "k2-calib", "int", "calib.x", ""])
def test_calib_symbol_must_be_a_c_identifier(name: str, tmp_path: Path, capsys) -> None:
    assert main(["codegen", "--controllers", "k2_ampc", "--calib-symbol", name, "--out",
                 str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--calib-symbol" in err and "C identifier" in err
    assert not any(tmp_path.iterdir())


@pytest.mark.slow
def test_ram_instance_addresses_from_a_big_endian_powerpc_elf(tmp_path: Path) -> None:
    need_tool("powerpc-linux-gnu-gcc")
    prefix = "k2_ampc"
    options = CodegenOptions(calib_symbol=SYMBOL, big_endian=True)
    assert main(["codegen", "--controllers", prefix, "--calib-symbol", SYMBOL, "--big-endian",
                 "--out", str(tmp_path / "gen")]) == 0
    folder = tmp_path / "gen" / prefix
    cc = ["powerpc-linux-gnu-gcc"]
    exe = _program(prefix, folder, tmp_path / "app", SYMBOL, cc=cc, extra=("-static",))
    check = check_addresses(prefix, exe, options, cc, "powerpc-linux-gnu-nm", tmp_path,
                            source=folder / f"{prefix}.a2l", include_dir=folder)
    assert check.findings == []
