"""Every bit of out.status in the A2L: one MEASUREMENT per bit, as an MC tool shows it.

A program runs a step whose status word has known bits set; a2ltool fills the A2L's addresses
from its ELF; decoded through the A2L's own masks and verbal table, the flags an MC tool would
show are exactly the header's bits of that word.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from k2gen.controllers import get_spec
from k2gen.ecu import a2l, a2l_status
from k2gen.native.build import BUILD_FLAGS, GENERATED_DIR, compiler

PROGRAM = """
#include <math.h>
#include <stdio.h>
#include "{p}.h"
{p}_out {p}_out_inst;
int main(void)
{{
    static {p}_state state;
    {p}_init(&state, NULL);
    /* a NaN measurement (MEAS_REJECTED) and a reference above P_max (REF_CLAMPED) */
    {p}_step(&state, NULL, ({p}_real)NAN, ({p}_real)1000, &{p}_out_inst);
    printf("%lu\\n", (unsigned long){p}_out_inst.status);
    return 0;
}}
"""


def _run(prefix: str, tmp_path: Path) -> tuple[Path, int]:
    folder = GENERATED_DIR / prefix
    main_c = tmp_path / "main.c"
    main_c.write_text(PROGRAM.format(p=prefix))
    exe = tmp_path / "app"
    subprocess.run([compiler(), *BUILD_FLAGS, "-g", f"-I{folder}", str(folder / f"{prefix}.c"),
                    str(folder / f"{prefix}_calib.c"), str(main_c), "-o", str(exe), "-lm"],
                   check=True, capture_output=True, text=True)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    return exe, int(out)


@pytest.mark.parametrize("prefix", ["k2_cmpc", "k2_alqr_f32"])
def test_an_mc_tool_reads_each_status_bit_by_name(prefix: str, tmp_path: Path) -> None:
    spec = get_spec(prefix)
    source = GENERATED_DIR / prefix / f"{prefix}.a2l"
    assert a2l.strict_check(source)[0]
    exe, word = _run(prefix, tmp_path)
    updated = tmp_path / "updated.a2l"
    update = a2l.update_from_elf(source, exe, updated)
    assert update.other_changes == [] and update.addresses_left_zero == 0
    text = updated.read_text()
    status = f"{prefix}_out_inst.status"
    assert a2l_status.status_findings(text, status, spec.status_bits) == []
    shown = {b.name.rsplit(".", 1)[1]: b.decode(word)
             for b in a2l_status.status_bits(text, status)}
    assert shown == {b.name: "set" if word & (1 << b.bit) else "clear" for b in spec.status_bits}
    assert shown["MEAS_REJECTED"] == shown["REF_CLAMPED"] == "set"
    assert list(shown.values()).count("set") == 2


def test_a_wrong_mask_a_missing_bit_or_a_wrong_table_is_found(tmp_path: Path) -> None:
    spec = get_spec("k2_cmpc")
    source = GENERATED_DIR / "k2_cmpc" / "k2_cmpc.a2l"
    exe, _ = _run("k2_cmpc", tmp_path)
    updated = tmp_path / "updated.a2l"
    a2l.update_from_elf(source, exe, updated)
    text = updated.read_text()
    status = "k2_cmpc_out_inst.status"
    moved = text.replace("BIT_MASK 0x200", "BIT_MASK 0x400")
    assert any("QP_INCOMPLETE: BIT_MASK 0x400" in f
               for f in a2l_status.status_findings(moved, status, spec.status_bits))
    missing = a2l_status.status_findings(text.replace("status.SOLVER_FAILED", "status_x"),
                                         status, spec.status_bits)
    assert any("status bit MEASUREMENTs" in f for f in missing)
    two_bits = a2l_status.status_findings(moved.replace("BIT_MASK 0x400", "BIT_MASK 0x600"),
                                          status, spec.status_bits)
    assert len(two_bits) == 1 and "BIT_MASK of one bit" in two_bits[0]
    swapped = text.replace('0 "clear"', '0 "set"')
    assert any("verbal table" in f
               for f in a2l_status.status_findings(swapped, status, spec.status_bits))
