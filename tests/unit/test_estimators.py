"""Each estimator recovers the valve's model under persistent excitation; the covariance
safeguards do what they claim."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from k2gen.actuator.model import SINGLE_MODEL
from k2gen.actuator.plant import Plant
from k2gen.controllers import get_spec
from k2gen.studies.estimators import PREFIXES, DataSet, run_estimator
from k2gen.symbolic.estimators import CORRELATION_LIMIT, Covariance, bound_covariance

TRUE = SINGLE_MODEL.regions[0]


def _persistently_exciting(seconds: float = 20.0) -> DataSet:
    rng = np.random.default_rng(3)
    levels = rng.uniform(TRUE.u_dz_ma + 50.0, 1000.0, int(seconds / 0.05))
    u = np.repeat(levels, 50)
    plant = Plant(SINGLE_MODEL)
    p = np.empty(len(u))
    for k, uk in enumerate(u):
        p[k] = plant.measure()
        plant.step(float(uk))
    n = len(u)
    return DataSet("prbs", "single", u, p, np.full(n, TRUE.pole), np.full(n, TRUE.gain_bar_per_ma))


@pytest.mark.parametrize("key", sorted(PREFIXES))
def test_recovers_pole_and_gain_within_two_percent(key: str) -> None:
    start = {"pole_init": 0.97, "gain_init_bar_per_ma": 8e-4, "est_deadband_bar": 0.0}
    trace = run_estimator(key, _persistently_exciting(), True, start)
    assert abs(trace.pole[-1] - TRUE.pole) <= 0.02 * TRUE.pole
    assert abs(trace.gain[-1] - TRUE.gain_bar_per_ma) <= 0.02 * TRUE.gain_bar_per_ma
    assert not trace.left_unit_circle


def test_covariance_bound_restores_positive_definiteness() -> None:
    p = ca.SX.sym("p", 3)
    bounded = bound_covariance(Covariance(p[0], p[1], p[2]), 1e-4, 1.0)
    f = ca.Function("b", [p], [ca.vertcat(bounded.p11, bounded.p12, bounded.p22)])
    for raw in ([1e9, 5e9, 1e9], [-1.0, 0.5, 1e-12], [0.5, -3.0, 0.5], [np.nan, 0.0, 0.1]):
        p11, p12, p22 = np.asarray(f(raw)).ravel()
        if np.isnan(raw[0]):
            assert p11 == 1e-4  # fmax ignores NaN: the floor
        assert 1e-4 <= p11 <= 1.0 and 1e-4 <= p22 <= 1.0
        assert abs(p12) <= CORRELATION_LIMIT * np.sqrt(p11 * p22)
        assert p11 * p22 - p12 * p12 > 0.0


@pytest.mark.parametrize("prefix", ["k2_ampc_kf", "k2_ampc_ff"])
def test_covariance_calibration_relations_are_enforced(prefix: str) -> None:
    from k2gen.errors import K2GenError

    spec = get_spec(prefix)
    with pytest.raises(K2GenError, match="cov_min < cov_max"):
        spec.calibration({"cov_min": 2.0, "cov_max": 1.0, "cov_init": 1.5})
