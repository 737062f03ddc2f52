"""k2_alqr's Riccati solve (issue 6): the doubling algorithm against scipy's DARE solver, the
settled gain of the generated C in closed loop, and the re-convergence after a model step."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import scipy.linalg as sl

from k2gen.actuator.model import SINGLE_MODEL, THREE_REGION_MODEL
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.controllers import get_spec
from k2gen.controllers.alqr import N_DOUBLINGS, PRESETS
from k2gen.sil.scenarios import ramp, stairs, step_sequence
from k2gen.studies.alqr_check import (
    F32_GAIN_TOLERANCE,
    GAIN_TOLERANCE,
    cold_start,
    plain_iterations,
    reconvergence,
    settled_gain,
)
from k2gen.symbolic.riccati import lqr_gain, riccati_solution

SINGLE = SINGLE_MODEL.regions[0]
#: doublings from zero that converge anywhere in the projection box, any weights in range
FROM_ZERO_DOUBLINGS = 24
UPPER = THREE_REGION_MODEL.regions[2]


def _solver(n_doublings: int) -> ca.Function:
    A, B, Q = ca.SX.sym("A", 2, 2), ca.SX.sym("B", 2, 1), ca.SX.sym("Q", 2, 2)
    S_warm = ca.SX.sym("S", 2, 2)
    S = riccati_solution(A, B, Q, ca.SX(1.0), S_warm, n_doublings)
    return ca.Function("ric", [A, B, Q, S_warm], [S, lqr_gain(A, B, ca.SX(1.0), S)])


def test_doubling_from_zero_equals_scipy_over_the_projection_box() -> None:
    solve = _solver(FROM_ZERO_DOUBLINGS)
    rng = np.random.default_rng(4)
    for _ in range(200):
        pole, gain_n = rng.uniform(0.5, 0.9995), 10 ** rng.uniform(-5, -2) * 1000 / 42
        A = np.array([[pole, 0.0], [-1e-3, 1.0]])
        B = np.array([[gain_n], [0.0]])
        Q = np.diag([10 ** rng.uniform(-3, 3), 10 ** rng.uniform(-1, 5)])
        S, K = (np.asarray(v) for v in solve(A, B, Q, np.zeros((2, 2))))
        S_ref = sl.solve_discrete_are(A, B, Q, np.eye(1))
        K_ref = np.linalg.solve(B.T @ S_ref @ B + 1.0, B.T @ S_ref @ A)
        # our DARE residual is at rounding level (scipy's reaches ~1e-13); a pole near 1
        # and the integrator make the equation ill-conditioned, so the two solutions
        # differ by up to ~2e-8: 1e-7 is ten times inside the 1e-6
        residual = Q + A.T @ S @ A - A.T @ S @ B @ K - S
        assert np.abs(residual).max() <= 1e-14 * np.abs(S).max()
        assert np.linalg.norm(K - K_ref) <= 1e-7 * np.linalg.norm(K_ref)
        np.testing.assert_allclose(S, S_ref, rtol=1e-7)


def test_each_doubling_squares_the_riccati_iterations() -> None:
    # 2^k plain iterations of S <- Q + A'S(I + GS)^-1 A from a warm start, written out
    A = np.array([[0.99, 0.0], [-1e-3, 1.0]])
    B = np.array([[0.01], [0.0]])
    Q, S0 = np.diag([2.0, 50.0]), np.diag([1.0, 3.0])
    S = S0.copy()
    for _ in range(2 ** 5):
        S = Q + A.T @ S @ np.linalg.solve(np.eye(2) + B @ B.T @ S, A)
    ours = np.asarray(_solver(5)(A, B, Q, S0)[0])
    np.testing.assert_allclose(ours, S, rtol=1e-10)


@pytest.mark.parametrize("prefix", ["k2_alqr", "k2_alqr_f32"])
@pytest.mark.parametrize("model, pert, scenario", [
    (SINGLE_MODEL, None, step_sequence()),
    (THREE_REGION_MODEL, None, stairs()),
    (THREE_REGION_MODEL, Perturbations(noise_sigma_bar=0.05, seed=8), ramp()),
])
def test_settled_gain_equals_scipy(prefix: str, model, pert, scenario) -> None:
    plant = Plant(model, pert) if pert else Plant(model)
    result = settled_gain(prefix, scenario.name, plant, scenario)
    tolerance = GAIN_TOLERANCE if prefix == "k2_alqr" else F32_GAIN_TOLERANCE
    assert result.relative_error <= tolerance


@pytest.mark.parametrize("start, end", [
    ((SINGLE.pole, SINGLE.gain_bar_per_ma), (UPPER.pole, UPPER.gain_bar_per_ma)),
    ((UPPER.pole, UPPER.gain_bar_per_ma), (SINGLE.pole, SINGLE.gain_bar_per_ma)),
    ((0.5, 1e-5), (0.9995, 1e-2)),  # corner to corner of the projection box
    ((0.9995, 1e-2), (0.9995, 1e-5)),  # to the slowest loop the box allows
])
def test_default_reconverges_within_a_few_samples_of_a_model_step(start, end) -> None:
    result = reconvergence(*start, *end)
    # 2^N_DOUBLINGS iterations a sample: one sample when the new loop's radius is below
    # ~0.99; the slowest corner (radius 0.996) needs 8
    assert result.samples is not None and result.samples <= 10
    if result.spectral_radius < 0.99:
        assert result.samples <= 2


def test_cold_start_has_the_dare_gain_within_two_samples() -> None:
    # init leaves the Riccati solution at zero: the first sample's 256 iterations give the
    # DARE's gain to a few 1e-6 with the default weights (the single model's loop, radius
    # 0.972, is the slowest of the reference plants), the second to 1e-6
    for region in (SINGLE, *THREE_REGION_MODEL.regions):
        result = cold_start(region.pole, region.gain_bar_per_ma)
        assert result.samples is not None and result.samples <= 2
        assert result.first_error <= 5e-6


def test_thesis_weights_reconverge_slowly() -> None:
    # (5.8) in bar, bar*s and mA: the integral mode's radius is 0.99984, so 2^8 iterations a
    # sample gain only a factor ~0.92 each; more than 100 samples after a model step
    result = reconvergence(SINGLE.pole, SINGLE.gain_bar_per_ma, UPPER.pole,
                           UPPER.gain_bar_per_ma, PRESETS["thesis"])
    assert result.spectral_radius > 0.9998
    assert result.samples is not None and 100 < result.samples < 2 ** N_DOUBLINGS


def test_plain_iterations_would_lag_by_tens_of_samples() -> None:
    # the reason for doubling: one plain iteration a sample re-converges only as fast as the
    # closed loop settles
    n = plain_iterations(SINGLE.pole, SINGLE.gain_bar_per_ma, UPPER.pole,
                         UPPER.gain_bar_per_ma, get_spec("k2_alqr").default_calibration())
    assert n > 100


@pytest.mark.parametrize("prefix, r_w", [("k2_alqr", 1e-320), ("k2_alqr_f32", 1e-40)])
def test_overflowing_weights_hold_the_move_and_recover(prefix: str, r_w: float) -> None:
    from k2gen.native.ffi import CController

    # a valid but extreme R overflows Q / R: the solution is not finite, bit 3 says so,
    # the last move is held, and the controller recovers once R is sane again
    ctrl = CController(prefix)
    plant = Plant(SINGLE_MODEL)
    for _ in range(300):
        u, status = ctrl.step(plant.measure(), 10.0)
        plant.step(u)
    held = u
    ctrl.set_calibration({"r_w": r_w})
    for _ in range(20):
        u, status = ctrl.step(plant.measure(), 10.0)
        assert status & 8 and np.isfinite(u) and u == pytest.approx(held, abs=1e-3)
        plant.step(u)
    ctrl.set_calibration({"r_w": 1.0})
    for _ in range(300):
        u, status = ctrl.step(plant.measure(), 10.0)
        plant.step(u)
    assert not status & 8 and abs(plant.p_bar - 10.0) < 0.1
    assert np.all(np.isfinite(ctrl.state))
