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


#: the static C functions CasADi names after the order they were added in
STEP_FUNCTION, INIT_FUNCTION = "casadi_f0", "casadi_f1"


def emit_casadi_c(spec: ControllerSpec) -> str:
    """The C of ``spec.step`` and ``spec.init`` as static functions, to go into ``<prefix>.c``.

    CasADi's public entry points and their introspection API (checkout, sparsity,
    names...) are dropped: the rendered ``<prefix>_step``/``<prefix>_init`` call the
    static functions directly, so the compiler can inline them and the only exported
    symbols are the contract's. Internal symbols carry the ``<prefix>_casadi_`` prefix.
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
    gen = ca.CodeGenerator(f"{spec.prefix}_casadi.c", options)
    gen.add(spec.step)
    gen.add(spec.init)
    code = _strip_public_api(gen.dump())
    code = _silence_unused_work_arguments(code)
    code = _drop_null_checks(code)
    code = _HELPER_DEF.sub(r"static \1", code)
    if spec.real == "float":
        code = to_float32(code)
    return code


_EXTERN_C_OPEN = '#ifdef __cplusplus\nextern "C" {\n#endif\n'
_EXTERN_C_CLOSE = '#ifdef __cplusplus\n} /* extern "C" */\n#endif\n'


def _strip_public_api(code: str) -> str:
    """Drop CasADi's exported API, and what only it needed.

    That is every ``CASADI_SYMBOL_EXPORT`` function, the sparsity tables, and the
    ``extern "C"`` guards (the controller header has its own).
    """
    code = code.replace(_EXTERN_C_OPEN, "").replace(_EXTERN_C_CLOSE, "")
    kept: list[str] = []
    skipping = False
    for line in code.split("\n"):
        if skipping:
            skipping = line != "}"
            continue
        if line.startswith("CASADI_SYMBOL_EXPORT"):
            skipping = not line.rstrip().endswith("}")
            continue
        if line.startswith("static const casadi_int casadi_s"):
            continue
        kept.append(line)
    return re.sub(r"\n{3,}", "\n\n", "\n".join(kept))


def _silence_unused_work_arguments(code: str) -> str:
    """Mark the work arguments CasADi passes but an SX function never reads as used.

    ``-Wextra -Werror`` would reject the file otherwise; the cast is the C idiom.
    """
    signature = re.compile(
        r"(static int casadi_f\d+\(const casadi_real\*\* arg, casadi_real\*\* res, "
        r"casadi_int\* iw, casadi_real\* w, int mem\) \{\n)"
    )
    return signature.sub(r"\1  (void)iw; (void)w; (void)mem;\n", code)


# CasADi's scalar helpers (casadi_fmin, casadi_sq, ...) are global; static lets the
# compiler inline them even in a -fPIC build, and keeps them out of the exported symbols
_HELPER_DEF = re.compile(r"^(casadi_real casadi_\w+\()", re.MULTILINE)
_ARG_READ = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")
_RES_WRITE = re.compile(r"if \(res\[(\d+)\]!=0\) (res\[\1\]\[\d+\]=)")


def _drop_null_checks(code: str) -> str:
    """Read inputs and write outputs without CasADi's NULL-pointer tests.

    CasADi lets a caller pass NULL for an unused argument; the only caller here is the
    rendered ``<prefix>_step``/``<prefix>_init``, which always passes every pointer, so
    the tests are dead branches that cost a load, a compare and a jump per scalar.
    """
    return _RES_WRITE.sub(r"\2", _ARG_READ.sub(r"arg[\1][\2]", code))


def _float32_literal(match: re.Match[str]) -> str:
    with np.errstate(over="ignore"):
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
