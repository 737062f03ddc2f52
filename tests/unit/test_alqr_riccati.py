"""k2_alqr's Riccati solve (issue 6): the doubling algorithm against scipy's DARE solver, the
settled gain of the generated C in closed loop, and the re-convergence after a model step."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
import scipy.linalg as sl

from k2gen.actuator.model import SINGLE_MODEL, THREE_REGION_MODEL
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.controllers import get_spec
from k2gen.sil.scenarios import ramp, stairs, step_sequence
from k2gen.studies.alqr_check import (
    F32_GAIN_TOLERANCE,
    GAIN_TOLERANCE,
    cold_start,
    lqr_model,
    plain_iterations,
    reconvergence,
    settled_gain,
)
from k2gen.symbolic.riccati import lqr_gain, riccati_solution

SINGLE = SINGLE_MODEL.regions[0]
LAG_4MS, LAG_8MS = math.exp(-1.0 / 4.0), math.exp(-1.0 / 8.0)
#: doublings from zero that converge for any model and any weights in range
FROM_ZERO_DOUBLINGS = 24
UPPER = THREE_REGION_MODEL.regions[2]


def _solver(n_doublings: int) -> ca.Function:
    A, B, Q = ca.SX.sym("A", 2, 2), ca.SX.sym("B", 2, 1), ca.SX.sym("Q", 2, 2)
    S_warm = ca.SX.sym("S", 2, 2)
    S = riccati_solution(A, B, Q, ca.SX(1.0), S_warm, n_doublings)
    return ca.Function("ric", [A, B, Q, S_warm], [S, lqr_gain(A, B, ca.SX(1.0), S)])


def test_doubling_from_zero_equals_scipy_over_every_model_and_weight() -> None:
    solve = _solver(FROM_ZERO_DOUBLINGS)
    rng = np.random.default_rng(4)
    for _ in range(200):
        pole, lag = rng.uniform(0.5, 0.9995), rng.choice([0.0, rng.uniform(0.0, 0.95)])
        A, B = lqr_model(pole, lag)
        Q = np.diag([10 ** rng.uniform(-3, 3), rng.choice([0.0, 10 ** rng.uniform(-3, 3)])])
        S, K = (np.asarray(v) for v in solve(A, B, Q, np.zeros((2, 2))))
        S_ref = sl.solve_discrete_are(A, B, Q, np.eye(1))
        K_ref = np.linalg.solve(B.T @ S_ref @ B + 1.0, B.T @ S_ref @ A)
        # our DARE residual is at rounding level; a pole near 1 with a small weight makes
        # the equation ill-conditioned, so the two solutions may differ a little: 1e-7 is
        # ten times inside the 1e-6
        residual = Q + A.T @ S @ A - A.T @ S @ B @ K - S
        assert np.abs(residual).max() <= 1e-13 * np.abs(S).max()
        assert np.linalg.norm(K - K_ref) <= 1e-7 * np.linalg.norm(K_ref)
        np.testing.assert_allclose(S, S_ref, rtol=1e-7, atol=1e-12 * np.abs(S_ref).max())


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
    ((SINGLE.pole, 0.0), (UPPER.pole, 0.0)),
    ((UPPER.pole, 0.0), (SINGLE.pole, 0.0)),
    ((SINGLE.pole, 0.0), (SINGLE.pole, LAG_8MS)),  # the bank picks the longest lag
    ((0.5, 0.0), (0.9995, LAG_8MS)),  # fastest to slowest model the projection allows
])
def test_default_reconverges_in_one_sample_after_a_model_step(start, end) -> None:
    # 2^N_DOUBLINGS iterations a sample; the default loop's radius is at most ~0.79, so one
    # sample brings the gain to rounding level
    result = reconvergence(start, end)
    assert result.spectral_radius < 0.8
    assert result.samples == 1 and result.first_error <= 1e-12


def test_cold_start_has_the_dare_gain_after_one_sample() -> None:
    # init leaves the Riccati solution at zero: the first sample's 256 iterations give the
    # DARE's gain, for every region of the reference plants and every lag hypothesis
    for region in (SINGLE, *THREE_REGION_MODEL.regions):
        for lag in (0.0, LAG_4MS, LAG_8MS):
            result = cold_start((region.pole, lag))
            assert result.samples == 1 and result.first_error <= 1e-12


def test_plain_iterations_would_lag_by_tens_of_samples() -> None:
    # the reason for doubling: one plain iteration a sample re-converges only as fast as the
    # closed loop settles
    n = plain_iterations((SINGLE.pole, 0.0), (0.9995, LAG_8MS),
                         get_spec("k2_alqr").default_calibration())
    assert n > 2 ** 4


@pytest.mark.parametrize("prefix", ["k2_alqr", "k2_alqr_f32"])
def test_a_corrupted_solution_restarts_the_state_and_recovers(prefix: str) -> None:
    from k2gen.native.ffi import CController

    # no calibration in range overflows the Riccati equation, but a corrupted state (a
    # memory fault) can: the C contract finds the NaN before the step, restarts the state
    # (bit 4), moves the command at no more than the safe rate, and the loop recovers
    ctrl = CController(prefix)
    plant = Plant(SINGLE_MODEL)
    for _ in range(300):
        u, status = ctrl.step(plant.measure(), 10.0)
        plant.step(u)
    held = u
    ctrl.set_state_entry("ric_s_11", float("nan"))
    u, status = ctrl.step(plant.measure(), 10.0)
    ramp_ma = ctrl.calibration["safe_ramp_ma_per_s"] * ctrl.spec.limits.ts_s
    assert status & 16 and np.isfinite(u) and abs(u - held) <= ramp_ma * (1 + 1e-6)
    plant.step(u)
    for _ in range(600):
        u, status = ctrl.step(plant.measure(), 10.0)
        plant.step(u)
    assert not status and abs(plant.p_bar - 10.0) < 0.1
    assert np.all(np.isfinite(ctrl.state))


def test_the_weights_shrink_below_the_reference_gain() -> None:
    # the held calibration pins the poles only: at its 10 bar the three-region model's middle
    # region is in use, with its gain below q_gain_ref (2e-3 bar/mA); the state's factor is
    # (g / q_gain_ref)^2 and the gain still the DARE's for the weights times that factor
    g_ref = get_spec("k2_alqr").default_calibration()["q_gain_ref"]
    shipped = cold_start((SINGLE.pole, 0.0))
    expected = (THREE_REGION_MODEL.regions[1].gain_bar_per_ma / g_ref) ** 2
    assert shipped.factor == pytest.approx(expected, rel=1e-12) and expected < 1.0
    assert shipped.samples == 1
    # at q_gain_ref 0 the weights are the calibrated ones
    assert cold_start((SINGLE.pole, 0.0), {"q_gain_ref": 0.0}).factor == 1.0
