"""The bench's cost split: callgrind's per-line format read right, lines put in their kind."""

from __future__ import annotations

from pathlib import Path

from k2gen.codegen.sx_c import statement_kind
from k2gen.studies.bench_costs import CALIBRATION_CHECK, CONTRACT, cost_split, line_costs

# uncompressed callgrind output: own costs per line, an inlined file, a call whose
# inclusive cost is not the calling line's own
CALLGRIND_OUT = """\
events: Ir
fl=/x/k2_t.c
fn=k2_t_step
12 5
13 7
cfl=/usr/lib/libm.so
cfn=sqrt
calls=2 0
13 40
fi=/x/other.h
3 11
fe=/x/k2_t.c
12 1
summary: 64
"""

SOURCE = """\
static k2_t_real k2_t_calib_ok(const k2_t_calib *c)
{
    return (c->a > 0.0) ? 1.0 : 0.0;
}
static void k2_t_casadi_f0(const k2_t_real *const *arg, k2_t_real *const *res)
{
  a000 = arg[0][0];
  a001 = (a000 <= 1.0) ? a000 : 1.0;
  a000 = ((a000 < a001) ? a000 : a001) + 0.0;
  res[0][0] = a000;
}
void k2_t_step(k2_t_state *s, const k2_t_calib *c, k2_t_real p, k2_t_real r, k2_t_out *out)
{
    f0(arg, res);
}
"""


def test_per_line_costs_follow_files_and_skip_inclusive_call_costs() -> None:
    costs = line_costs(CALLGRIND_OUT)
    assert costs == {("k2_t.c", 12): 6, ("k2_t.c", 13): 7, ("other.h", 3): 11}


def test_split_puts_each_line_in_its_kind_and_adds_up(tmp_path: Path) -> None:
    source = tmp_path / "k2_t.c"
    source.write_text(SOURCE)
    out = "fl=/x/k2_t.c\nfn=k2_t_step\n3 4\n7 2\n8 3\n9 5\n10 1\n14 6\nfi=/x/h.h\n1 9\n"
    split = dict(cost_split(out, source, "k2_t", 1))
    assert split[CALIBRATION_CHECK] == 4 and split[CONTRACT] == 6
    assert split["reading the state and the calibration"] == 2
    assert split["min/max: clamps, dead zones, guards"] == 3
    assert split["selections (if_else)"] == 5 and split["other (h.h)"] == 9
    assert sum(split.values()) == 30


def test_statement_kinds_of_the_emitter_forms() -> None:
    assert statement_kind("  a003 = b001 ? a002 : 0.0;") == \
        "selections of a value or zero (one-hot picks)"
    assert statement_kind("  a004 = ((a001 >= a002) || (a002 != a002)) ? a001 : a002;") == \
        "min/max: clamps, dead zones, guards"
    assert statement_kind("  a001 = a001 * a002;") == "arithmetic and libm calls"
    assert statement_kind("  a001 = arg[3][0];") == "reading the state and the calibration"
    assert statement_kind("  b006 = (a001 < a002);") == "tests kept as truth values"
    assert statement_kind("  res[1][0] = a005;") == "writing the outputs and the state"
