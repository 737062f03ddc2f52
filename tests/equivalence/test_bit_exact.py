"""The generated C against its own CasADi function, bit for bit, on random and edge inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from k2gen.controllers.reference import ReferenceController
from k2gen.native.ffi import CController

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


DOUBLE = ["k2_ampc", "k2_ampc_ug", "k2_ampc_kf", "k2_ampc_ff", "k2_cmpc", "k2_alqr"]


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


#: per controller family, fields that exist there, each made invalid in its own way (NaN,
#: a broken relation, out of range, infinite)
INVALID = {
    "k2_ampc": [("est_deadband_bar", math.nan), ("gain_factor_min", 0.0),
                ("move_weight", -1.0), ("m1_r1_u_dz_ma", math.inf),
                ("m1_r1_p_upper_bar", 1.0)],
    "k2_cmpc": [("est_deadband_bar", math.nan), ("gain_factor_min", 0.0), ("r_dw", -1.0),
                ("m1_r1_u_dz_ma", math.inf), ("ref_pole", 1.0)],
    "k2_alqr": [("est_deadband_bar", math.nan), ("gain_factor_max", 0.5), ("q_x", 0.0),
                ("q_i", -1.0), ("m0_r0_pole", 1.0)],
}
INVALID_CASES = [(p, f, v) for p in DOUBLE
                 for f, v in INVALID["k2_ampc" if p.startswith("k2_ampc") else p]]


@pytest.mark.parametrize("prefix,field,value", INVALID_CASES)
def test_invalid_calibration_equals_casadi(prefix: str, field: str, value: float) -> None:
    c, ref = CController(prefix), ReferenceController(prefix)
    for ctrl in (c, ref):
        ctrl.step(1.0, 10.0)
        ctrl.set_calibration({field: value}, validate=False)
    for p_meas, p_ref in _inputs(7, 300):
        uc, sc = c.step(p_meas, p_ref)
        ur, sr = ref.step(p_meas, p_ref)
        assert _same(uc, ur) and sc == sr
        assert uc == 0.0 and sc & 4
        assert c.state == ref.state or all(_same(a, b) for a, b in
                                           zip(c.state, ref.state, strict=True))
