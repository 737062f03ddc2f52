"""k2gen's C emitter: what it prints, and that the C equals CasADi's evaluation bit for bit."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import casadi as ca
import cffi
import numpy as np
import pytest

from k2gen.codegen.sx_c import function_c
from k2gen.errors import K2GenError
from k2gen.native.build import COMMON_FLAGS, compiler, strict_flags

EDGES = [0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 1e300, -1e300, math.inf, -math.inf, math.nan]


def _logic_function() -> ca.Function:
    """Selections, comparisons, products of tests, min/max and the libm calls."""
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    both = (x < y) * (y <= 1.0)
    outs = [ca.if_else(x < y, x, y), ca.if_else(both, ca.sqrt(ca.fabs(x)), -y),
            ca.fmin(x, y), ca.fmax(x, 0.5), ca.fmin(2.0, y), both * x, ca.if_else(x, y, 0.0),
            ca.logic_not(x == y) + (x != 1.0), 1.0 / y + 2 * x - x * x, ca.exp(-x)]
    return ca.Function("logic", [ca.vertcat(x, y)], [ca.vertcat(*outs)])


def _compile(fn: ca.Function, real: str, tmp_path: Path,
             in_place: tuple[int, int] | None = None):
    ctype = "float" if real == "float" else "double"
    source = tmp_path / "f.c"
    source.write_text(f"typedef {ctype} t_real;\n"
                      + "\n".join(["#include <math.h>", "#include <stdbool.h>", ""])
                      + function_c(fn, "t_fn", real, "t_real", in_place)
                      + "void t_call(const t_real *x, t_real *y)\n{\n"
                        "    const t_real *arg[1];\n    t_real *res[1];\n"
                        "    arg[0] = x;\n    res[0] = y;\n    t_fn(arg, res);\n}\n")
    lib = tmp_path / "f.so"
    subprocess.run([compiler(), *COMMON_FLAGS, *strict_flags(real), "-fPIC", "-shared",
                    str(source), "-o", str(lib), "-lm"], check=True, capture_output=True,
                   text=True)
    ffi = cffi.FFI()
    ffi.cdef(f"void t_call(const {ctype} *x, {ctype} *y);")
    return ffi, ffi.dlopen(str(lib)), source.read_text()


def test_c_equals_casadi_bit_for_bit_on_edge_values(tmp_path: Path) -> None:
    fn = _logic_function()
    ffi, lib, _ = _compile(fn, "double", tmp_path)
    n_out = fn.nnz_out(0)
    for x in EDGES:
        for y in EDGES:
            out = ffi.new(f"double[{n_out}]")
            lib.t_call(ffi.new("double[2]", [x, y]), out)
            expected = np.asarray(fn([x, y]), dtype=float).ravel()
            got = np.frombuffer(ffi.buffer(out), dtype=float)
            # IEEE leaves the sign and payload of a NaN result open: any NaN is NaN; every
            # other value, signed zeros included, must be the same bits
            nan = np.isnan(expected)
            assert (np.isnan(got) == nan).all(), (x, y, got, expected)
            assert got[~nan].tobytes() == expected[~nan].tobytes(), (x, y, got, expected)


def test_a_selection_is_one_ternary_and_truth_values_stay_truth_values(tmp_path: Path) -> None:
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    fn = ca.Function("sel", [ca.vertcat(x, y)], [ca.if_else((x < y) * (y < 3.0), x, y)])
    text = function_c(fn, "t_fn", "double", "t_real")
    selections = [line.strip() for line in text.splitlines() if "?" in line]
    # CasADi's (c ? x : 0) + (!c ? y : 0), the test a product of two comparisons
    assert len(selections) == 1 and "!" not in text
    assert "((a000 < a001) && (a001 < 3.0)) ? a000 : a001) + 0.0;" in selections[0]


def test_locals_are_reused_once_their_value_is_dead() -> None:
    x = ca.SX.sym("x", 8)
    total = x[0]
    for k in range(1, 8):
        total = total * x[k] + k
    text = function_c(ca.Function("chain", [x], [total]), "t_fn", "double", "t_real")
    # 8 inputs and 14 operations, but never more than two values alive at once
    assert text.count("  t_real a0") == 2 and "a002" not in text


def test_float32_twin_has_float_literals_and_calls_only(tmp_path: Path) -> None:
    x = ca.SX.sym("x")
    fn = ca.Function("f32", [x], [ca.sqrt(x) + 1e-3 * ca.exp(x) + ca.fabs(x)])
    _, _, text = _compile(fn, "float", tmp_path)
    code = text.split("*/", 1)[1]
    assert "sqrtf(" in code and "expf(" in code and "fabsf(" in code
    assert "1.0e-03f" in code and "sqrt(" not in code.replace("sqrtf(", "")


def test_in_place_output_never_overwrites_an_unread_input(tmp_path: Path) -> None:
    x = ca.SX.sym("x", 3)
    # each output entry is computed before the input entry it overwrites is read
    fn = ca.Function("rot", [x], [ca.vertcat(x[1] * 2.0, x[2] + x[0], x[0] - x[1])])
    ffi, lib, _ = _compile(fn, "double", tmp_path, in_place=(0, 0))
    state = ffi.new("double[3]", [1.0, 10.0, 100.0])
    lib.t_call(state, state)
    assert list(state) == [20.0, 101.0, -9.0]


def test_each_output_is_written_once_its_value_is_computed() -> None:
    x = ca.SX.sym("x", 8)
    # eight products, each an output: written at once, each needs no local beyond its own
    # (written at CasADi's output instructions, all eight would be alive at the end)
    fn = ca.Function("products", [x], [ca.vertcat(*[x[k] * x[(k + 1) % 8] for k in range(8)])])
    text = function_c(fn, "t_fn", "double", "t_real")
    body = [line.strip() for line in text.splitlines()[3:] if "=" in line]
    first_write = next(i for i, line in enumerate(body) if line.startswith("res[0][0]"))
    assert body[first_write - 1].endswith("* a001;") and "a004" not in text


def test_an_in_place_write_waits_for_the_last_read_of_its_entry(tmp_path: Path) -> None:
    x = ca.SX.sym("x", 3)
    # x_next[0] is known first; x[0] is read again for x_next[2], after it
    fn = ca.Function("late", [x], [ca.vertcat(x[1] * 2.0, x[1] + x[2], x[2] - x[0])])
    ffi, lib, text = _compile(fn, "double", tmp_path, in_place=(0, 0))
    state = ffi.new("double[3]", [1.0, 10.0, 100.0])
    lib.t_call(state, state)
    assert list(state) == [20.0, 110.0, 99.0]
    body = text.split("t_fn(const", 1)[1]
    assert body.index("arg[0][0]") < body.index("res[0][0] =")


def test_an_unknown_operation_is_a_clear_error() -> None:
    x = ca.SX.sym("x")
    with pytest.raises(K2GenError, match="OP_SIN"):
        function_c(ca.Function("s", [x], [ca.sin(x)]), "t_fn", "double", "t_real")
