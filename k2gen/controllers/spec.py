"""What a generated controller is made of: calibration table, state, outputs, functions."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property

import casadi as ca

from k2gen.actuator.model import Limits
from k2gen.errors import K2GenError

REAL_TYPES = ("double", "float")


@dataclass(frozen=True)
class CalibField:
    """One calibration scalar: default, allowed interval, unit and meaning.

    The interval is closed unless ``lo_open``/``hi_open`` say otherwise; the same
    table drives the Python validation, the C range check (status bit 2), the
    header comments and the A2L limits.
    """

    name: str
    default: float
    lo: float
    hi: float
    unit: str
    doc: str
    lo_open: bool = False
    hi_open: bool = False

    def allowed(self) -> str:
        """The interval in words, e.g. ``0 < gamma <= 1``."""
        lo_op = "<" if self.lo_open else "<="
        hi_op = "<" if self.hi_open else "<="
        return f"{self.lo!r} {lo_op} {self.name} {hi_op} {self.hi!r}"

    def contains(self, value: float) -> bool:
        """Whether ``value`` is finite and inside the interval."""
        if not math.isfinite(value):
            return False
        above = value > self.lo if self.lo_open else value >= self.lo
        below = value < self.hi if self.hi_open else value <= self.hi
        return above and below



@dataclass(frozen=True)
class CrossCheck:
    """An order relation between two calibration fields: ``lower < upper`` (or <=)."""

    lower: str
    upper: str
    strict: bool = True

    def describe(self) -> str:
        """The relation in words."""
        return f"{self.lower} {'<' if self.strict else '<='} {self.upper}"

    def holds(self, values: Mapping[str, float]) -> bool:
        """Whether the relation holds for plain numbers."""
        lo, hi = values[self.lower], values[self.upper]
        return lo < hi if self.strict else lo <= hi


_OPS = {"<": lambda a, b: a < b, "<=": lambda a, b: a <= b,
        ">": lambda a, b: a > b, ">=": lambda a, b: a >= b}


@dataclass(frozen=True)
class CalibTest:
    """One comparison of the per-step calibration check: ``field op bound``.

    ``bound`` is a number or the name of another field. NaN fails every test, in
    Python as in C, so the rendered C check and :meth:`holds` agree exactly.
    """

    field: str
    op: str
    bound: str | float

    def holds(self, values: Mapping[str, float]) -> bool:
        """Whether the comparison holds for plain numbers."""
        rhs = values[self.bound] if isinstance(self.bound, str) else self.bound
        return bool(_OPS[self.op](values[self.field], rhs))


def calib_tests(fields: tuple[CalibField, ...], cross: tuple[CrossCheck, ...],
                skip: tuple[str, ...] = ()) -> tuple[CalibTest, ...]:
    """The comparisons that make up a calibration check, fields in ``skip`` left out."""
    tests = []
    for f in fields:
        if f.name in skip:
            continue
        tests.append(CalibTest(f.name, ">" if f.lo_open else ">=", f.lo))
        tests.append(CalibTest(f.name, "<" if f.hi_open else "<=", f.hi))
    for cc in cross:
        if cc.lower in skip or cc.upper in skip:
            continue
        tests.append(CalibTest(cc.lower, "<" if cc.strict else "<=", cc.upper))
    return tuple(tests)


@dataclass(frozen=True)
class Signal:
    """A named scalar of the state or of the output struct.

    ``lo`` and ``hi`` bound what a state entry can hold; the C contract restarts a state
    whose entry is outside them (or not finite) and flags STATE_RESTARTED.
    """

    name: str
    unit: str
    doc: str
    lo: float = -math.inf
    hi: float = math.inf

    @property
    def bounded(self) -> bool:
        """Whether the entry has a range of its own beyond being finite."""
        return math.isfinite(self.lo) or math.isfinite(self.hi)


@dataclass(frozen=True)
class Hypothesis:
    """One hypothesis of the valve bank: what ``out.hypothesis`` names when it is in use."""

    base: str
    delay_samples: int
    lag_field: str  # the calibration field that holds its current-lag pole


@dataclass(frozen=True)
class StatusBit:
    """One bit of ``out.status``: what happened, and what the integrator does about it."""

    bit: int
    name: str
    doc: str
    reaction: str = ""

    def measurement(self, word: str) -> str:
        """The name of this bit's own A2L MEASUREMENT (and MDF channel) in status ``word``.

        >>> StatusBit(9, "QP_INCOMPLETE", "").measurement("k2_cmpc_out_inst.status")
        'k2_cmpc_out_inst.status.QP_INCOMPLETE'
        """
        return f"{word}.{self.name}"


@dataclass(frozen=True)
class SolverStages:
    """A step made of three CasADi functions, the middle one called in a loop of ``n_iter``.

    ``prepare(x, calib, calib_ok, p_meas, p_ref) -> ([data,] carry, iterate)``,
    ``iterate([data,] it) -> it`` (at most ``n_iter`` times: a QP solver's loop ends once its
    problem is solved), and
    ``finish(x, carry, it, calib, calib_ok) -> (x_next, u, status, pred_error)``, ``calib``
    the calibration vector (every field, in the struct's order).
    ``data`` is what every iteration reads and none changes (k2_cmpc's QP); an iteration
    that carries all it needs in its iterate (k2_alqr's doubling) has none. ``work_index``,
    when not None, is the iterate's entry that is 0 once a further iteration changes nothing
    (the C ends the iterations there; the composition here runs them all, to the same result).
    """

    prepare: ca.Function
    iterate: ca.Function
    n_iter: int
    finish: ca.Function
    work_index: int | None = None

    @property
    def has_data(self) -> bool:
        """Whether the iterations read a constant data vector."""
        return self.iterate.n_in() == 2

    def composed_step(self, prefix: str) -> ca.Function:
        """The whole step as one MX function calling the stages: the Python reference."""
        prep_in = [ca.MX.sym(self.prepare.name_in(i), self.prepare.sparsity_in(i))
                   for i in range(self.prepare.n_in())]
        prepared = self.prepare(*prep_in)
        data = prepared[:-2]
        carry, it = prepared[-2], prepared[-1]
        for _ in range(self.n_iter):
            it = self.iterate(*data, it)
        names = [self.prepare.name_in(i) for i in range(self.prepare.n_in())]
        by_name = dict(zip(names, prep_in, strict=True))
        finish_args = [by_name["x"], carry, it, by_name["calib"], by_name["calib_ok"]]
        outs = self.finish(*finish_args)
        return ca.Function(f"{prefix}_casadi_step", prep_in, list(outs), names,
                           ["x_next", "u", "status", "pred_error"])


@dataclass(frozen=True)
class ControllerSpec:
    """Everything codegen, SIL and the docs need to know about one controller.

    Attributes
    ----------
    prefix : str
        C prefix of every exported symbol, and the folder name in ``generated/``.
    real : str
        ``"double"`` or ``"float"``: the C type of every real number.
    limits : Limits
        U_max, P_max and Ts the controller was generated for.
    calib : tuple of CalibField
        Calibration scalars, in the order of the C struct.
    cross_checks : tuple of CrossCheck
        Relations between calibration fields.
    state : tuple of Signal
        Persistent memory, in the order of the state vector.
    outputs : tuple of Signal
        Fields of the output struct after ``u`` and ``status``.
    status_bits : tuple of StatusBit
        Meaning of each bit of ``out.status``.
    step, init : casadi.Function
        ``step(x, calib, calib_ok, p_meas, p_ref) -> (x_next, u, status, outputs...)``
        and ``init(calib) -> x0``: ``calib`` is one vector, every field of ``calib`` in
        order (:meth:`calib_vector`), the C's slot of reals. ``calib_ok`` is 1 when every
        test of ``step_tests`` holds: the C contract layer computes it with plain comparisons
        (cheap, readable C) and the Python reference with :meth:`calib_ok`.
    summary : str
        One paragraph for the header comment: what the controller does and why its
        default calibration is what it is.
    outputs_from_state : tuple of (str, str)
        Output fields that are copies of a state entry after the step: (output, state).
        The step function does not return them a second time.
    contract_only : tuple of str
        Calibration fields only the C contract around the step reads (the safe reaction,
        the restart): checked every step with the others, never read by the step function.
    init_only : tuple of str
        Calibration fields only init reads; init projects them, step does not check them.
    solver : SolverStages or None
        For controllers with an iterative solver: the stages the C step is made of.
        ``step`` is then their composition, evaluated by the Python reference.
    actuator : str
        The model file the defaults were derived from, with its SHA-256 (empty for the
        built-in calibration).
    hypotheses : tuple of Hypothesis
        The valve bank's hypotheses by index: ``out.hypothesis`` decoded.

    """

    prefix: str
    real: str
    limits: Limits
    calib: tuple[CalibField, ...]
    cross_checks: tuple[CrossCheck, ...]
    state: tuple[Signal, ...]
    outputs: tuple[Signal, ...]
    status_bits: tuple[StatusBit, ...]
    step: ca.Function
    init: ca.Function
    summary: str
    outputs_from_state: tuple[tuple[str, str], ...] = ()
    init_only: tuple[str, ...] = ()
    contract_only: tuple[str, ...] = ()
    solver: SolverStages | None = None
    actuator: str = ""
    hypotheses: tuple[Hypothesis, ...] = ()

    @cached_property
    def step_tests(self) -> tuple[CalibTest, ...]:
        """The calibration check run every step (fields used by init only are left out)."""
        return calib_tests(self.calib, self.cross_checks, self.init_only)

    @property
    def step_calib_names(self) -> tuple[str, ...]:
        """Calibration fields the step function reads, in order (not init's or the contract's)."""
        skip = {*self.init_only, *self.contract_only}
        return tuple(n for n in self.calib_names if n not in skip)

    def measurement(self, output: str) -> str:
        """The A2L MEASUREMENT (and MDF channel) of field ``output`` of the output instance.

        The integrator's ``<prefix>_out`` instance must be called ``<prefix>_out_inst``.
        """
        return f"{self.prefix}_out_inst.{output}"

    def calib_vector(self, values: Mapping[str, float]) -> list[float]:
        """The calibration input of the step and init functions: every field, in order."""
        return [values[n] for n in self.calib_names]

    def calib_ok(self, values: Mapping[str, float]) -> bool:
        """The per-step calibration check on plain numbers, as the C computes it."""
        return all(t.holds(values) for t in self.step_tests)

    @property
    def step_outputs(self) -> tuple[Signal, ...]:
        """Outputs the step function returns itself (after ``u`` and ``status``)."""
        copied = {o for o, _ in self.outputs_from_state}
        return tuple(s for s in self.outputs if s.name not in copied)

    @property
    def calib_names(self) -> tuple[str, ...]:
        """Names of the calibration fields, in struct order."""
        return tuple(f.name for f in self.calib)

    def default_calibration(self) -> dict[str, float]:
        """The default calibration as a plain dict."""
        return {f.name: f.default for f in self.calib}

    def calibration(self, overrides: Mapping[str, float] | None = None) -> dict[str, float]:
        """A validated calibration: the defaults with ``overrides``.

        Raises
        ------
        K2GenError
            For an unknown field, a value outside its interval, or a
            broken relation between two fields; nothing is changed.

        Examples
        --------
        >>> from k2gen.controllers import get_spec
        >>> spec = get_spec("k2_ampc")
        >>> spec.calibration({"gamma": 0.1})["gamma"]
        0.1

        """
        values = self.default_calibration()
        for name, value in (overrides or {}).items():
            if name not in values:
                raise K2GenError(name, f"a calibration field of {self.prefix}: "
                                 f"{', '.join(self.calib_names)}", value)
            values[name] = value
        return validate_calibration(self, values)


def validate_calibration(spec: ControllerSpec, values: Mapping[str, float]) -> dict[str, float]:
    """Check every field against its interval and every cross relation.

    Raises
    ------
    K2GenError
        Naming the first offending field and its allowed range.

    """
    out: dict[str, float] = {}
    for f in spec.calib:
        if f.name not in values:
            raise K2GenError(f.name, "present in the calibration", None)
        raw = values[f.name]
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            raise K2GenError(f.name, f"a number, {f.allowed()}", raw)
        value = float(raw)
        if not f.contains(value):
            raise K2GenError(f.name, f.allowed(), value)
        out[f.name] = value
    for check in spec.cross_checks:
        if not check.holds(out):
            raise K2GenError(check.upper, check.describe(), out[check.upper])
    unknown = set(values) - set(out)
    if unknown:
        name = sorted(unknown)[0]
        raise K2GenError(name, f"a calibration field of {spec.prefix}", values[name])
    return out
