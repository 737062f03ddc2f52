"""k2_alqr's Riccati solve against scipy's ``solve_discrete_are`` (issue 6).

Two claims are measured here, for the tests and for ``docs/alqr.md``:

- once the model settles, the gain the controller applies (from the Riccati solution in
  its state and the model it was solved for) equals the gain of scipy's DARE solution for
  that model within 1e-6 relative;
- after a step change of the model (it jumps and is then held), the number of samples
  until the gain is back within 1e-6 of the new model's.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sl

from k2gen.controllers import get_spec
from k2gen.controllers.spec import ControllerSpec

GAIN_TOLERANCE = 1e-6  #: relative, on the gain row (K_p, K_i)
#: the float32 twin carries its solution to float32 precision (~1e-7, amplified a little
#: by the gain formula)
F32_GAIN_TOLERANCE = 2e-5
PREFIX = "k2_alqr"


def lqr_model(pole: float, lag_pole: float) -> tuple[np.ndarray, np.ndarray]:
    """The regulated deviation (pressure, lagged current) in full-scale units."""
    A = np.array([[pole, lag_pole], [0.0, lag_pole]])
    B = np.array([[1.0 - lag_pole], [1.0 - lag_pole]])
    return A, B


def weights(calibration: Mapping[str, float], factor: float = 1.0) -> np.ndarray:
    """``Q`` (the input's weight is 1), as the controller solves it.

    ``factor`` is the factor the controller put on the weights at its valve gain (its
    state's ``lqr_q_factor``: ``(g / q_gain_ref)^2``, at most 1).
    """
    return factor * np.diag([calibration["q_x"], calibration["q_i"]])


def _gain_row(A: np.ndarray, B: np.ndarray, S: np.ndarray) -> np.ndarray:
    """``(B'SB + 1)^-1 B'SA`` (5.6) with ``R = 1``, as a row."""
    return np.linalg.solve(B.T @ S @ B + 1.0, B.T @ S @ A).ravel()


def dare_gain(pole: float, lag_pole: float, calibration: Mapping[str, float],
              factor: float = 1.0) -> np.ndarray:
    """The LQR gain row of scipy's DARE solution for the model (weights times ``factor``)."""
    A, B = lqr_model(pole, lag_pole)
    return _gain_row(A, B, sl.solve_discrete_are(A, B, weights(calibration, factor),
                                                 np.eye(1)))


def _entries(spec: ControllerSpec, x: np.ndarray, *names: str) -> list[float]:
    index = {s.name: i for i, s in enumerate(spec.state)}
    return [float(x[index[n]]) for n in names]


def state_model(spec: ControllerSpec, x: np.ndarray) -> tuple[float, float]:
    """The model (pole, lag pole) the Riccati solution in a state is for."""
    pole, lag = _entries(spec, x, "lqr_pole", "lqr_lag_pole")
    return pole, lag


def state_factor(spec: ControllerSpec, x: np.ndarray) -> float:
    """The factor on the weights the Riccati solution in a state is for."""
    return _entries(spec, x, "lqr_q_factor")[0]


def state_gain(spec: ControllerSpec, x: np.ndarray) -> np.ndarray:
    """The gain row a state stands for: its Riccati entries and its model."""
    s_11, s_12, s_22 = _entries(spec, x, "ric_s_11", "ric_s_12", "ric_s_22")
    S = np.array([[s_11, s_12], [s_12, s_22]])
    return _gain_row(*lqr_model(*state_model(spec, x)), S)


def relative_gain_error(spec: ControllerSpec, x: np.ndarray,
                        calibration: Mapping[str, float],
                        model: tuple[float, float] | None = None) -> float:
    """``|K_state - K_dare| / |K_dare|``, for ``model`` (by default the state's own).

    The weights are scaled by the state's own factor: the valve's gain, which sets it, is
    the same in the held calibrations before and after a model step.
    """
    exact = dare_gain(*(model or state_model(spec, x)), calibration, state_factor(spec, x))
    return float(np.linalg.norm(state_gain(spec, x) - exact) / np.linalg.norm(exact))


def closed_loop_spectral_radius(pole: float, lag_pole: float,
                                calibration: Mapping[str, float], factor: float = 1.0
                                ) -> float:
    """Largest closed-loop eigenvalue modulus of the LQR on the model."""
    A, B = lqr_model(pole, lag_pole)
    K = dare_gain(pole, lag_pole, calibration, factor)
    return float(np.max(np.abs(np.linalg.eigvals(A - B @ K[None, :]))))


@dataclass(frozen=True)
class Reconvergence:
    """Samples until the gain is within the tolerance after the model jumped."""

    samples: int | None  #: None: not within ``max_samples``
    first_error: float  #: relative gain error after the first sample
    spectral_radius: float  #: of the new model's closed loop
    #: the factor on the weights at the valve's gain (:func:`weights`): held_calibration
    #: pins the poles only, so at 10 bar it is the three-region middle region's
    factor: float


def held_calibration(spec: ControllerSpec, pole: float, lag_pole: float,
                     overrides: Mapping[str, float] | None = None) -> dict[str, float]:
    """A calibration whose every hypothesis has the model (pole, lag pole), held there.

    Every region of every base has the pole and every lag hypothesis the lag pole, so the
    model is the same whichever hypothesis is in use and wherever the pressure is; the
    estimator and the bias learn nothing (dead band at P_max, bias gain 0).
    """
    held = {f.name: pole for f in spec.calib if f.name.endswith("_pole")
            and f.name.startswith("m")}
    held.update({f.name: lag_pole for f in spec.calib if f.name.startswith("lag_pole_")})
    return spec.calibration({**(overrides or {}), **held, "bias_gain": 0.0,
                             "est_deadband_bar": spec.limits.p_max_bar})


def _samples_to_tolerance(spec: ControllerSpec, x: np.ndarray, cal: Mapping[str, float],
                          model: tuple[float, float], max_samples: int
                          ) -> tuple[np.ndarray, int | None, float]:
    """Step at a constant operating point until the gain is within the tolerance.

    Returns the state, the samples it took (None: not within ``max_samples``) and the
    error after the first sample.
    """
    calib = spec.calib_vector(cal)
    first = None
    for k in range(max_samples):
        x = np.asarray(spec.step(x, calib, 1.0, 10.0, 10.0)[0]).ravel()
        error = relative_gain_error(spec, x, cal, model)
        first = error if first is None else first
        if error <= GAIN_TOLERANCE:
            return x, k + 1, first
    return x, None, first


def reconvergence(model_from: tuple[float, float], model_to: tuple[float, float],
                  overrides: Mapping[str, float] | None = None, max_samples: int = 2000,
                  prefix: str = PREFIX) -> Reconvergence:
    """Converge on one model (pole, lag pole), jump to another, count samples to its gain.

    Pressure and reference are constant, the model held (:func:`held_calibration`); the
    step function is the one the C equals bit for bit.
    """
    spec = get_spec(prefix)
    cal = held_calibration(spec, *model_from, overrides)
    x = np.asarray(spec.init(spec.calib_vector(cal))).ravel()
    x, settled, _ = _samples_to_tolerance(spec, x, cal, model_from, 10 * max_samples)
    if settled is None:
        raise RuntimeError("the gain did not converge on the first model")
    cal_to = held_calibration(spec, *model_to, overrides)
    return _result(spec, *_samples_to_tolerance(spec, x, cal_to, model_to, max_samples),
                   model_to, cal_to)


def cold_start(model: tuple[float, float], overrides: Mapping[str, float] | None = None,
               max_samples: int = 2000, prefix: str = PREFIX) -> Reconvergence:
    """Samples from init (Riccati solution zero) until the gain is the DARE's."""
    spec = get_spec(prefix)
    cal = held_calibration(spec, *model, overrides)
    x = np.asarray(spec.init(spec.calib_vector(cal))).ravel()
    return _result(spec, *_samples_to_tolerance(spec, x, cal, model, max_samples), model, cal)


def _result(spec: ControllerSpec, x: np.ndarray, samples: int | None, first: float,
            model: tuple[float, float], calibration: Mapping[str, float]) -> Reconvergence:
    """What :func:`reconvergence` and :func:`cold_start` return, from the final state."""
    factor = state_factor(spec, x)
    return Reconvergence(samples, first,
                         closed_loop_spectral_radius(*model, calibration, factor), factor)


def plain_iterations(model_from: tuple[float, float], model_to: tuple[float, float],
                     calibration: Mapping[str, float], *, factor: float = 1.0,
                     max_iterations: int = 10 ** 6) -> int:
    """Plain Riccati iterations from the old model's solution to the new model's gain.

    What a warm-started solver doing one iteration a sample would need, in samples;
    ``factor`` as in :func:`weights`.
    """
    Q = weights(calibration, factor)
    S = sl.solve_discrete_are(*lqr_model(*model_from), Q, np.eye(1))
    A, B = lqr_model(*model_to)
    exact = dare_gain(*model_to, calibration, factor)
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
    return SettledGain(prefix, run, relative_gain_error(ctrl.spec, np.array(ctrl.state),
                                                        ctrl.calibration))
