"""C of the CasADi functions of a controller, via CasADi's CodeGenerator.

For the float32 twin the CasADi output is made really float32: its double literals
get an ``f`` suffix (rounded to float32, shortest exact form) and the double libm
calls become their ``f`` versions, so that no double arithmetic is left.
"""

from __future__ import annotations

import re

import casadi as ca

from k2gen.codegen.context import c_literal
from k2gen.controllers.spec import ControllerSpec

# a decimal literal with a point, as CasADi prints them (1.0000000000000000e-03, 42., 0.)
_FLOAT_LITERAL = re.compile(r"(?<![\w.])(\d+\.\d*(?:[eE][+-]?\d+)?)(?![\w.])")
_LIBM_DOUBLE = re.compile(r"\b(fmax|fmin|fabs|sqrt|floor|ceil|exp|log|sin|cos|tanh|pow)\(")


def casadi_functions(spec: ControllerSpec) -> list[tuple[str, ca.Function]]:
    """(role, function) in the order they are generated.

    ``step`` and ``init``, or for a controller with an iterative solver ``prepare``,
    ``iterate``, ``finish`` and ``init``.
    """
    if spec.solver is None:
        return [("step", spec.step), ("init", spec.init)]
    st = spec.solver
    return [("prepare", st.prepare), ("iterate", st.iterate), ("finish", st.finish),
            ("init", spec.init)]


def static_names(spec: ControllerSpec) -> dict[str, str]:
    """Role -> name of its static C function (CasADi numbers them in the order added)."""
    return {role: f"{spec.prefix}_casadi_f{i}"
            for i, (role, _) in enumerate(casadi_functions(spec))}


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
    for _, function in casadi_functions(spec):
        gen.add(function)
    code = _strip_public_api(gen.dump())
    code = _silence_unused_work_arguments(code)
    code = _drop_null_checks(code)
    code = _HELPER_DEF.sub(r"static \1", code)
    code = _inline_min_max(code)
    code = _explicit_truth_tests(code)
    code = _one_declaration_per_line(code)
    code = _prefix_static_names(code, spec.prefix)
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
    end = None  # the line that ends the block being dropped
    for line in code.split("\n"):
        if end is not None:
            if line == "}" if end == "}" else line.rstrip().endswith(end):
                end = None
            continue
        if line.startswith("CASADI_SYMBOL_EXPORT"):
            end = None if line.rstrip().endswith("}") else "}"
            continue
        if line.startswith("static const casadi_int casadi_s"):
            end = None if line.rstrip().endswith(";") else "};"
            continue
        kept.append(line)
    return re.sub(r"\n{3,}", "\n\n", "\n".join(kept))


def _silence_unused_work_arguments(code: str) -> str:
    """Mark the work arguments CasADi passes but an SX function never reads as used.

    ``-Wextra -Werror`` would reject the file otherwise; the cast is the C idiom. A function
    whose result depends on no input (a constant initial state) does not read ``arg``
    either.
    """
    signature = re.compile(
        r"(static int casadi_f\d+\(const casadi_real\*\* arg, casadi_real\*\* res, "
        r"casadi_int\* iw, casadi_real\* w, int mem\) \{\n)"
    )

    def silence(match: re.Match[str]) -> str:
        body_end = code.find("\n}\n", match.end())
        unused_arg = "arg[" not in code[match.end():body_end]
        return (match.group(1) + "  " + ("(void)arg; " if unused_arg else "")
                + "(void)iw; (void)w; (void)mem;\n")

    return signature.sub(silence, code)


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


_MIN_MAX_HELPER = re.compile(
    r"(casadi_real casadi_(fmax|fmin)\(casadi_real x, casadi_real y\) \{\n)"
    r"/\* Pre-c99 compatibility \*/\n#if __STDC_VERSION__ < 199901L\n.*?\n#endif\n\}",
    re.DOTALL)


def _inline_min_max(code: str) -> str:
    """``casadi_fmax``/``casadi_fmin`` as a comparison instead of a libm call.

    Without ``-ffinite-math-only`` a compiler must call ``fmax`` (x86-64, Cortex-M4F: no
    instruction has its NaN rule), and the valve bank and the guards make dozens of these
    calls per step. The comparison keeps ``fmax``'s result for every input: the larger
    value, ``y`` on a tie (as glibc, so signed zeros agree with the CasADi evaluation), and
    the other operand where one is NaN (``y != y`` is the NaN test).
    """
    def body(m: re.Match[str]) -> str:
        op = ">" if m.group(2) == "fmax" else "<"
        return f"{m.group(1)}  return ((x {op} y) || (y != y)) ? x : y;\n}}"
    return _MIN_MAX_HELPER.sub(body, code)


_REAL_AS_CONDITION = re.compile(r"\((a\d+)\?(a\d+):0\)")
_REAL_NEGATION = re.compile(r"=\(!(a\d+)\);")
_COMPARISON = re.compile(r"=\((a\d+)(<=|<|==|!=|>=|>)(a\d+)\);")


def _explicit_truth_tests(code: str) -> str:
    """Keep booleans and reals apart, as ``-Wconversion`` (clang) and MISRA C want.

    CasADi keeps 0/1 truth values in reals: ``a=(x<y);``, ``a=(!c);``, ``(c?x:0)``. They
    become ``a=((x<y)?1.:0.);``, ``a=((c==0.)?1.:0.);`` and ``((c!=0.)?x:0.)``: the same
    values, NaN included (NaN is true, as NaN != 0), so the C still equals the CasADi
    evaluation bit for bit, but no real is a condition and no truth value a real.
    """
    code = _REAL_AS_CONDITION.sub(r"((\1!=0.)?\2:0.)", code)
    code = _REAL_NEGATION.sub(r"=((\1==0.)?1.:0.);", code)
    return _COMPARISON.sub(r"=((\1\2\3)?1.:0.);", code)


_DECLARATIONS = re.compile(r"^(\s*)casadi_real (a\d+(?:, a\d+)+);$", re.MULTILINE)
_PREFIX_BLOCK = re.compile(r"/\* How to prefix internal symbols \*/\n#ifdef CASADI_CODEGEN_PREFIX\n"
                           r".*?#endif\n", re.DOTALL)
_EXPORT_BLOCK = re.compile(r"/\* Symbol visibility in DLLs \*/\n#ifndef CASADI_SYMBOL_EXPORT\n"
                           r".*?\n#endif\n", re.DOTALL)
_PREFIX_DEFINE = re.compile(r"^#define casadi_\w+ CASADI_PREFIX\(\w+\)\n", re.MULTILINE)


def _one_declaration_per_line(code: str) -> str:
    """``casadi_real a0, a1;`` as one declaration a line (MISRA C rule 12.3)."""
    def split(m: re.Match[str]) -> str:
        return "\n".join(f"{m.group(1)}casadi_real {name};" for name in m.group(2).split(", "))
    return _DECLARATIONS.sub(split, code)


_STATIC_FUNCTION = re.compile(r"^static \w+ (casadi_\w+)\(", re.MULTILINE)


def _prefix_static_names(code: str, prefix: str) -> str:
    """Give CasADi's static functions the controller prefix, without its macros.

    CasADi prefixes them by token pasting (MISRA C rule 20.10); the names are written out
    here instead, so that they stay unique across controllers (rule 5.9).
    """
    code = _EXPORT_BLOCK.sub("", _PREFIX_BLOCK.sub("", code))
    code = _PREFIX_DEFINE.sub("", code).replace("/* Add prefix to internal symbols */\n", "")
    for name in sorted(set(_STATIC_FUNCTION.findall(code)), key=len, reverse=True):
        code = re.sub(rf"\b{name}\b", f"{prefix}_{name}", code)
    return code


def _float32_literal(match: re.Match[str]) -> str:
    return c_literal(float(match.group(1)), "float")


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
