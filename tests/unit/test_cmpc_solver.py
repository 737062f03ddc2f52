"""The constrained MPC's QP and its fixed-iteration interior-point solver (k2_cmpc) against
OSQP run to tight tolerance on random cold-started instances, its staged C (prepare,
iterate x N, finish) against the CasADi reference bit for bit, and the slow-valve scenario
where it holds the overshoot that the one-step law cannot."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from k2gen.controllers.cmpc import DEFAULT_HORIZONS, N_ITERATIONS
from k2gen.model import LIMITS, SINGLE_MODEL, THREE_REGION_MODEL
from k2gen.plant import Plant
from k2gen.scenarios import stairs, step_sequence
from k2gen.sil import run_closed_loop
from k2gen.symbolic.ipm import IpmSettings, inequality_form, ipm_iteration, ipm_start
from k2gen.symbolic.qp import Horizons, QpWeights, condensed_qp

osqp = pytest.importorskip("osqp")
sparse = pytest.importorskip("scipy.sparse")


def _qp_functions():
    h = Horizons(DEFAULT_HORIZONS.hp, DEFAULT_HORIZONS.hc)  # no actuator: monotone rows
    par, wt = ca.SX.sym("par", 7), ca.SX.sym("wt", 7)
    qp = condensed_qp(*[par[i] for i in range(7)], QpWeights(*[wt[i] for i in range(7)]),
                      h, LIMITS)
    n_out = len(h.output_samples)
    G, hv = inequality_form(qp.A, qp.lower, qp.upper, list(range(2 * h.hc + n_out)),
                            list(range(2 * h.hc)) + [2 * h.hc + n_out])
    x_warm = ca.SX.sym("xw", h.n)
    it = ca.SX.sym("it", h.n + 2 * G.shape[0])
    settings = IpmSettings(mu_floor=1e-10, positive_floor=1e-14)
    return (ca.Function("qp", [par, wt], [qp.H, qp.g, qp.A, qp.lower, qp.upper]),
            ca.Function("start", [par, wt, x_warm], [ipm_start(G, hv, x_warm)]),
            ca.Function("it", [par, wt, it], [ipm_iteration(qp.H, qp.g, G, hv, it, settings)]))


def test_interior_point_matches_osqp_on_random_instances() -> None:
    f_qp, f_start, f_it = _qp_functions()
    weights = [1e8, 1e12, 0.0, 30.0, 1e10, 0.05, 100.0]
    rng = np.random.default_rng(2)
    errors = []
    for _ in range(200):
        par = [rng.uniform(0.95, 0.999), rng.uniform(3e-4, 4e-3), rng.uniform(0, 35),
               rng.uniform(0, 600), rng.uniform(-0.05, 0.05), rng.uniform(0, 31.5), 610.0]
        H, g, A, lo, up = (np.asarray(v) for v in f_qp(par, weights))
        prob = osqp.OSQP()
        prob.setup(sparse.csc_matrix(np.triu(H)), g.ravel(), sparse.csc_matrix(A), lo.ravel(),
                   up.ravel(), eps_abs=1e-10, eps_rel=1e-10, max_iter=400000, verbose=False,
                   polishing=True)
        exact = prob.solve(raise_error=True).x
        it = np.asarray(f_start(par, weights, np.zeros(Horizons(20, 2).n))).ravel()
        for _ in range(N_ITERATIONS):
            it = np.asarray(f_it(par, weights, it)).ravel()
        errors.append(abs(it[0] - exact[0]))
    # first move (scaled units, about full scale), cold-started random instances: the
    # median is ~1e-8; the tail (about 1e-3 on 1 % of them) is what issue 5's validation on
    # recorded, warm-started instances still has to settle
    assert np.median(errors) < 1e-6
    assert np.quantile(errors, 0.95) < 1e-3


def test_staged_c_equals_the_reference_bit_for_bit() -> None:
    from k2gen.campaign import trajectories_identical
    from k2gen.controllers.reference import ReferenceController
    from k2gen.ffi import CController

    c = CController("k2_cmpc")
    ref = ReferenceController("k2_cmpc")
    for model, sc in ((SINGLE_MODEL, step_sequence()), (THREE_REGION_MODEL, stairs())):
        a = run_closed_loop(c, Plant(model), sc)
        b = run_closed_loop(ref, Plant(model), sc)
        assert trajectories_identical(a, b)
        assert np.all((a.u_ma >= 0.0) & (a.u_ma <= LIMITS.u_max_ma))


def test_holds_the_overshoot_where_the_one_step_law_does_not() -> None:
    from k2gen.ffi import CController
    from k2gen.metrics import step_metrics
    from k2gen.plant import Perturbations
    from k2gen.scenarios import step

    slow_valve = Perturbations(current_lag_s=0.01, delay_samples=5)
    # calibrated to that valve: its delay and lag, and a livelier move (r_dw) that the
    # better prediction allows
    cmpc = CController("k2_cmpc", {"model_delay_samples": 5.0, "model_lag_s": 0.01,
                                   "r_dw": 3e4})
    ampc_ = CController("k2_ampc")
    for level in (0.25, 0.5):
        sc = step(level)
        over = {}
        for name, ctrl in (("ampc", ampc_), ("cmpc", cmpc)):
            traj = run_closed_loop(ctrl, Plant(SINGLE_MODEL, slow_valve), sc)
            over[name] = step_metrics(traj.p_bar, sc.steps[0], sc.ts_s, LIMITS.p_max_bar)
        if level == 0.25:  # where the one-step law fails on this valve (22 %)
            assert over["ampc"].overshoot_pct > 10.0
        assert over["cmpc"].overshoot_pct <= 10.0
        assert over["cmpc"].settle_ms <= 250.0 and over["cmpc"].ess_pct_pmax <= 0.1
