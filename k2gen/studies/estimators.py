"""The estimator study: the four estimators of section 4.2 on identification data.

Open loop, with and without projection, then the closed loop of each controller.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from k2gen.actuator.model import LIMITS, SINGLE_MODEL, THREE_REGION_MODEL, HammersteinModel
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.controllers import catalogue
from k2gen.controllers.estimator_options import ESTIMATORS
from k2gen.controllers.spec import CalibField
from k2gen.symbolic.estimators import (
    Covariance,
    ProjectionBox,
    apply_correction,
    bound_covariance,
    regression,
)

NOISE = Perturbations(noise_sigma_bar=0.05, seed=5)
#: estimator -> the adaptive MPC that runs it (the catalogue's entries with an estimator)
PREFIXES = {a.options["estimator"]: a.name for a in catalogue.architectures()
            if "estimator" in a.options}
#: the settings the thesis compares (figures 25-33), run without projection
THESIS_VARIANTS = {
    "ng": [{"gamma": g, "eps_norm": 1e-6} for g in (0.1, 0.5, 1.0)],
    "ug": [{"gamma": g} for g in (0.1, 0.5, 1.0)],
    "kf": [{"r1_pole": r, "r1_gain": r} for r in (0.0, 0.01, 100.0)],
    "ff": [{"lambda_ff": lam} for lam in (0.98, 0.995, 1.0)],
}


@dataclass(frozen=True)
class DataSet:
    """Open-loop identification data: current applied, pressure measured, true parameters."""

    name: str
    plant: str
    u_ma: np.ndarray
    p_meas_bar: np.ndarray
    true_pole: np.ndarray
    true_gain: np.ndarray


def current_profiles(ts_s: float = LIMITS.ts_s) -> dict[str, np.ndarray]:
    """A slow current ramp up and down (10 s each way) and a sequence of current steps."""
    n = int(10.0 / ts_s)
    ramp = np.concatenate([np.linspace(0.0, LIMITS.u_max_ma, n), np.linspace(LIMITS.u_max_ma,
                                                                             0.0, n)])
    levels = [450, 800, 600, 1000, 500, 700, 420, 900, 650, 550, 1000, 480, 750, 0, 850, 600]
    steps = np.repeat(np.asarray(levels, dtype=float), int(0.5 / ts_s))
    return {"slow ramp": ramp, "steps": steps}


def identification_data(model: HammersteinModel, name: str, u_ma: np.ndarray) -> DataSet:
    """Apply ``u_ma`` open loop to ``model`` with measurement noise."""
    plant = Plant(model, NOISE)
    p = np.empty(len(u_ma))
    poles, gains = np.empty(len(u_ma)), np.empty(len(u_ma))
    for k, u in enumerate(u_ma):
        p[k] = plant.measure()
        region = model.region(plant.p_bar)
        poles[k], gains[k] = region.pole, region.gain_bar_per_ma
        plant.step(float(u))
    return DataSet(name, model.name, u_ma, p, poles, gains)


def estimator_run(key: str, calibration: dict[str, float], projected: bool,
                  n: int) -> ca.Function:
    """A CasADi function that runs estimator ``key`` over ``n`` samples in one call.

    Inputs: initial (pole, gain, cov...), then the rows (p_prev, w_prev, p_now); the
    output is the estimate after every sample. The same symbolic update as the
    controllers, dead band included (set ``est_deadband_bar`` to 0 for the bare estimator).
    """
    option = ESTIMATORS[key]
    n_state = 5 if option.has_covariance else 2
    s = ca.SX.sym("s", n_state)
    data = ca.SX.sym("d", 3)
    c = {k: ca.SX(v) for k, v in calibration.items()}
    reg = regression(s[0], s[1], data[0], data[1], data[2], LIMITS)
    learn = ca.fabs(reg.error_n) * LIMITS.p_max_bar > c["est_deadband_bar"]
    cov = Covariance(s[2], s[3], s[4]) if option.has_covariance else None
    d_pole, d_gain, cov_new = option.update(reg, cov, c)
    d_pole, d_gain = ca.if_else(learn, d_pole, 0.0), ca.if_else(learn, d_gain, 0.0)
    box = ProjectionBox(c["pole_min"], c["pole_max"], c["gain_min_bar_per_ma"],
                        c["gain_max_bar_per_ma"]) if projected else None
    pole, gain = apply_correction(s[0], s[1], d_pole, d_gain, box, LIMITS)
    out = [pole, gain]
    if cov_new is not None:
        if projected:
            cov_new = bound_covariance(cov_new, c["cov_min"], c["cov_max"])
        out += [ca.if_else(learn, new, old) for new, old in
                zip((cov_new.p11, cov_new.p12, cov_new.p22), (s[2], s[3], s[4]), strict=True)]
    one = ca.Function("one", [s, data], [ca.vertcat(*out)])
    return one.mapaccum("run", n)


@dataclass(frozen=True)
class EstimatorTrace:
    """Estimates over a data set, and what the study reports of them."""

    key: str
    settings: str
    projected: bool
    data: str
    pole: np.ndarray
    gain: np.ndarray
    max_abs_pole: float
    left_unit_circle: bool
    convergence_s: float
    rms_pole_err_pct: float
    rms_gain_err_pct: float


def _convergence_s(err_pole: np.ndarray, err_gain: np.ndarray, ts_s: float) -> float:
    """First time after which the pole is within 2 % and the gain within 5 % for good."""
    inside = (np.abs(err_pole) <= 2.0) & (np.abs(err_gain) <= 5.0)
    if not inside[-1]:
        return float("nan")
    outside = np.flatnonzero(~inside)
    return (outside[-1] + 1 if len(outside) else 0) * ts_s


def study_calibration(key: str) -> dict[str, float]:
    """The estimator's defaults, started at the identified single model in a wide box.

    The study estimates the model itself: pole and gain of one first-order model, started
    at the single model (its dead zone known), projected into a box around every model of
    the thesis. The controllers run the same update on a correction of their valve bank's
    models, with their own defaults.
    """
    nominal = SINGLE_MODEL.regions[0]
    f = CalibField
    fields = (
        *ESTIMATORS[key].fields,
        f("u_dz_ma", nominal.u_dz_ma, 0.0, LIMITS.u_max_ma, "mA", "valve dead zone"),
        f("est_deadband_bar", 0.1, 0.0, LIMITS.p_max_bar, "bar", "no learning below this"),
        f("pole_init", nominal.pole, 0.0, 1.0, "-", "initial pole estimate"),
        f("gain_init_bar_per_ma", nominal.gain_bar_per_ma, 0.0, 1.0, "bar/mA",
          "initial gain estimate"),
        f("pole_min", 0.5, 0.0, 1.0, "-", "projection: smallest pole"),
        f("pole_max", 0.9995, 0.0, 1.0, "-", "projection: largest pole"),
        f("gain_min_bar_per_ma", 1e-5, 0.0, 1.0, "bar/mA", "projection: smallest gain"),
        f("gain_max_bar_per_ma", 1e-2, 0.0, 1.0, "bar/mA", "projection: largest gain"),
    )
    return {field.name: field.default for field in fields}


def run_estimator(key: str, data: DataSet, projected: bool,
                  overrides: dict[str, float] | None = None) -> EstimatorTrace:
    """One estimator over one data set, from the identified single model."""
    cal = {**study_calibration(key), **(overrides or {})}
    u_dz = cal["u_dz_ma"]
    w = np.maximum(data.u_ma - u_dz, 0.0)
    rows = np.vstack([data.p_meas_bar[:-1], w[:-1], data.p_meas_bar[1:]])
    x0 = [cal["pole_init"], cal["gain_init_bar_per_ma"]]
    if ESTIMATORS[key].has_covariance:
        x0 += [cal["cov_init"], 0.0, cal["cov_init"]]
    with np.errstate(all="ignore"):
        out = np.asarray(estimator_run(key, cal, projected, rows.shape[1])(x0, rows))
        pole, gain = out[0], out[1]
        err_pole = (pole - data.true_pole[1:]) / data.true_pole[1:] * 100.0
        err_gain = (gain - data.true_gain[1:]) / data.true_gain[1:] * 100.0
    finite = np.isfinite(pole)
    max_abs = float(np.max(np.abs(pole[finite]))) if finite.any() else float("inf")
    settings = ", ".join(f"{k}={v:g}" for k, v in (overrides or {}).items()) or "default"
    return EstimatorTrace(
        key, settings, projected, f"{data.name} ({data.plant})", pole, gain, max_abs,
        bool(max_abs >= 1.0 or not finite.all()),
        _convergence_s(err_pole, err_gain, LIMITS.ts_s),
        *_excited_rms(err_pole, err_gain, w[:-1] > 0.0))


def _excited_rms(err_pole: np.ndarray, err_gain: np.ndarray,
                 excited: np.ndarray) -> tuple[float, float]:
    """RMS relative errors over the second half of the data, where the valve is open."""
    half = np.zeros_like(excited)
    half[len(half) // 2:] = True
    mask = excited & half
    if not mask.any():
        return float("nan"), float("nan")
    with np.errstate(all="ignore"):
        return (float(np.sqrt(np.mean(err_pole[mask] ** 2))),
                float(np.sqrt(np.mean(err_gain[mask] ** 2))))


def data_sets() -> list[DataSet]:
    """Both current profiles on both reference plants."""
    return [identification_data(model, name, u)
            for model in (SINGLE_MODEL, THREE_REGION_MODEL)
            for name, u in current_profiles().items()]
