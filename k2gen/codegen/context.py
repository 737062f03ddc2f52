"""Plain dicts for the templates: every number and name is computed here, none in Jinja."""

from __future__ import annotations

import math
import textwrap
from typing import Any

import casadi as ca
import numpy as np

from k2gen import __version__
from k2gen.codegen.escape import Code
from k2gen.codegen.options import DEFAULT_OPTIONS, CodegenOptions
from k2gen.controllers.spec import ControllerSpec
from k2gen.errors import K2GenError
from k2gen.native.build import BUILD_LINE


def c_literal(value: float, real: str) -> str:
    """A C literal of ``value`` in the shortest form that reads back exactly.

    Examples
    --------
    >>> c_literal(0.1, "double"), c_literal(0.1, "float")
    ('0.1', '1.0e-01f')

    """
    if not math.isfinite(value):
        raise K2GenError("constant", "a finite number", value)
    if real == "float":
        with np.errstate(over="ignore"):
            as_f32 = np.float32(value)
        if not np.isfinite(as_f32):
            raise K2GenError("constant", "a number that fits in float32", value)
        return np.format_float_scientific(as_f32, unique=True, trim="0") + "f"
    return repr(float(value))


def _comment_lines(text: str, width: int = 92) -> list[str]:
    return textwrap.wrap(text, width=width)


def header_context(spec: ControllerSpec,
                   options: CodegenOptions = DEFAULT_OPTIONS) -> dict[str, Any]:
    """Everything ``<prefix>.h``, ``<prefix>.c``, ``<prefix>_calib.c`` and ``.cdef`` print."""
    real = spec.real
    lim = spec.limits
    calib = [
        {
            "name": f.name,
            "NAME": f.name.upper(),
            "index": i,
            "unit": f.unit,
            "doc": f.doc,
            "allowed": f.allowed(),
            "default": c_literal(f.default, real),
            "lo": repr(f.lo),
            "hi": repr(f.hi),
        }
        for i, f in enumerate(spec.calib)
    ]
    n_calib = len(spec.calib)
    entry = f"c[{spec.prefix.upper()}_C_{{}}]"
    tests = []
    for t in spec.step_tests:
        rhs = (entry.format(t.bound.upper()) if isinstance(t.bound, str)
               else c_literal(t.bound, real))
        tests.append(f"({entry.format(t.field.upper())} {t.op} {rhs})")
    outputs = [{"name": s.name, "unit": s.unit, "doc": s.doc} for s in spec.outputs]
    return {
        "prefix": spec.prefix,
        "PREFIX": spec.prefix.upper(),
        "real": real,
        "real_doc": "IEEE-754 binary32" if real == "float" else "IEEE-754 binary64",
        "k2gen_version": __version__,
        "casadi_version": ca.__version__,
        "summary_lines": _comment_lines(spec.summary),
        "actuator": spec.actuator,
        "u_max": c_literal(lim.u_max_ma, real),
        "p_max": c_literal(lim.p_max_bar, real),
        "ts": c_literal(lim.ts_s, real),
        "u_max_doc": repr(lim.u_max_ma),
        "p_max_doc": repr(lim.p_max_bar),
        "ts_doc": repr(lim.ts_s),
        "calib": calib,
        "cross_checks": [cc.describe() for cc in spec.cross_checks],
        "state": [{"name": s.name, "unit": s.unit, "doc": s.doc, "index": i,
                   "NAME": s.name.upper()} for i, s in enumerate(spec.state)],
        "n_state": len(spec.state),
        "outputs": outputs,
        "status_bits": [{"bit": b.bit, "name": b.name, "doc": b.doc} for b in spec.status_bits],
        "n_calib": n_calib,
        "calib_test_expr": Code(" &&\n            ".join(tests)),
        "one": c_literal(1.0, real),
        "zero": c_literal(0.0, real),
        "n_step_res": 3 + len(spec.step_outputs),
        "out_res": [{"name": o.name, "index": 3 + i} for i, o in enumerate(spec.step_outputs)],
        "solver": _solver_context(spec),
        "out_from_state": [{"name": o, "STATE": st.upper()} for o, st in spec.outputs_from_state],
        "state_bounds": state_bound_tests(spec),
        "state_sum": " + ".join(f"s->x[{i}]" for i in range(len(spec.state))),
        "calib_object": options.calib_object(spec.prefix),
        "page_switching": options.page_switching,
        "build_line": BUILD_LINE,
    }


def state_bound_tests(spec: ControllerSpec) -> list[dict[str, str]]:
    """The C tests of the state entries that have a range (a NaN fails each)."""
    tests = []
    for s in spec.state:
        parts = []
        x = f"s->x[{spec.prefix.upper()}_X_{s.name.upper()}]"
        if math.isfinite(s.lo):
            parts.append(f"({x} >= {c_literal(s.lo, spec.real)})")
        if math.isfinite(s.hi):
            parts.append(f"({x} <= {c_literal(s.hi, spec.real)})")
        if parts:
            tests.append({"name": s.name, "test": " && ".join(parts)})
    return tests


def a2l_number(value: float) -> str:
    """A number as a2ltool writes it: ``0``, ``1000``, ``4.2``, ``1e12``, ``-1e30``.

    Then an address update from the ELF leaves every other byte of the file as it was.

    Examples
    --------
    >>> [a2l_number(v) for v in (0.0, 1000.0, 4.2, 1e12, -1e30)]
    ['0', '1000', '4.2', '1e12', '-1e30']

    """
    if not math.isfinite(value):
        raise K2GenError("A2L limit", "a finite number", value)
    if value == int(value) and abs(value) < 1e10:
        return str(int(value))
    if abs(value) >= 1e10 or "e" in repr(value):
        text = np.format_float_scientific(value, unique=True, trim="-")
        mantissa, exponent = text.split("e")
        return f"{mantissa}e{int(exponent)}"
    return repr(value)


#: the inputs the C template passes, in its order (arg[] and farg[] of <prefix>_run)
STEP_INPUTS = ["x", "calib", "calib_ok", "p_meas", "p_ref"]
FINISH_INPUTS = ["x", "carry", "it", "calib", "calib_ok"]


def _check_inputs(fn: ca.Function, expected: list[str], spec: ControllerSpec) -> None:
    """Raise unless ``fn`` takes ``expected`` in order, the calibration as one vector."""
    if fn.name_in() != expected or fn.size1_in(fn.index_in("calib")) != len(spec.calib):
        raise K2GenError(f"the inputs of {fn.name()}", f"{expected}, calib of "
                         f"{len(spec.calib)} entries", fn.name_in())


def _solver_context(spec: ControllerSpec) -> dict[str, Any] | None:
    """What the template needs of a staged step (prepare, iterate x N, finish): sizes."""
    st = spec.solver
    if st is None:
        _check_inputs(spec.step, STEP_INPUTS, spec)
        return None
    _check_inputs(st.prepare, STEP_INPUTS, spec)
    _check_inputs(st.finish, FINISH_INPUTS, spec)
    # CasADi writes a sparse output compressed: the buffers between the stages would then
    # not line up with the entries the next stage reads
    for fn in (st.prepare, st.iterate):
        for i in range(fn.n_out()):
            if not fn.sparsity_out(i).is_dense():
                raise K2GenError(f"{fn.name()} output {fn.name_out(i)}", "a dense vector "
                                 "(ca.densify it)", f"{fn.nnz_out(i)} of {fn.numel_out(i)} "
                                 "entries stored")
    first = 1 if st.has_data else 0  # prepare's outputs: [data,] carry, iterate
    return {
        "n_qp": st.prepare.size1_out(0) if st.has_data else 0,
        "n_carry": st.prepare.size1_out(first),
        "n_it": st.prepare.size1_out(first + 1),
        "n_iter": st.n_iter,
        "work_index": st.work_index,
    }


#: the 32-bit words of the state after its reals: calib_invalid_n, limit_n, slot, flags
STATE_WORDS = 4


def state_bytes(spec: ControllerSpec) -> int:
    """``sizeof(<prefix>_state)``: the state, the solver arrays and the contract's part.

    The contract keeps two calibration slots and the command sent last, then four 32-bit
    words; the struct is padded to its reals' alignment.
    """
    solver = _solver_context(spec)
    size = 4 if spec.real == "float" else 8
    reals = len(spec.state) + 2 * len(spec.calib) + 1
    if solver is not None:
        reals += solver["n_qp"] + solver["n_carry"] + 2 * solver["n_it"]
    raw = reals * size + 4 * STATE_WORDS
    return -(-raw // size) * size


_A2L_TYPES = {"double": ("FLOAT64_IEEE", 8), "float": ("FLOAT32_IEEE", 4)}


def _status_bit_measurements(spec: ControllerSpec) -> list[dict[str, str]]:
    """One MEASUREMENT per bit of ``out.status``: its name, description, mask and symbol."""
    word = spec.measurement("status")
    return [{"name": b.measurement(word),
             "doc": f"status bit {b.bit}, {spec.prefix.upper()}_STATUS_{b.name}: {b.doc}",
             "mask": f"0x{1 << b.bit:X}", "symbol": word}
            for b in spec.status_bits]


def a2l_context(spec: ControllerSpec,
                options: CodegenOptions = DEFAULT_OPTIONS) -> dict[str, Any]:
    """Everything ``<prefix>.a2l`` prints: characteristics, measurements, conversions.

    The CHARACTERISTICs name the fields of ``options.calib_object(prefix)``, and a
    MEMORY_SEGMENT spans that object: the reference page in flash (page switching), or the
    RAM instance.
    """
    dtype, size = _A2L_TYPES[spec.real]
    calib_object = options.calib_object(spec.prefix)
    units = sorted({f.unit for f in spec.calib} | {s.unit for s in spec.outputs} | {"mA"})
    cm_name = {u: f"{spec.prefix}_cm_{i}" for i, u in enumerate(units)}
    lim = spec.limits
    big = 1e30
    characteristics = [
        {"name": f"{calib_object}.{f.name}", "doc": f.doc,
         "unit": f.unit,
         "conversion": cm_name[f.unit], "lo": a2l_number(f.lo), "hi": a2l_number(f.hi)}
        for f in spec.calib
    ]
    measurements = [
        {"name": spec.measurement("u"), "doc": "valve current command", "dtype": dtype,
         "conversion": cm_name["mA"], "lo": "0", "hi": a2l_number(lim.u_max_ma)},
        {"name": spec.measurement("status"),
         "doc": "status bits (see header); each bit is also a MEASUREMENT of its own",
         "dtype": "ULONG", "conversion": "NO_COMPU_METHOD", "lo": "0", "hi": "4294967295"},
    ] + [
        {"name": spec.measurement(s.name), "doc": s.doc, "dtype": dtype,
         "conversion": cm_name[s.unit], "lo": a2l_number(-big), "hi": a2l_number(big)}
        for s in spec.outputs
    ]
    return {
        "prefix": spec.prefix,
        "actuator": spec.actuator,
        "k2gen_version": __version__,
        "casadi_version": ca.__version__,
        "dtype": dtype,
        "size": size,
        "compu_methods": [{"name": cm_name[u], "unit": u} for u in units],
        "characteristics": characteristics,
        "measurements": measurements,
        # each bit of out.status is a MEASUREMENT of its own at the status word's address:
        # BIT_MASK its bit (ASAP2 shifts the masked value down to 0 or 1), converted by a
        # TAB_VERB method, 0 "clear" and 1 "set"
        "flag_method": f"{spec.prefix}_cm_flag",
        "flag_table": f"{spec.prefix}_vtab_flag",
        "status_bits": _status_bit_measurements(spec),
        "calib_object": calib_object,
        "page_switching": options.page_switching,
        "byte_order": options.byte_order,
        # every field is a <prefix>_real: no padding, the struct is the fields end to end
        "segment": {"name": calib_object,
                    "memory": "FLASH" if options.page_switching else "RAM",
                    "size": f"0x{size * len(spec.calib):X}",
                    "doc": ("the default calibration, the reference page a RAM working page "
                            "overlays" if options.page_switching else
                            f"the RAM instance of {spec.prefix}_calib the step reads")},
    }
