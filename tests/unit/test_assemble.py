"""assemble(front end, law): a law of its own becomes a controller with the front end's contract."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import pytest

from k2gen.controllers.assemble import assemble
from k2gen.controllers.front_end import FrontEnd, FrontEndResult
from k2gen.controllers.law import LawResult, Prepared
from k2gen.controllers.reference import ReferenceController
from k2gen.controllers.spec import CalibField, Signal, StatusBit
from k2gen.errors import K2GenError

FRONT = FrontEnd.create()
U_MAX = FRONT.limits.u_max_ma
FIELD = CalibField("u_test_ma", 400.0, 0.0, U_MAX, "mA", "the current the test law asks for")


@dataclass(frozen=True)
class ConstantLaw:
    """A single-stage law: always ``u_test_ma``, reported as ``u_asked``."""

    summary: str = "test law"
    fields: tuple[CalibField, ...] = (FIELD,)
    state: tuple[Signal, ...] = ()
    outputs: tuple[Signal, ...] = (Signal("u_asked", "mA", "what the law asked for"),)
    outputs_from_state: tuple[tuple[str, str], ...] = ()
    status_bits: tuple[StatusBit, ...] = ()

    def initial_state(self, c):
        return []

    def move(self, fe: FrontEndResult, c, x_law) -> LawResult:
        return LawResult(c["u_test_ma"], outputs=[c["u_test_ma"]])


@dataclass(frozen=True)
class CountingLaw:
    """A staged law: ``n_iter`` iterations add 10 mA each; it counts its samples."""

    summary: str = "test law"
    fields: tuple[CalibField, ...] = ()
    state: tuple[Signal, ...] = (Signal("n_samples", "-", "samples since init"),)
    outputs: tuple[Signal, ...] = (Signal("n_samples", "-", "samples since init"),)
    outputs_from_state: tuple[tuple[str, str], ...] = (("n_samples", "n_samples"),)
    status_bits: tuple[StatusBit, ...] = (StatusBit(8, "TEST_FAILED", "never"),)
    n_iter: int = 3

    def initial_state(self, c):
        return [0.0]

    def prepare(self, fe, c, x_law) -> Prepared:
        return Prepared([x_law[0]], ca.SX(0.0))

    def iteration(self, name, prepared, real) -> ca.Function:
        it = ca.SX.sym("it")
        return ca.Function(name, [it], [it + 10.0], ["it"], ["it_next"])

    def finish(self, carry, it, c, calib_ok, x_law, u_hold_ma) -> LawResult:
        return LawResult(it, ca.SX(1.0), [carry[0] + 1.0])


def test_a_single_stage_law_gets_the_front_ends_gate_and_status() -> None:
    spec = assemble(FRONT, ConstantLaw(), "k2_test")
    assert spec.solver is None and "u_test_ma" in spec.calib_names
    assert spec.state == FRONT.state and [b.bit for b in spec.status_bits] == [0, 1, 2, 3, 4]
    ref = ReferenceController("k2_test", spec=spec)
    assert ref.step(0.0, 10.0) == (400.0, 0)
    assert ref.outputs()["u_asked"] == 400.0
    assert ref.step(0.0, 0.0) == (0.0, 0)  # at or below r_open_bar: clutch open
    # a broken relation: the last valid calibration goes on, status bit 2 says so
    ref.set_calibration({"gain_factor_min": 2.0, "gain_factor_max": 1.5}, validate=False)
    assert ref.step(0.0, 10.0) == (400.0, 4)
    # with no valid calibration since init, the valve stays closed
    ref.reset()
    assert ref.step(0.0, 10.0) == (0.0, 4)


def test_a_staged_law_iterates_and_keeps_its_state_after_the_front_ends() -> None:
    spec = assemble(FRONT, CountingLaw(), "k2_test", "float")
    assert spec.real == "float" and spec.solver.n_iter == 3
    assert spec.state[-1].name == "n_samples" and spec.state[:-1] == FRONT.state
    assert spec.solver.finish.name_in() == ["x", "carry", "it", "calib", "calib_ok"]
    ref = ReferenceController("k2_test", spec=spec)
    for n in (1, 2):
        assert ref.step(0.0, 10.0) == (30.0, 0)
        assert ref.outputs()["n_samples"] == n


def test_bad_precision_and_incomplete_laws_are_refused() -> None:
    with pytest.raises(K2GenError, match="real"):
        assemble(FRONT, ConstantLaw(), "k2_test", "half")
    with pytest.raises(TypeError, match="neither move"):
        assemble(FRONT, object(), "k2_test")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="state entries"):
        assemble(FRONT, CountingLaw(outputs_from_state=()), "k2_test")


def test_unknown_estimator_is_refused() -> None:
    with pytest.raises(K2GenError, match="estimator"):
        FrontEnd.create(estimator="rls")


@dataclass(frozen=True)
class ReadsContractLaw(ConstantLaw):
    """Asks for a current read from a field only the C contract may read."""

    def move(self, fe: FrontEndResult, c, x_law) -> LawResult:
        return LawResult(c[FRONT.contract_only[0]], outputs=[c["u_test_ma"]])


def test_a_law_that_reads_a_field_the_step_does_not_check_is_refused() -> None:
    # the C checks only the step's fields every sample: a torn write of a contract-only or
    # init-only field would reach the law unchecked
    with pytest.raises(K2GenError, match=FRONT.contract_only[0]):
        assemble(FRONT, ReadsContractLaw(), "k2_test")


def test_an_architecture_sets_the_default_of_a_front_end_field() -> None:
    own = FrontEnd.create(defaults={"bank_nominal_others": 1.0, "r_open_bar": 0.5})
    fields = {f.name: f for f in own.calibration((FIELD,))[0]}
    base = {f.name: f for f in FRONT.calibration((FIELD,))[0]}
    assert fields["bank_nominal_others"].default == 1.0
    assert fields["r_open_bar"].default == 0.5  # a guard's field too
    assert base["bank_nominal_others"].default == 0.75
    # nothing else moves: the same fields in the same order, the same ranges
    assert list(fields) == list(base)
    assert all(fields[n] == base[n] for n in base if n not in {"bank_nominal_others",
                                                                "r_open_bar"})
    spec = assemble(own, ConstantLaw(), "k2_test")
    assert spec.default_calibration()["bank_nominal_others"] == 1.0


def test_a_default_for_no_front_end_field_out_of_range_or_against_a_relation_is_refused(
) -> None:
    with pytest.raises(K2GenError, match="u_test_ma = 1.0 is invalid: allowed a field of the "
                                         "front end"):
        FrontEnd.create(defaults={"u_test_ma": 1.0})  # a law's field has its own default
    with pytest.raises(K2GenError, match="allowed 0.0 <= bank_nominal_others <= 1.0"):
        FrontEnd.create(defaults={"bank_nominal_others": 1.5})
    with pytest.raises(K2GenError, match="bank_nominal_others = nan"):
        FrontEnd.create(defaults={"bank_nominal_others": float("nan")})
    with pytest.raises(K2GenError, match="allowed 0.0 < gain_factor_min"):
        FrontEnd.create(defaults={"gain_factor_min": 0.0})  # an open bound
    # each value in range, the pair not: a default calibration must pass its own checks
    with pytest.raises(K2GenError, match="gain_factor_min < gain_factor_max by default"):
        FrontEnd.create(defaults={"gain_factor_min": 1.0, "gain_factor_max": 1.0})
