"""C of the CasADi functions of a controller, via CasADi's CodeGenerator.

For the float32 twin the CasADi output is made really float32: its double literals
get an ``f`` suffix (rounded to float32, shortest exact form) and the double libm
calls become their ``f`` versions, so that no double arithmetic is left.
"""

from __future__ import annotations

import re

import casadi as ca
import numpy as np

from k2gen.controllers.spec import ControllerSpec

# a decimal literal with a point, as CasADi prints them (1.0000000000000000e-03, 42., 0.)
_FLOAT_LITERAL = re.compile(r"(?<![\w.])(\d+\.\d*(?:[eE][+-]?\d+)?)(?![\w.])")
_LIBM_DOUBLE = re.compile(r"\b(fmax|fmin|fabs|sqrt|floor|ceil|exp|log|sin|cos|tanh|pow)\(")


def casadi_source_name(spec: ControllerSpec) -> str:
    """File name of the CasADi part, e.g. ``k2_ampc_casadi.c``."""
    return f"{spec.prefix}_casadi.c"


def emit_casadi_c(spec: ControllerSpec) -> str:
    """The C source of ``spec.step`` and ``spec.init``, ready to write.

    Symbols are prefixed by CasADi with the file stem (``<prefix>_casadi_``), so every
    exported name starts with the controller prefix.
    """
    options = {
        "with_header": False,
        "casadi_real": spec.real,
        "casadi_int": "int",
        "with_mem": False,
        "verbose": False,
        "cpp": False,
        "main": False,
        "indent": 2,
    }
    gen = ca.CodeGenerator(casadi_source_name(spec), options)
    gen.add(spec.step)
    gen.add(spec.init)
    code = gen.dump()
    code = _silence_unused_work_arguments(code)
    if spec.real == "float":
        code = to_float32(code)
    return code


def _silence_unused_work_arguments(code: str) -> str:
    """Mark the work arguments CasADi passes but an SX function never reads as used.

    ``-Wextra -Werror`` would reject the file otherwise; the cast is the C idiom.
    """
    signature = re.compile(
        r"(static int casadi_f\d+\(const casadi_real\*\* arg, casadi_real\*\* res, "
        r"casadi_int\* iw, casadi_real\* w, int mem\) \{\n)"
    )
    code = signature.sub(r"\1  (void)iw; (void)w; (void)mem;\n", code)
    release = re.compile(r"(_release\(int mem\) \{\n)")
    return release.sub(r"\1  (void)mem;\n", code)


def _float32_literal(match: re.Match[str]) -> str:
    value = np.float32(float(match.group(1)))
    if not np.isfinite(value):
        raise ValueError(f"constant {match.group(1)} does not fit in float32")
    text = np.format_float_scientific(value, unique=True, trim="0")
    return f"{text}f"


def to_float32(code: str) -> str:
    """Rewrite CasADi's C so that every literal and libm call is single precision."""
    lines = []
    for line in code.split("\n"):
        stripped = line.lstrip()
        if stripped.startswith(("/*", "*", "#")):
            lines.append(line)
            continue
        line = _FLOAT_LITERAL.sub(_float32_literal, line)
        line = _LIBM_DOUBLE.sub(lambda m: f"{m.group(1)}f(", line)
        lines.append(line)
    return "\n".join(lines)
