"""k2_alqr's Riccati solve against scipy's ``solve_discrete_are`` (issue 6).

Two claims are measured here, for the tests and for ``docs/alqr.md``:

- once the estimates settle, the gain the controller applies (from the Riccati solution in
  its state and the estimate it used) equals the gain of scipy's DARE solution for that
  estimate within 1e-6 relative;
- after a step change of the model (the estimate jumps and is then held), the number of
  samples until the gain is back within 1e-6 of the new model's.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sl

from k2gen.actuator.model import LIMITS, Limits
from k2gen.controllers import get_spec
from k2gen.controllers.adaptive import STATE

GAIN_TOLERANCE = 1e-6  #: relative, on the gain row (K_p, K_q)
#: the float32 twin carries its solution to float32 precision (~1e-7, amplified a little
#: by the gain formula)
F32_GAIN_TOLERANCE = 2e-5
PREFIX = "k2_alqr"


def augmented(pole: float, gain_bar_per_ma: float, limits: Limits = LIMITS
              ) -> tuple[np.ndarray, np.ndarray]:
    """(5.3) in full-scale units: pressure, then the integral state."""
    A = np.array([[pole, 0.0], [-limits.ts_s, 1.0]])
    B = np.array([[gain_bar_per_ma * limits.u_max_ma / limits.p_max_bar], [0.0]])
    return A, B


def weights(calibration: Mapping[str, float], limits: Limits = LIMITS) -> np.ndarray:
    """``Q / R`` in full-scale units, as the controller solves it."""
    per_r = limits.p_max_bar ** 2 / (calibration["r_w"] * limits.u_max_ma ** 2)
    return np.diag([calibration["q_x"] * per_r, calibration["q_int"] * per_r])


def _gain_row(A: np.ndarray, B: np.ndarray, S: np.ndarray) -> np.ndarray:
    """``(B'SB + 1)^-1 B'SA`` (5.6) with ``R = 1``, as a row."""
    return np.linalg.solve(B.T @ S @ B + 1.0, B.T @ S @ A).ravel()


def dare_gain(pole: float, gain_bar_per_ma: float, calibration: Mapping[str, float],
              limits: Limits = LIMITS) -> np.ndarray:
    """The LQR gain row of scipy's DARE solution for the model, full-scale units."""
    A, B = augmented(pole, gain_bar_per_ma, limits)
    return _gain_row(A, B, sl.solve_discrete_are(A, B, weights(calibration, limits), np.eye(1)))


def state_gain(x: np.ndarray, limits: Limits = LIMITS) -> np.ndarray:
    """The gain row a state stands for: its Riccati entries and its estimate."""
    s_pp, s_pq, s_qq = x[len(STATE):len(STATE) + 3]
    S = np.array([[s_pp, s_pq], [s_pq, s_qq]])
    return _gain_row(*augmented(x[0], x[1], limits), S)


def relative_gain_error(x: np.ndarray, calibration: Mapping[str, float],
                        limits: Limits = LIMITS) -> float:
    """``|K_state - K_dare| / |K_dare|`` for the estimate in the state."""
    exact = dare_gain(x[0], x[1], calibration, limits)
    return float(np.linalg.norm(state_gain(x, limits) - exact) / np.linalg.norm(exact))


def closed_loop_spectral_radius(pole: float, gain_bar_per_ma: float,
                                calibration: Mapping[str, float]) -> float:
    """Largest closed-loop eigenvalue modulus of the LQR on the model."""
    A, B = augmented(pole, gain_bar_per_ma)
    K = dare_gain(pole, gain_bar_per_ma, calibration)
    return float(np.max(np.abs(np.linalg.eigvals(A - B @ K[None, :]))))


@dataclass(frozen=True)
class Reconvergence:
    """Samples until the gain is within the tolerance after the model jumped."""

    samples: int | None  #: None: not within ``max_samples``
    first_error: float  #: relative gain error after the first sample
    spectral_radius: float  #: of the new model's closed loop


def _samples_to_tolerance(spec, x: np.ndarray, step_args: list[float],
                          cal: Mapping[str, float], max_samples: int
                          ) -> tuple[np.ndarray, int | None, float]:
    """Step at a constant operating point until the gain is within the tolerance.

    Returns the state, the samples it took (None: not within ``max_samples``) and the
    error after the first sample.
    """
    first = None
    for k in range(max_samples):
        x = np.asarray(spec.step(x, *step_args, 1.0, 10.0, 10.0)[0]).ravel()
        error = relative_gain_error(x, cal)
        first = error if first is None else first
        if error <= GAIN_TOLERANCE:
            return x, k + 1, first
    return x, None, first


def _held_start(pole: float, gain_bar_per_ma: float, overrides: Mapping[str, float] | None,
                prefix: str):
    """Spec, calibration, step arguments and init state with the estimate held at a model.

    The estimator is switched off (dead band at P_max), so the estimate stays where it is
    put; the step function is the one the C equals bit for bit.
    """
    spec = get_spec(prefix)
    cal = spec.calibration({**(overrides or {}), "est_deadband_bar": spec.limits.p_max_bar,
                            "pole_init": pole, "gain_init_bar_per_ma": gain_bar_per_ma})
    x = np.asarray(spec.init(*[cal[n] for n in spec.calib_names])).ravel()
    return spec, cal, [cal[n] for n in spec.step_calib_names], x


def reconvergence(pole_from: float, gain_from: float, pole_to: float, gain_to: float,
                  overrides: Mapping[str, float] | None = None, max_samples: int = 2000,
                  prefix: str = PREFIX) -> Reconvergence:
    """Converge on one model, jump the estimate to another, count samples to the new gain.

    Pressure and reference are constant, the estimate held (:func:`_held_start`).
    """
    spec, cal, step_args, x = _held_start(pole_from, gain_from, overrides, prefix)
    # from init (zero) a slow loop takes far longer than the jump afterwards
    x, settled, _ = _samples_to_tolerance(spec, x, step_args, cal, 10 * max_samples)
    if settled is None:
        raise RuntimeError("the gain did not converge on the first model")
    x[0], x[1] = pole_to, gain_to
    _, samples, first = _samples_to_tolerance(spec, x, step_args, cal, max_samples)
    return Reconvergence(samples, first, closed_loop_spectral_radius(pole_to, gain_to, cal))


def cold_start(pole: float, gain_bar_per_ma: float,
               overrides: Mapping[str, float] | None = None, max_samples: int = 2000,
               prefix: str = PREFIX) -> Reconvergence:
    """Samples from init (Riccati solution zero) until the gain is the DARE's."""
    spec, cal, step_args, x = _held_start(pole, gain_bar_per_ma, overrides, prefix)
    _, samples, first = _samples_to_tolerance(spec, x, step_args, cal, max_samples)
    return Reconvergence(samples, first,
                         closed_loop_spectral_radius(pole, gain_bar_per_ma, cal))


def plain_iterations(pole_from: float, gain_from: float, pole_to: float, gain_to: float,
                     calibration: Mapping[str, float], max_iterations: int = 10 ** 6) -> int:
    """Plain Riccati iterations from the old model's solution to the new model's gain.

    What a warm-started solver doing one iteration a sample would need, in samples.
    """
    Q = weights(calibration)
    A0, B0 = augmented(pole_from, gain_from)
    S = sl.solve_discrete_are(A0, B0, Q, np.eye(1))
    A, B = augmented(pole_to, gain_to)
    exact = dare_gain(pole_to, gain_to, calibration)
    G = B @ B.T
    for k in range(1, max_iterations + 1):
        S = Q + A.T @ S @ np.linalg.solve(np.eye(2) + G @ S, A)
        if np.linalg.norm(_gain_row(A, B, S) - exact) <= GAIN_TOLERANCE * np.linalg.norm(exact):
            return k
    raise RuntimeError("plain Riccati iterations did not converge")


@dataclass(frozen=True)
class SettledGain:
    """The gain error at the end of a closed-loop run of the C controller."""

    prefix: str
    run: str
    relative_error: float


def settled_gain(prefix: str, run: str, plant, scenario) -> SettledGain:
    """Run the generated C in closed loop, then compare its gain with scipy's."""
    from k2gen.native.ffi import CController
    from k2gen.sil.loop import run_closed_loop

    ctrl = CController(prefix)
    run_closed_loop(ctrl, plant, scenario)
    return SettledGain(prefix, run, relative_gain_error(np.array(ctrl.state), ctrl.calibration))
