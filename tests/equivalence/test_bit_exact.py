"""The generated C against its own CasADi function, bit for bit, on random and edge inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from k2gen.controllers import catalogue
from k2gen.controllers.contract import Contract
from k2gen.controllers.reference import ReferenceController
from k2gen.native.ffi import CController
from tests.conftest import tiered

EDGE = [0.0, -0.0, 42.0, 46.2, 46.200000001, -2.1, -2.1000001, 1e300, -1e300,
        math.nan, math.inf, -math.inf, 5e-324, 21.0]


def _inputs(seed: int, n: int) -> list[tuple[float, float]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        kind = rng.integers(0, 4)
        if kind == 0:
            out.append((float(rng.choice(EDGE)), float(rng.uniform(0, 42))))
        elif kind == 1:
            out.append((float(rng.uniform(-1, 44)), float(rng.choice(EDGE))))
        else:
            out.append((float(rng.uniform(-1, 44)), float(rng.uniform(-1, 44))))
    return out


def _same(a: float, b: float) -> bool:
    return np.float64(a).tobytes() == np.float64(b).tobytes()


DOUBLE = catalogue.prefixes("double")


#: every controller on the first seed's 3000 inputs in ``make test``, on all three in
#: ``make check``
SEEDS = [1, pytest.param(2, marks=pytest.mark.slow), pytest.param(3, marks=pytest.mark.slow)]


@pytest.mark.parametrize("prefix", DOUBLE)
@pytest.mark.parametrize("seed", SEEDS)
def test_step_equals_casadi_bit_for_bit(prefix: str, seed: int) -> None:
    c, ref = CController(prefix), ReferenceController(prefix)
    for p_meas, p_ref in _inputs(seed, 3000):
        uc, sc = c.step(p_meas, p_ref)
        ur, sr = ref.step(p_meas, p_ref)
        assert _same(uc, ur) and sc == sr, (p_meas, p_ref)
        assert all(_same(a, b) for a, b in zip(c.state, ref.state, strict=True))
        oc, orf = c.outputs(), ref.outputs()
        assert all(_same(oc[k], orf[k]) for k in orf)


def test_init_equals_casadi_for_an_initial_covariance_outside_its_bounds() -> None:
    for cov_init in (1e-12, 1e5, math.nan):
        c, ref = CController("k2_ampc_kf"), ReferenceController("k2_ampc_kf")
        for ctrl in (c, ref):
            ctrl.set_calibration({"cov_init": cov_init}, validate=False)
            ctrl.reset()
        assert c.state == ref.state
        names = [s.name for s in c.spec.state]
        cal = c.calibration
        for entry in ("cov_11", "cov_22"):
            assert cal["cov_min"] <= c.state[names.index(entry)] <= cal["cov_max"]


#: front-end fields every architecture has, each made invalid in its own way (NaN, a
#: broken relation, out of range, infinite)
FRONT_END_INVALID = [("est_deadband_bar", math.nan), ("gain_factor_min", 0.0),
                     ("gain_factor_max", 0.5), ("m1_r1_u_dz_ma", math.inf),
                     ("m1_r1_p_upper_bar", 1.0), ("m0_r0_pole", 1.0)]
#: per law (the builder's module), law fields made invalid
LAW_INVALID = {"ampc": [("move_weight", -1.0)], "cmpc": [("r_dw", -1.0), ("ref_pole", 1.0)],
               "alqr": [("q_x", 0.0), ("q_i", -1.0)]}


def _law(prefix: str) -> str:
    return str(catalogue.controller(prefix).architecture.builder).split(":")[0].split(".")[-1]


INVALID_CASES = [(p, f, v) for p in DOUBLE
                 for f, v in FRONT_END_INVALID + LAW_INVALID.get(_law(p), [])]


def _equal_states(c: CController, ref: ReferenceController) -> bool:
    return all(_same(a, b) for a, b in zip(c.state, ref.state, strict=True))


@pytest.mark.parametrize("prefix,field,value", INVALID_CASES)
def test_invalid_calibration_equals_casadi(prefix: str, field: str, value: float) -> None:
    """Invalid after a valid one: the last valid one goes on, then the safe reaction."""
    c, ref, untouched = CController(prefix), ReferenceController(prefix), CController(prefix)
    for ctrl in (c, ref, untouched):
        ctrl.step(1.0, 10.0)
    for ctrl in (c, ref):
        ctrl.set_calibration({field: value}, validate=False)
    cal = untouched.calibration
    hold = round(cal["calib_hold_s"] / c.spec.limits.ts_s)
    ramp_ma = cal["safe_ramp_ma_per_s"] * c.spec.limits.ts_s
    u_prev = None
    for k, (p_meas, p_ref) in enumerate(_inputs(7, 300)):
        uc, sc = c.step(p_meas, p_ref)
        ur, sr = ref.step(p_meas, p_ref)
        uu, su = untouched.step(p_meas, p_ref)
        assert _same(uc, ur) and sc == sr and _equal_states(c, ref)
        assert sc & 4 and not su & 4
        if k < hold:  # bridged by the last valid calibration: the command does not move
            assert _same(uc, uu) and not sc & 8
        else:  # the safe reaction: a ramp to 0 mA, never a jump
            assert sc & 8 and uc <= max(0.0, u_prev - ramp_ma) + 1e-9
        u_prev = uc


@pytest.mark.parametrize("prefix", tiered(DOUBLE))
def test_a_calibration_written_back_to_valid_equals_casadi(prefix: str) -> None:
    """Valid, a broken field, the old value again, another valid value, then a change in
    place of the mapping the reference reads: every write is seen at the sample that
    follows it, as in C (the reference checks a calibration again, and builds its vector
    again, only when its values change)."""
    c, ref = CController(prefix), ReferenceController(prefix)
    field, bad = FRONT_END_INVALID[1]
    writes = {40: {field: bad}, 80: {field: c.calibration[field]},
              100: {"bias_gain": 2.0 * c.calibration["bias_gain"]}}
    for k, (p_meas, p_ref) in enumerate(_inputs(10, 200)):
        if k in writes:
            for ctrl in (c, ref):
                ctrl.set_calibration(writes[k], validate=False)
        elif k == 120:
            c.set_calibration({field: bad}, validate=False)
            ref.calibration[field] = bad
        uc, sc = c.step(p_meas, p_ref)
        ur, sr = ref.step(p_meas, p_ref)
        assert _same(uc, ur) and sc == sr and _equal_states(c, ref), k
        assert bool(sc & 4) == (40 <= k < 80 or k >= 120), k


def test_the_contract_takes_a_written_zero_with_its_sign() -> None:
    """-0.0 equals 0.0, but the C copies the bits written: the calibration the contract
    hands on is the one read, sign of a zero included, not the one it checked before."""
    ref = ReferenceController("k2_ampc")
    contract = Contract(ref.spec)
    cal = contract.init(ref.calibration)
    for value in (-0.0, 0.0, -0.0, 0):
        use, calib_ok, _ = contract.read({**cal, "r_open_bar": value})
        assert calib_ok == 1.0
        assert math.copysign(1.0, use["r_open_bar"]) == math.copysign(1.0, value)


@pytest.mark.parametrize("prefix,field,value",
                         [(p, f, v) for p in DOUBLE for f, v in FRONT_END_INVALID[:2]])
def test_invalid_calibration_from_init_keeps_the_valve_closed(prefix: str, field: str,
                                                              value: float) -> None:
    """No valid calibration seen since init: 0 mA, as long as it lasts, and no reaction."""
    c, ref = CController(prefix), ReferenceController(prefix)
    for ctrl in (c, ref):
        ctrl.set_calibration({field: value}, validate=False)
        ctrl.reset()
    for p_meas, p_ref in _inputs(8, 200):
        uc, sc = c.step(p_meas, p_ref)
        ur, sr = ref.step(p_meas, p_ref)
        assert _same(uc, ur) and sc == sr and _equal_states(c, ref)
        assert uc == 0.0 and sc & 4 and not sc & 8


@pytest.mark.parametrize("prefix", DOUBLE)
def test_a_restart_of_a_broken_state_equals_casadi(prefix: str) -> None:
    c, ref = CController(prefix), ReferenceController(prefix)
    names = [s.name for s in c.spec.state]
    faults = {50: (names[0], math.nan), 120: ("hypothesis", 1e6), 200: (names[-1], -math.inf)}
    restarts = 0
    for k, (p_meas, p_ref) in enumerate(_inputs(9, 400)):
        if k in faults:
            for ctrl in (c, ref):
                ctrl.set_state_entry(*faults[k])
        uc, sc = c.step(p_meas, p_ref)
        ur, sr = ref.step(p_meas, p_ref)
        assert _same(uc, ur) and sc == sr and _equal_states(c, ref), k
        restarts += bool(sc & 16)
    assert restarts == len(faults)
