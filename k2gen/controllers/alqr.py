"""k2_alqr: adaptive LQR behind the valve bank, its Riccati equation solved on the ECU (ch. 5).

The front end of k2_ampc (:mod:`k2gen.controllers.front_end`: guards, the valve bank, the
normalized-gradient correction, the output bias and the prediction through the delay)
gives, every sample, the first-order model of the hypothesis in use at the predicted
pressure and its current lag. The LQR regulates the deviation from that model's steady
state for the reference, ``u_ss = u_dz + ((1 - a) r - bias) / g``, with the state

    x = ((p - r) / P_max, g (i - u_ss) / P_max),    v = g (u - u_ss) / P_max,

``p`` and ``i`` the predicted pressure and acting current: ``x+ = A x + B v`` with
``A = [[a, c], [0, c]]``, ``B = (1 - c, 1 - c)``, ``a`` the pole, ``c`` the lag pole. The
input is measured by the pressure it moves per sample, so that the gain ``g`` drops out:
the loop is as fast on the single model as on the three-region one (3 to 9 times its gain),
and the Riccati equation depends on the two poles alone. The cost is
``q_x x_1^2 + q_i x_2^2 + v^2``; the infinite-horizon gain (5.5)-(5.6) follows from the
Riccati solution of :mod:`k2gen.symbolic.riccati`: ``N_DOUBLINGS`` doublings, that is
``2^N_DOUBLINGS`` Riccati iterations, applied to the previous sample's solution. The
output bias is the integral action (the thesis's integral state (5.3) wound up during
every saturated rise).
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca

from k2gen.actuator.model import SINGLE_MODEL, HammersteinModel, Limits
from k2gen.controllers.estimator_options import ESTIMATORS
from k2gen.controllers.front_end import (
    DEFAULT_BASES,
    INIT_ONLY,
    OUTPUTS,
    OUTPUTS_FROM_STATE,
    STATUS_BITS,
    calibration_table,
    carried_state,
    front_end,
    initial_state,
    layout_for,
    past_currents,
    state_after,
    state_signals,
    status_word,
)
from k2gen.controllers.spec import (
    CalibField,
    ControllerSpec,
    CrossCheck,
    Signal,
    SolverStages,
    StatusBit,
)
from k2gen.symbolic import valve_bank as vb
from k2gen.symbolic.logic import both, clamp, in_range, select
from k2gen.symbolic.riccati import doubling_step, lqr_gain, pack, riccati_map, unpack

#: doublings per sample, 2^8 = 256 Riccati iterations, warm-started (docs/alqr.md has how
#: fast the gain follows a jump of the model)
N_DOUBLINGS = 8
ESTIMATOR = ESTIMATORS["ng"]
RICCATI_STATE = (
    Signal("ric_s_11", "-", "Riccati solution, pressure entry (full-scale units)"),
    Signal("ric_s_12", "-", "Riccati solution, cross entry"),
    Signal("ric_s_22", "-", "Riccati solution, current entry"),
    Signal("lqr_pole", "-", "pole of the model the Riccati solution is for"),
    Signal("lqr_lag_pole", "-", "current-lag pole of the model the solution is for"),
)

SOLVER_BIT = StatusBit(3, "RICCATI_FAILED", "the Riccati solution or the gain was not "
                       "finite: the last move is held and the next sample starts cold")

SUMMARY = (
    "Adaptive LQR (thesis ch. 5) behind the valve bank of k2_ampc: the bank picks the base "
    "model, delay and current lag that predict the last samples best, the "
    "normalized-gradient estimate corrects its pole and gain, an output bias gives the "
    "integral action and the pressure is predicted through the delay; the LQR then "
    "regulates the predicted pressure and the lagged current about the model's steady "
    "state for the reference, its infinite-horizon gain (5.5)-(5.6) from {n} doublings "
    "({iters} Riccati iterations) of the Riccati equation warm-started from the previous "
    "sample; saturation to [0, U_max]. docs/robustness.md has the campaign that chose "
    "this design, docs/alqr.md the Riccati solve against scipy's."
)


def law_fields() -> tuple[CalibField, ...]:
    """The LQR's weights."""
    f = CalibField
    return (f("q_x", 0.7, 0.0, 1e6, "-", "pressure weight Q_x (5.5), against a weight of 1 "
              "on the pressure a move drives per sample (both in bar)", lo_open=True),
            f("q_i", 4.0, 0.0, 1e6, "-", "weight of the lagged current's deviation from the "
              "steady state, in the pressure it drives per sample: damps the current lag"))


def lqr_model(pole: ca.SX, lag_pole: ca.SX) -> tuple[ca.SX, ca.SX]:
    """``A``, ``B`` of the regulated deviation (pressure, lagged current), full scale."""
    A = ca.vertcat(ca.horzcat(pole, lag_pole), ca.horzcat(0.0, lag_pole))
    B = ca.vertcat(1.0 - lag_pole, 1.0 - lag_pole)
    return A, B


def cost_weights(c: dict[str, ca.SX]) -> ca.SX:
    """``Q`` (the input's weight is 1)."""
    return ca.diag(ca.vertcat(c["q_x"], c["q_i"]))


def solution_entries(S: ca.SX) -> list[ca.SX]:
    """The three entries of a symmetric 2x2 as stored in the state."""
    return [S[0, 0], S[0, 1], S[1, 1]]


def solution_matrix(entries: list[ca.SX]) -> ca.SX:
    """A symmetric 2x2 from its three stored entries."""
    return ca.vertcat(ca.horzcat(entries[0], entries[1]), ca.horzcat(entries[1], entries[2]))


#: what prepare hands to finish before the front end's state
CARRY = ("meas_ok", "ref_ok", "r", "error_bar", "pole", "lag_pole", "x_1", "x_2", "u_ss",
         "ma_per_unit")
FINISH_CALIB = ("r_open_bar",)


def build_stages(prefix: str, limits: Limits, bases: Sequence[HammersteinModel]
                 ) -> tuple[tuple[CalibField, ...], tuple[CrossCheck, ...],
                            tuple[Signal, ...], SolverStages, ca.Function]:
    """Calibration, relations, state, the staged step (prepare, doubling x N, finish), init.

    In C the doubling is one small function called ``N_DOUBLINGS`` times in a loop, not
    unrolled: 4 KB of code instead of about 13 KB, for 14 % more instructions (Cortex-M7).
    """
    fields, checks = calibration_table(limits, ESTIMATOR, bases, law_fields())
    layout = layout_for(bases)
    state = (*state_signals(layout, ESTIMATOR, bases), *RICCATI_STATE)
    c = {f.name: ca.SX.sym(f.name) for f in fields}
    step_names = [f.name for f in fields if f.name not in INIT_ONLY]
    x = ca.SX.sym("x", len(state))
    xs = ca.vertsplit(x)
    calib_ok, p_meas, p_ref = ca.SX.sym("calib_ok"), ca.SX.sym("p_meas"), ca.SX.sym("p_ref")

    carry, start = _prepare_outputs(xs, c, calib_ok, p_meas, p_ref, limits, bases)
    prepare = ca.Function(f"{prefix}_prepare",
                          [x, *[c[n] for n in step_names], calib_ok, p_meas, p_ref],
                          [ca.densify(carry), ca.densify(start)],
                          ["x", *step_names, "calib_ok", "p_meas", "p_ref"],
                          ["carry", "iterate"])
    it = ca.SX.sym("it", start.shape[0])
    # dense: the C buffers hold every entry, structural zeros included
    iterate = ca.Function(f"{prefix}_iterate", [it],
                          [ca.densify(pack(*doubling_step(*unpack(it))))], ["it"], ["it_next"])
    carry_in, it_in = ca.SX.sym("carry", carry.shape[0]), ca.SX.sym("it", start.shape[0])
    x_next, u, status, error = _finish(xs, carry_in, unpack(it_in), c, calib_ok, limits,
                                       layout)
    finish = ca.Function(f"{prefix}_finish",
                         [x, carry_in, it_in, *[c[n] for n in FINISH_CALIB], calib_ok],
                         [x_next, u, status, error],
                         ["x", "carry", "it", *FINISH_CALIB, "calib_ok"],
                         ["x_next", "u", "status", "pred_error"])
    # the Riccati solution starts cold (zero): the first sample's doublings give the gain
    # of a 256-step horizon
    x0 = ca.vertcat(initial_state(layout, ESTIMATOR, c), ca.DM.zeros(len(RICCATI_STATE)))
    init = ca.Function(f"{prefix}_casadi_init", [c[f.name] for f in fields], [x0],
                       [f.name for f in fields], ["x0"])
    stages = SolverStages(prepare, iterate, N_DOUBLINGS, finish, FINISH_CALIB)
    return fields, checks, state, stages, init


def _prepare_outputs(xs: list[ca.SX], c: dict[str, ca.SX], calib_ok: ca.SX, p_meas: ca.SX,
                     p_ref: ca.SX, limits: Limits, bases: Sequence[HammersteinModel]
                     ) -> tuple[ca.SX, ca.SX]:
    """Front end, the deviation state, the doubling's starting point; the carry to finish."""
    P = limits.p_max_bar
    fe = front_end(xs[:-len(RICCATI_STATE)], c, p_meas, p_ref, calib_ok, limits, ESTIMATOR,
                   bases)
    loc, lag = fe.pred.local, fe.lag_pole
    u_ss = loc.u_dz + ((1.0 - loc.pole) * fe.r_bar - fe.model.bias_bar) / loc.gain
    x_1 = (fe.pred.p_bar - fe.r_bar) / P
    x_2 = loc.gain * (fe.pred.current_ma - u_ss) / P
    A, B = lqr_model(loc.pole, lag)
    start = pack(A, ca.mtimes(B, B.T), cost_weights(c))
    carry = ca.vertcat(fe.meas_ok, fe.ref_ok, fe.r_bar, fe.error_bar, loc.pole, lag, x_1, x_2,
                       u_ss, P / loc.gain, *carried_state(fe))
    return carry, start


def _finish(xs: list[ca.SX], carry_in: ca.SX, doubled: tuple[ca.SX, ca.SX, ca.SX],
            c: dict[str, ca.SX], calib_ok: ca.SX, limits: Limits, layout: vb.Hypotheses
            ) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """Warm start, gain, law, saturation and the next state."""
    fin = dict(zip(CARRY, ca.vertsplit(carry_in[:len(CARRY)]), strict=True))
    carried = ca.vertsplit(carry_in[len(CARRY):])
    u_past = past_currents(xs, layout, ESTIMATOR)
    ric_old = xs[-len(RICCATI_STATE):]
    A, B = lqr_model(fin["pole"], fin["lag_pole"])
    S = riccati_map(*doubled, solution_matrix(ric_old[:3]))
    K = lqr_gain(A, B, ca.SX(1.0), S)
    u_free = fin["u_ss"] - fin["ma_per_unit"] * (K[0] * fin["x_1"] + K[1] * fin["x_2"])
    ok = in_range(u_free, -1e9, 1e9)  # NaN and infinities fail
    for entry in solution_entries(S):
        ok = both(ok, in_range(entry, -1e30, 1e30))
    u_max = limits.u_max_ma
    u_law = clamp(select(ok, u_free, u_past[0]), 0.0, u_max)
    # a reference at or below r_open_bar means "clutch open"; an invalid calibration
    # closes the valve too
    u = ca.if_else(both(calib_ok, c["r_open_bar"] < fin["r"]), u_law, 0.0)
    # invalid calibration: the Riccati solution frozen; a failed one restarts cold
    s_next = [select(both(calib_ok, ok), new, select(calib_ok, 0.0, old))
              for new, old in zip(solution_entries(S), ric_old[:3], strict=True)]
    model = [select(calib_ok, new, old)
             for new, old in zip((fin["pole"], fin["lag_pole"]), ric_old[3:], strict=True)]
    x_next = ca.vertcat(*state_after(xs, carried, u, layout, ESTIMATOR), *s_next, *model)
    status = status_word(fin["meas_ok"], fin["ref_ok"], calib_ok, select(calib_ok, ok, 1.0))
    return x_next, u, status, fin["error_bar"]


def make_spec(prefix: str = "k2_alqr", real: str = "double", limits: Limits | None = None,
              bases: Sequence[HammersteinModel] | None = None) -> ControllerSpec:
    """The spec of k2_alqr (``real="float"``: its twin).

    ``bases`` are the base models of the valve bank (by default the thesis's two).
    """
    limits = limits or SINGLE_MODEL.limits
    bases = tuple(bases or DEFAULT_BASES)
    fields, checks, state, stages, init = build_stages(prefix, limits, bases)
    return ControllerSpec(
        prefix=prefix, real=real, limits=limits, calib=fields, cross_checks=checks,
        state=state, outputs=OUTPUTS, status_bits=STATUS_BITS + (SOLVER_BIT,),
        step=stages.composed_step(prefix), init=init,
        summary=SUMMARY.format(n=N_DOUBLINGS, iters=2 ** N_DOUBLINGS),
        outputs_from_state=OUTPUTS_FROM_STATE,
        init_only=tuple(n for n in INIT_ONLY if n in {f.name for f in fields}),
        solver=stages,
    )
