"""The constrained MPC's QP (against the horizon cost differentiated directly) and its
fixed-step dual active-set solver (k2_cmpc) against DAQP on random instances, its staged C
(prepare, iterate x N, finish) against the CasADi reference bit for bit, and the slowest
valve of the envelope."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from k2gen.actuator.model import LIMITS, SINGLE_MODEL, THREE_REGION_MODEL
from k2gen.actuator.plant import Plant
from k2gen.controllers.qp_stage import DEFAULT_HORIZONS
from k2gen.sil.loop import run_closed_loop
from k2gen.sil.scenarios import stairs, step_sequence
from k2gen.studies.qp_incomplete import random_instance, random_qp_functions
from k2gen.symbolic import dual_active_set as das
from k2gen.symbolic.qp import Actuator, Horizons, QpWeights, condensed_qp
from k2gen.symbolic.qp_scaling import inequality_form


def _horizon_cost_qp(par, wt, act: Actuator, h: Horizons, drive_bar=0.0, ref_decay=0.0):
    """H, g, A and the finite row bounds by differentiating the horizon cost and rows.

    The oracle of the written-out QP: it simulates the lag sample by sample on symbolic
    moves, as the docstring of ``condensed_qp`` states the model, with
    the constant drive and the reference trajectory ``r - lambda^i (r - p)``.
    """
    P, U, ts = LIMITS.p_max_bar, LIMITS.u_max_ma, LIMITS.ts_s
    pole, gain, p_bar, w_prev, q_bar_s, r_bar, w_max = (par[i] for i in range(7))
    q_p, q_int, r_w, r_dw, rho, over, dw = (wt[i] for i in range(7))
    z = ca.SX.sym("z", h.n)
    w, s = z[:h.hc], z[h.hc]
    r_n, p_i, q_i, v_i = r_bar / P, p_bar / P, q_bar_s / P, act.acting_ma / U
    cost, outputs, p_0 = 0, [], p_i
    for i in range(h.hp):
        v_i = act.lag_pole * v_i + (1.0 - act.lag_pole) * w[min(i, h.hc - 1)]
        p_i = pole * p_i + gain * (U / P) * v_i + drive_bar / P
        q_i = q_i + ts * (r_n - p_i)
        if i + 1 in h.output_samples:
            outputs.append(p_i - s)
        target = r_n - ref_decay ** (i + 1) * (r_n - p_0)
        cost += q_p * P * P * (target - p_i) ** 2 + q_int * P * P * q_i ** 2
    before = ca.vertcat(w_prev / U, w[:-1])
    cost += r_w * U * U * ca.sumsqr(w) + r_dw * U * U * ca.sumsqr(w - before)
    cost += rho * P * P * (s * s + s)
    rows = ca.vertcat(w[0], w[1:], (w - before)[1:], *outputs, s)
    grad = ca.gradient(cost, z)
    zero = ca.DM.zeros(h.n)
    offset = ca.substitute(rows, z, zero)
    ceiling = ca.fmin(r_n * (1.0 + over), 1.0)
    hi0 = ca.fmin(w_prev / U + dw / U, w_max / U)
    lo0 = ca.fmin(ca.fmax(w_prev / U - dw / U, 0.0), hi0)
    n_later, n_out = h.hc - 1, len(outputs)
    upper = ca.vertcat(hi0, w_max / U * ca.DM.ones(n_later), dw / U * ca.DM.ones(n_later),
                       ceiling * ca.DM.ones(n_out)) - offset[:-1]
    lower = ca.vertcat(lo0, ca.DM.zeros(n_later), -dw / U * ca.DM.ones(n_later)) \
        - offset[:2 * h.hc - 1]
    return (ca.substitute(ca.jacobian(grad, z), z, zero), ca.substitute(grad, z, zero),
            ca.jacobian(rows, z), ca.vertcat(upper, lower, offset[-1]))


def _scale_like_the_qp(H, g, A, bounds, hc: int):
    """The scaling of ``symbolic.qp_scaling.scaled_qp``, in numpy: cost, then columns."""
    c = hc / np.trace(H[:hc, :hc])
    col = 1.0 / np.sqrt(c * np.diag(H))
    return c * H * np.outer(col, col), c * col * g.ravel(), A * col, bounds.ravel()


def test_written_out_qp_equals_the_differentiated_horizon_cost() -> None:
    h = DEFAULT_HORIZONS
    par, wt = ca.SX.sym("par", 7), ca.SX.sym("wt", 7)
    lag, acting = ca.SX.sym("lag"), ca.SX.sym("acting")
    drive, decay = ca.SX.sym("drive"), ca.SX.sym("decay")
    act = Actuator(lag, acting)
    qp = condensed_qp(*[par[i] for i in range(7)], QpWeights(*[wt[i] for i in range(7)]),
                      h, LIMITS, act, drive_bar=drive, ref_decay=decay)
    upper_rows, lower_rows = h.inequality_rows()
    inputs = [par, wt, lag, acting, drive, decay]
    ours = ca.Function("ours", inputs, [qp.H, qp.g, qp.A, *inequality_form(
        qp.A, qp.lower, qp.upper, upper_rows, lower_rows)])
    ref = ca.Function("ref", inputs, list(_horizon_cost_qp(par, wt, act, h, drive, decay)))
    rng = np.random.default_rng(5)
    for _ in range(40):
        args = [[rng.uniform(0.95, 0.999), rng.uniform(3e-4, 4e-3), rng.uniform(0, 35),
                 rng.uniform(0, 600), rng.uniform(-0.05, 0.05), rng.uniform(0, 31.5), 610.0],
                [1e8, 3e12, rng.uniform(0, 10), rng.uniform(0, 3e5), 1e10, 0.04, 100.0],
                rng.uniform(0.0, 0.95), rng.uniform(0, 600), rng.uniform(-0.5, 0.5),
                rng.uniform(0.0, 0.9)]
        H, g, A, _, hv = (np.asarray(v) for v in ours(*args))
        H_ref, g_ref, A_ref, bounds_ref = (np.asarray(v) for v in ref(*args))
        # h stacks the upper sides, then the lower sides negated
        h_ref = np.concatenate([bounds_ref.ravel()[:len(upper_rows)],
                                -bounds_ref.ravel()[len(upper_rows):]])
        A_rows = np.vstack([A_ref[upper_rows], -A_ref[lower_rows]])
        Hs, gs, _, hs = _scale_like_the_qp(H_ref, g_ref, A_rows, h_ref, h.hc)
        As = _scale_like_the_qp(H_ref, g_ref, A_ref, np.zeros(len(A_ref)), h.hc)[2]
        np.testing.assert_allclose(H, Hs, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(g.ravel(), gs, rtol=1e-9, atol=1e-9 * np.abs(gs).max())
        np.testing.assert_allclose(A, As, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(hv.ravel(), hs, rtol=1e-9, atol=1e-12)


def _das_functions():
    f_qp, f_start, f_step = random_qp_functions()
    inputs = f_qp.sx_in()
    return (ca.Function("qp4", inputs, f_qp.call(inputs)[:4]), f_start, f_step)


_random_instance = random_instance


#: steps that every random instance below needs (the closed loop's need at most
#: N_ITERATIONS, docs/cmpc.md)
ENOUGH_STEPS = 30


def _solved(f_start, f_step, args, n_steps):
    packed, it = f_start(*args)
    for _ in range(n_steps):
        it = f_step(packed, it)
    return packed, it


def test_dual_active_set_is_exact_on_random_instances() -> None:
    import daqp

    f_qp, f_start, f_step = _das_functions()
    rng = np.random.default_rng(2)
    errors = []
    for _ in range(300):
        args = _random_instance(rng)
        H, g, G, hv = (np.asarray(ca.densify(v)) for v in f_qp(*args))
        exact, _, flag, _ = daqp.solve(H, g.ravel(), G, hv.ravel(), np.full(len(hv), -1e30))
        assert flag >= 1
        _, it = _solved(f_start, f_step, args, ENOUGH_STEPS)
        errors.append(abs(float(it[0]) - exact[0]))
    # exact to DAQP's own tolerance (scaled units, about full scale), on states and weights
    # far from any closed loop
    assert max(errors) < 1e-6, max(errors)
    assert np.median(errors) < 1e-12


def test_a_step_after_convergence_changes_no_solution() -> None:
    f_qp, f_start, f_step = _das_functions()
    layout = das.Layout(DEFAULT_HORIZONS.n)
    solution = sum(size for name, size in layout.parts if name not in ("p_normal", "p_rest"))
    for seed in range(5):
        args = _random_instance(np.random.default_rng(seed))
        packed, it = _solved(f_start, f_step, args, ENOUGH_STEPS)
        again = np.asarray(f_step(packed, it)).ravel()
        it = np.asarray(it).ravel()
        # the point, the active set and its multipliers stay; nothing is pending
        assert np.array_equal(again[:solution], it[:solution])
        assert it[-1] == 0.0 and again[-1] == 0.0


def test_staged_c_equals_the_reference_bit_for_bit() -> None:
    from k2gen.controllers.reference import ReferenceController
    from k2gen.native.ffi import CController
    from k2gen.sil.suite import trajectories_identical

    c = CController("k2_cmpc")
    ref = ReferenceController("k2_cmpc")
    for model, sc in ((SINGLE_MODEL, step_sequence()), (THREE_REGION_MODEL, stairs())):
        a = run_closed_loop(c, Plant(model), sc)
        b = run_closed_loop(ref, Plant(model), sc)
        assert trajectories_identical(a, b)
        assert np.all((a.u_ma >= 0.0) & (a.u_ma <= LIMITS.u_max_ma))


def test_holds_the_overshoot_on_the_slowest_valve_of_the_envelope() -> None:
    from k2gen.actuator.plant import Perturbations
    from k2gen.native.ffi import CController
    from k2gen.sil.metrics import step_metrics
    from k2gen.sil.scenarios import step

    # docs/requirements.md §7's slowest actuator, with its default calibration: the bank finds
    # the delay and the lag, and the lagged output rows hold the ceiling
    slow_valve = Perturbations(current_lag_s=0.005, delay_samples=3)
    cmpc = CController("k2_cmpc")
    for model in (SINGLE_MODEL, THREE_REGION_MODEL):
        for level in (0.25, 0.5, 0.75):
            sc = step(level)
            traj = run_closed_loop(cmpc, Plant(model, slow_valve), sc)
            m = step_metrics(traj.p_bar, sc.steps[0], sc.ts_s, LIMITS.p_max_bar)
            assert m.overshoot_pct <= 10.0, (model.name, level)
            assert m.settle_ms <= 250.0 and m.ess_pct_pmax <= 0.1, (model.name, level)


@pytest.mark.parametrize("prefix", ["k2_cmpc", "k2_cmpc_f32"])
def test_a_corrupted_state_restarts_without_a_jump(prefix: str) -> None:
    from k2gen.native.ffi import CController

    # a memory fault puts a NaN into the estimate: the C contract restarts the state before
    # the QP sees it (bit 4), and the command leaves the last one at the safe rate
    ctrl = CController(prefix)
    plant = Plant(SINGLE_MODEL)
    for _ in range(300):
        u, status = ctrl.step(plant.measure(), 10.0)
        plant.step(u)
    ctrl.set_state_entry("bias_bar", float("nan"))
    ramp_ma = ctrl.calibration["safe_ramp_ma_per_s"] * ctrl.spec.limits.ts_s
    for k in range(600):
        u_prev = u
        u, status = ctrl.step(plant.measure(), 10.0)
        plant.step(u)
        assert bool(status & 16) == (k == 0) and not status & 256 and np.isfinite(u)
        assert abs(u - u_prev) <= ramp_ma * (1 + 1e-6)
    assert abs(plant.p_bar - 10.0) < 0.1


@pytest.mark.parametrize("n_steps", [5, 20])
def test_qp_incomplete_flags_every_unsolved_qp_and_only_those(n_steps: int) -> None:
    from k2gen.studies.qp_validation import steps_needed

    f_qp, f_start, f_step = _das_functions()
    n = DEFAULT_HORIZONS.n
    work = das.Layout(n).work_index
    rng = np.random.default_rng(2)
    seen = {True: 0, False: 0}
    for _ in range(200):
        packed, it = f_start(*_random_instance(rng))
        need = steps_needed(f_step, np.asarray(packed).ravel(), np.asarray(it).ravel(), n)
        for _ in range(n_steps):
            it = f_step(packed, it)
        incomplete = bool(np.asarray(it).ravel()[work])
        assert incomplete == (need > n_steps), need
        seen[incomplete] += 1
    # with 5 steps the instances have both kinds, so that the flag is tested both ways
    assert seen[False] > 0 and (seen[True] > 0 or n_steps > 5)


def test_an_unsolved_qp_sets_qp_incomplete_and_sends_a_clamped_move() -> None:
    from k2gen.controllers import get_spec
    from k2gen.controllers.qp_stage import INCOMPLETE_BIT
    from k2gen.studies.qp_validation import Stepper

    # a jump from rest to 75 %: the first move wants U_max, the slew bound allows 100 mA;
    # stopped before its first step, the iterate is the unconstrained minimizer
    spec = get_spec("k2_cmpc")
    st = spec.solver
    stepper = Stepper(spec=spec)
    qp, carry, it = st.prepare(stepper.x, stepper.calib, 1.0, 0.0, 0.75 * LIMITS.p_max_bar)
    unconstrained = float(np.asarray(it).ravel()[0])
    _, u, status, _ = st.finish(stepper.x, carry, it, stepper.calib, 1.0)
    assert int(status) & (1 << INCOMPLETE_BIT.bit)
    assert unconstrained * float(np.asarray(carry).ravel()[4]) * LIMITS.u_max_ma > 100.0
    assert float(u) == pytest.approx(spec.calibration()["dw_max_ma"])
    for _ in range(st.n_iter):
        it = st.iterate(qp, it)
    _, u, status, _ = st.finish(stepper.x, carry, it, stepper.calib, 1.0)
    assert not int(status) & (1 << INCOMPLETE_BIT.bit)
    assert float(u) == pytest.approx(100.0, abs=1e-6)
