"""C of one CasADi SX function, written by k2gen from the function's instruction list.

CasADi's own code generator prints every operation as it evaluates it: a selection
``if_else(c, x, y)`` becomes ``c ? x : 0``, ``!c``, ``!c ? y : 0`` and a sum (five lines, two
branches), every comparison is stored as a real 0/1, and ``fmin``/``fmax`` are calls to
helpers. This emitter walks the same instructions and prints them as an engineer would,
without changing a single result:

- a comparison, ``!`` and the product of two comparisons are C truth values, used directly
  as the condition of a selection and turned into a real 0/1 only where arithmetic uses it;
- ``if_else(c, x, y)`` is one ternary. CasADi computes it as ``(c ? x : 0) + (!c ? y : 0)``,
  whose result is ``x + 0`` or ``0 + y``: the ternary keeps the ``+ 0.0`` (it turns a
  negative zero into a positive one, as the sum does), so the C equals CasADi's
  evaluation bit for bit (a NaN result is NaN; IEEE leaves its sign open);
- ``fmin``/``fmax`` are ternaries with CasADi's rules (the first operand on a tie, the
  other operand when one is NaN), one comparison when the second operand is a constant;
- every constant is a literal at its use; every other value is a local, which a later
  value reuses once the value is dead (a few dozen locals, as in CasADi's own code: a
  static analyser's value tracking then takes seconds, not minutes).

For the float32 twin every literal is a float literal and every libm call its ``f``
version, so no double arithmetic is left.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import casadi as ca

from k2gen.codegen.context import c_literal
from k2gen.errors import K2GenError

_BINARY = {ca.OP_ADD: "+", ca.OP_SUB: "-", ca.OP_MUL: "*", ca.OP_DIV: "/"}
_COMPARISON = {ca.OP_LT: "<", ca.OP_LE: "<=", ca.OP_EQ: "==", ca.OP_NE: "!="}
_LIBM = {ca.OP_SQRT: "sqrt", ca.OP_EXP: "exp", ca.OP_FABS: "fabs"}
#: CasADi's fmin/fmax keep the first operand on a tie (signed zeros: fmin(0, -0) is 0,
#: where glibc's is -0) and the other operand where one is NaN
_MIN_MAX = {ca.OP_FMIN: "<=", ca.OP_FMAX: ">="}
_OP_NAMES = {getattr(ca, n): n for n in dir(ca) if n.startswith("OP_")}
#: a function's instructions: (operation, inputs, outputs, constant), CasADi's numbering
_Code = list[tuple[int, list[int], list[int], float]]


@dataclass
class _Value:
    """One value of the function: a C expression, real or truth value."""

    expr: str
    truth: bool = False     # a C truth value (bool), not a real
    constant: bool = False  # a literal (never NaN)


@dataclass
class _Emitter:
    """State of one function's emission."""

    fn: ca.Function
    real: str
    ctype: str
    values: dict[int, _Value] = field(default_factory=dict)
    #: (C type, SSA name, expression) of a local, or (None, None, statement)
    lines: list[tuple[str | None, str | None, str]] = field(default_factory=list)

    def lit(self, value: float) -> str:
        text = c_literal(value, self.real)
        return f"({text})" if text.startswith("-") else text

    def libm(self, name: str) -> str:
        return f"{name}f" if self.real == "float" else name

    def condition(self, w: int) -> str:
        """Value ``w`` as a C condition: a truth value as it is, a real as ``!= 0``."""
        v = self.values[w]
        return v.expr if v.truth else f"({v.expr} != {self.lit(0.0)})"

    def as_real(self, w: int) -> str:
        """Value ``w`` as a real: a truth value becomes 1 or 0."""
        v = self.values[w]
        if not v.truth:
            return v.expr
        return f"({v.expr} ? {self.lit(1.0)} : {self.lit(0.0)})"

    def define(self, w: int, expr: str) -> None:
        """A real local for value ``w``."""
        name = f"w{w}"
        self.lines.append((self.ctype, name, expr))
        self.values[w] = _Value(name)

    def define_truth(self, w: int, expr: str, uses: int) -> None:
        """A truth value: a local when used more than once, else inline at its use."""
        if uses > 1:
            name = f"b{w}"
            self.lines.append(("bool", name, expr))
            self.values[w] = _Value(name, truth=True)
        else:
            self.values[w] = _Value(expr, truth=True)


def _instructions(fn: ca.Function) -> _Code:
    return [(fn.instruction_id(k), list(fn.instruction_input(k)),
             list(fn.instruction_output(k)), fn.instruction_constant(k))
            for k in range(fn.n_instructions())]


def _single_assignment(fn: ca.Function) -> ca.Function:
    """``fn`` with each repeated subexpression once and a work entry per operation."""
    inputs = fn.sx_in()
    return ca.Function(fn.name(), inputs, fn.call(inputs), fn.name_in(), fn.name_out(),
                       {"cse": True, "live_variables": False})


def _use_counts(code: _Code) -> dict[int, int]:
    uses: dict[int, int] = {}
    for op, ins, _, _ in code:
        if op in (ca.OP_INPUT, ca.OP_CONST):
            continue
        for w in ins:
            uses[w] = uses.get(w, 0) + 1
    return uses


@dataclass
class _Writes:
    """The output writes, each placed right after its value is computed.

    A value then dies at once instead of living until CasADi's output instructions at the
    end (the compiler spills fewer registers). A write to the in-place output waits until
    the in-place input's same entry has had its last read.
    """

    by_value: dict[int, list[tuple[int, int]]]
    in_place: tuple[int, int] | None
    reads_left: dict[int, int]
    pending: dict[int, list[str]] = field(default_factory=dict)

    @classmethod
    def plan(cls, code: _Code, uses: dict[int, int],
             in_place: tuple[int, int] | None) -> _Writes:
        by_value: dict[int, list[tuple[int, int]]] = {}
        reads_left: dict[int, int] = {}
        for op, ins, outs, _ in code:
            if op == ca.OP_OUTPUT:
                by_value.setdefault(ins[0], []).append((outs[0], outs[1]))
            elif (op == ca.OP_INPUT and in_place is not None and ins[0] == in_place[0]
                  and uses.get(outs[0], 0) > 0):
                reads_left[ins[1]] = reads_left.get(ins[1], 0) + 1
        return cls(by_value, in_place, reads_left)

    def after_read(self, entry: int, lines: list) -> None:
        """The in-place input's ``entry`` was read: the writes waiting for its last read."""
        self.reads_left[entry] -= 1
        if self.reads_left[entry] == 0:
            lines += [(None, None, text) for text in self.pending.pop(entry, [])]

    def after_value(self, w: int, expr: str, lines: list) -> None:
        """Value ``w`` (C expression ``expr``) is computed: the outputs that hold it."""
        for o, nz in self.by_value.get(w, []):
            text = f"res[{o}][{nz}] = {expr};"
            if (self.in_place is not None and o == self.in_place[1]
                    and self.reads_left.get(nz, 0) > 0):
                self.pending.setdefault(nz, []).append(text)
            else:
                lines.append((None, None, text))


def _live_use_counts(code: _Code,
                     fused: dict[int, tuple[int, int, int]]) -> dict[int, int]:
    """How often each value is read once the selections are fused.

    A backward pass from the outputs: a fused sum reads its condition and its two
    operands, not its two products; a value nothing live reads is not printed.
    """
    uses: dict[int, int] = {}
    for op, ins, outs, _ in reversed(code):
        if op in (ca.OP_INPUT, ca.OP_CONST):
            continue
        if op != ca.OP_OUTPUT and uses.get(outs[0], 0) == 0:
            continue
        for w in fused.get(outs[0], ins) if op != ca.OP_OUTPUT else ins:
            uses[w] = uses.get(w, 0) + 1
    return uses


def _fused_selections(code: _Code,
                      uses: dict[int, int]) -> dict[int, tuple[int, int, int]]:
    """Sums that are CasADi's ``if_else``: output -> (condition, if true, if false).

    ``(c ? x : 0) + (!c ? y : 0)`` with both products used nowhere else.
    """
    defs = {outs[0]: (op, ins) for op, ins, outs, _ in code if op != ca.OP_OUTPUT}
    fused = {}
    for op, ins, outs, _ in code:
        if op != ca.OP_ADD or ins[0] == ins[1]:
            continue
        a, b = (defs.get(w, (None, [])) for w in ins)
        if a[0] != ca.OP_IF_ELSE_ZERO or b[0] != ca.OP_IF_ELSE_ZERO:
            continue
        if uses.get(ins[0]) != 1 or uses.get(ins[1]) != 1:
            continue
        (ca_, xa), (cb, yb) = a[1], b[1]
        if defs.get(cb, (None, []))[0] == ca.OP_NOT and defs[cb][1][0] == ca_:
            fused[outs[0]] = (ca_, xa, yb)
        elif defs.get(ca_, (None, []))[0] == ca.OP_NOT and defs[ca_][1][0] == cb:
            fused[outs[0]] = (cb, yb, xa)
    return fused


def function_c(fn: ca.Function, c_name: str, real: str, ctype: str,
               in_place: tuple[int, int] | None = None) -> str:
    """``static void <c_name>(const <ctype> *const *arg, <ctype> *const *res)``.

    ``arg[i]`` points at input ``i``'s entries and ``res[i]`` at output ``i``'s, as in a
    CasADi function; every output is written, dense. With ``in_place = (i, o)`` output
    ``o`` may be the same memory as input ``i`` (the state updated where it is): an entry
    of the output is then written only after the same entry of the input has been read.

    Raises
    ------
    K2GenError
        For an operation the emitter does not know (it names it) or a non-finite constant.

    """
    g = _single_assignment(fn)
    code = _instructions(g)
    uses = _use_counts(code)
    fused = _fused_selections(code, uses)
    uses = _live_use_counts(code, fused)
    em = _Emitter(g, real, ctype)
    writes = _Writes.plan(code, uses, in_place)
    reads_arg = False
    for op, ins, outs, const in code:
        w = outs[0]
        if op == ca.OP_OUTPUT:
            continue  # written after its value (_Writes)
        if op == ca.OP_CONST:
            em.values[w] = _Value(em.lit(const), constant=True)
        elif uses.get(w, 0) == 0:
            continue  # read only by the products of a fused selection
        elif op == ca.OP_INPUT:
            reads_arg = True
            em.define(w, f"arg[{ins[0]}][{ins[1]}]")
            if in_place is not None and ins[0] == in_place[0]:
                writes.after_read(ins[1], em.lines)
        else:
            _emit_operation(em, op, ins, w, uses.get(w, 0), fused.get(w))
        writes.after_value(w, em.as_real(w), em.lines)
    if writes.pending:  # every entry of the in-place input is read, so none can be left
        raise K2GenError(f"the in-place writes of {fn.name()}", "all emitted",
                         sorted(writes.pending))
    body = _reuse_locals(em.lines, ctype)
    if not reads_arg:
        body.insert(0, "  (void)arg;")
    head = (f"/* {fn} */\nstatic void {c_name}(const {ctype} *const *arg, {ctype} *const *res)"
            "\n{")
    return "\n".join([head, *body, "}"]) + "\n"


_SSA_NAME = re.compile(r"\b[wb]\d+\b")


def _reuse_locals(statements: list[tuple[str | None, str | None, str]], ctype: str
                  ) -> list[str]:
    """The statements in C, each value in a local that the values before it have left.

    The emitter names every value once (static single assignment); a function of a
    thousand values would then declare a thousand locals, which the compiler does not mind
    but a static analyser's value tracking does (cppcheck takes minutes instead of
    seconds). A value's local is free again after its last reader, as in CasADi's own code;
    reals are ``aN``, truth values ``bN``, declared at the top.
    """
    last_use: dict[str, int] = {}
    for i, (_, _, expr) in enumerate(statements):
        for name in _SSA_NAME.findall(expr):
            last_use[name] = i
    pools: dict[str, tuple[str, list[str]]] = {ctype: ("a", []), "bool": ("b", [])}
    count = {ctype: 0, "bool": 0}
    local: dict[str, str] = {}
    body = []
    for i, (kind, name, expr) in enumerate(statements):
        text = _SSA_NAME.sub(lambda m: local[m.group(0)], expr)
        # in the order they appear (not a set's: its order changes from run to run)
        for used in dict.fromkeys(_SSA_NAME.findall(expr)):
            if last_use[used] == i:
                pools[ctype if used[0] == "w" else "bool"][1].append(local[used])
        if kind is None or name is None:
            body.append(f"  {text}")
            continue
        letter, free = pools[kind]
        if free:
            local[name] = free.pop()
        else:
            local[name] = f"{letter}{count[kind]:03d}"
            count[kind] += 1
        body.append(f"  {local[name]} = {text};")
    declarations = [f"  {kind} {pools[kind][0]}{k:03d};" for kind in (ctype, "bool")
                    for k in range(count[kind])]
    return [*declarations, *body]


def _emit_operation(em: _Emitter, op: int, ins: list[int], w: int, uses: int,
                    selection: tuple[int, int, int] | None) -> None:
    """One operation's local (or inline truth value)."""
    if selection is not None:
        c, x, y = selection
        em.define(w, f"({em.condition(c)} ? {em.as_real(x)} : {em.as_real(y)}) + "
                     f"{em.lit(0.0)}")
    elif op in _COMPARISON:
        em.define_truth(w, f"({em.as_real(ins[0])} {_COMPARISON[op]} {em.as_real(ins[1])})",
                        uses)
    elif op == ca.OP_NOT:
        em.define_truth(w, f"(!{em.condition(ins[0])})" if em.values[ins[0]].truth
                        else f"({em.as_real(ins[0])} == {em.lit(0.0)})", uses)
    elif op in (ca.OP_AND, ca.OP_OR):
        sym = "&&" if op == ca.OP_AND else "||"
        em.define_truth(w, f"({em.condition(ins[0])} {sym} {em.condition(ins[1])})", uses)
    elif op == ca.OP_MUL and all(em.values[i].truth for i in ins):
        # the product of two 0/1 values is their conjunction, exactly
        em.define_truth(w, f"({em.condition(ins[0])} && {em.condition(ins[1])})", uses)
    elif op == ca.OP_IF_ELSE_ZERO:
        em.define(w, f"{em.condition(ins[0])} ? {em.as_real(ins[1])} : {em.lit(0.0)}")
    else:
        em.define(w, _real_expression(em, op, ins))


def _real_expression(em: _Emitter, op: int, ins: list[int]) -> str:
    x = [em.as_real(i) for i in ins]
    if op in _BINARY:
        return f"{x[0]} {_BINARY[op]} {x[1]}"
    if op in _MIN_MAX:
        test = f"({x[0]} {_MIN_MAX[op]} {x[1]})"
        if em.values[ins[1]].constant:
            return f"{test} ? {x[0]} : {x[1]}"  # a constant second operand is never NaN
        return f"({test} || ({x[1]} != {x[1]})) ? {x[0]} : {x[1]}"
    simple = {
        ca.OP_NEG: lambda: f"-({x[0]})",
        ca.OP_SQ: lambda: f"{x[0]} * {x[0]}",
        ca.OP_TWICE: lambda: f"{em.lit(2.0)} * {x[0]}",
        ca.OP_INV: lambda: f"{em.lit(1.0)} / {x[0]}",
        ca.OP_ASSIGN: lambda: x[0],
    }
    if op in simple:
        return simple[op]()
    if op in _LIBM:
        return f"{em.libm(_LIBM[op])}({x[0]})"
    raise K2GenError(f"operation {_OP_NAMES.get(op, op)} in {em.fn.name()}",
                     "one of the operations k2gen's C emitter prints", None)


_KIND_PATTERNS = (
    (re.compile(r"^\s*res\[\d+\]\[\d+\] = "), "writing the outputs and the state"),
    (re.compile(r"^\s*a\d+ = arg\[\d+\]\[\d+\];$"), "reading the state and the calibration"),
    (re.compile(r"^\s*b\d+ = "), "tests kept as truth values"),
    (re.compile(r" = \(*(\S+) (<=|>=) (\S+)\)( \|\| \(\3 != \3\)\))? \? \1 : \3;$"),
     "min/max: clamps, dead zones, guards"),
    (re.compile(r" = \(.* \? .*\) \+ \(?-?0\.0(e\+00f)?\)?;$"), "selections (if_else)"),
    (re.compile(r" = .* \? .* : \(?0\.0(e\+00f)?\)?;$"),
     "selections of a value or zero (one-hot picks)"),
    (re.compile(r"\? 1\.0(e\+00f)? : 0\.0(e\+00f)?\)"), "arithmetic on tests (0/1 values)"),
    (re.compile(r"^\s*a\d+ = "), "arithmetic and libm calls"),
)


def statement_kind(line: str) -> str:
    """What one line printed by :func:`function_c` does, for the bench's cost split.

    Examples
    --------
    >>> statement_kind("  a007 = (b005 ? a003 : a006) + 0.0;")
    'selections (if_else)'
    >>> statement_kind("  a009 = (a008 <= 1.0) ? a008 : 1.0;")
    'min/max: clamps, dead zones, guards'

    """
    for pattern, kind in _KIND_PATTERNS:
        if pattern.search(line):
            return kind
    return "function entry and exit"
