"""k2_alqr: adaptive LQR behind the valve bank, its Riccati equation solved on the ECU (ch. 5).

The front end of k2_ampc (:mod:`k2gen.controllers.front_end`: guards, the valve bank, the
normalized-gradient correction, the output bias and the prediction through the delay)
gives, every sample, the first-order model of the hypothesis in use at the predicted
pressure and its current lag. The LQR regulates the deviation from that model's steady
state for the reference, ``u_ss = u_dz + ((1 - a) r - bias) / g``, with the state

    x = ((p - r) / P_max, g (i - u_ss) / P_max),    v = g (u - u_ss) / P_max,

``p`` and ``i`` the predicted pressure and acting current: ``x+ = A x + B v`` with
``A = [[a, c], [0, c]]``, ``B = (1 - c, 1 - c)``, ``a`` the pole, ``c`` the lag pole. The
input is measured by the pressure it moves per sample, so that down to the valve gain
``q_gain_ref`` the gain drops out and the loop is equally fast at every gain; below it the
state weights shrink with ``(g / q_gain_ref)^2``, so that a valve of little gain (the
single model, 3 to 9 times less than the three-region one) does not turn sensor noise into
``1 / g`` times more current. The cost is ``s^2 (q_x x_1^2 + q_i x_2^2) + v^2`` with
``s = min(1, g / q_gain_ref)``; the infinite-horizon gain (5.5)-(5.6) follows from the
Riccati solution of :mod:`k2gen.symbolic.riccati`: ``N_DOUBLINGS`` doublings, that is
``2^N_DOUBLINGS`` Riccati iterations, applied to the previous sample's solution. The
output bias is the integral action (the thesis's integral state (5.3) wound up during
every saturated rise).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi as ca

from k2gen.actuator.model import HammersteinModel, Limits
from k2gen.controllers.assemble import assemble
from k2gen.controllers.front_end import FrontEnd, FrontEndResult
from k2gen.controllers.front_end_fields import LAW_STATUS_BIT, OTHERS_NOMINAL
from k2gen.controllers.law import LawResult, Prepared
from k2gen.controllers.spec import CalibField, ControllerSpec, Signal, StatusBit
from k2gen.symbolic.logic import both, clamp, in_range, select
from k2gen.symbolic.riccati import doubling_step, lqr_gain, pack, riccati_map, unpack
from k2gen.symbolic.valve_bank import gain_share

#: doublings per sample, 2^8 = 256 Riccati iterations, warm-started (docs/alqr.md has how
#: fast the gain follows a jump of the model)
N_DOUBLINGS = 8
RICCATI_STATE = (
    Signal("ric_s_11", "-", "Riccati solution, pressure entry (full-scale units)"),
    Signal("ric_s_12", "-", "Riccati solution, cross entry"),
    Signal("ric_s_22", "-", "Riccati solution, current entry"),
    Signal("lqr_pole", "-", "pole of the model the Riccati solution is for"),
    Signal("lqr_lag_pole", "-", "current-lag pole of the model the solution is for"),
    Signal("lqr_q_factor", "-", "(g / q_gain_ref)^2 (at most 1) the state weights were "
           "scaled by for the solution"),
)

SOLVER_BIT = StatusBit(LAW_STATUS_BIT, "RICCATI_FAILED", "the Riccati solution or the gain "
                       "was not finite: the last move is held and the next sample starts cold",
                       reaction="as STATE_RESTARTED: a trouble code when it repeats")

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
              "steady state, in the pressure it drives per sample: damps the current lag"),
            f("q_gain_ref", 2e-3, 0.0, 1.0, "bar/mA", "below this valve gain g both "
              "weights shrink by (g / q_gain_ref)^2 (0: the same weights at every gain)"))


def lqr_model(pole: ca.SX, lag_pole: ca.SX) -> tuple[ca.SX, ca.SX]:
    """``A``, ``B`` of the regulated deviation (pressure, lagged current), full scale."""
    A = ca.vertcat(ca.horzcat(pole, lag_pole), ca.horzcat(0.0, lag_pole))
    B = ca.vertcat(1.0 - lag_pole, 1.0 - lag_pole)
    return A, B


def cost_weights(c: dict[str, ca.SX]) -> ca.SX:
    """``Q`` as calibrated, before :func:`weight_factor` (the input's weight is 1)."""
    return ca.diag(ca.vertcat(c["q_x"], c["q_i"]))


def weight_factor(c: dict[str, ca.SX], gain: ca.SX) -> ca.SX:
    """The factor on ``Q`` at the valve's local gain ``gain`` (bar/mA): at most 1.

    The input is weighed by the pressure it drives, so with the same ``Q`` a valve of
    little gain would get as fast a loop and turn sensor noise into ``1 / g`` times more
    current: below ``q_gain_ref`` the weights shrink with the square of the gain.
    """
    share = gain_share(gain, c["q_gain_ref"])
    return share * share


def solution_entries(S: ca.SX) -> list[ca.SX]:
    """The three entries of a symmetric 2x2 as stored in the state."""
    return [S[0, 0], S[0, 1], S[1, 1]]


def solution_matrix(entries: list[ca.SX]) -> ca.SX:
    """A symmetric 2x2 from its three stored entries."""
    return ca.vertcat(ca.horzcat(entries[0], entries[1]), ca.horzcat(entries[1], entries[2]))


#: what prepare hands to finish (after the front end's carry head)
CARRY = ("pole", "lag_pole", "q_factor", "x_1", "x_2", "u_ss", "ma_per_unit")


@dataclass(frozen=True)
class LqrLaw:
    """The LQR about the model's steady state, its Riccati solution doubled every sample.

    In C the doubling is one small function called ``N_DOUBLINGS`` times in a loop, not
    unrolled: 4 KB of code instead of about 13 KB, for 14 % more instructions (Cortex-M7).
    """

    limits: Limits
    fields: tuple[CalibField, ...] = field(default_factory=law_fields)
    state: tuple[Signal, ...] = RICCATI_STATE
    outputs: tuple[Signal, ...] = ()
    outputs_from_state: tuple[tuple[str, str], ...] = ()
    status_bits: tuple[StatusBit, ...] = (SOLVER_BIT,)
    n_iter: int = N_DOUBLINGS
    summary: str = SUMMARY.format(n=N_DOUBLINGS, iters=2 ** N_DOUBLINGS)

    def initial_state(self, c: dict[str, ca.SX]) -> list:
        """The Riccati solution, cold (zero).

        The first sample's doublings give the gain of a 256-step horizon.
        """
        return [ca.DM.zeros(len(RICCATI_STATE))]

    def prepare(self, fe: FrontEndResult, c: dict[str, ca.SX], x_law: list[ca.SX]
                ) -> Prepared:
        """The deviation state and the doubling's starting point."""
        P = self.limits.p_max_bar
        loc, lag = fe.pred.local, fe.lag_pole
        u_ss = loc.u_dz + ((1.0 - loc.pole) * fe.r_bar - fe.model.bias_bar) / loc.gain
        x_1 = (fe.pred.p_bar - fe.r_bar) / P
        x_2 = loc.gain * (fe.pred.current_ma - u_ss) / P
        A, B = lqr_model(loc.pole, lag)
        factor = weight_factor(c, loc.gain)
        start = pack(A, ca.mtimes(B, B.T), cost_weights(c) * factor)
        return Prepared([loc.pole, lag, factor, x_1, x_2, u_ss, P / loc.gain], start)

    def iteration(self, name: str, prepared: Prepared, real: str) -> ca.Function:
        """One doubling, the same in both precisions."""
        it = ca.SX.sym("it", prepared.start.shape[0])
        # dense: the C buffers hold every entry, structural zeros included
        return ca.Function(name, [it], [ca.densify(pack(*doubling_step(*unpack(it))))],
                           ["it"], ["it_next"])

    def finish(self, carry: ca.SX, it: ca.SX, c: dict[str, ca.SX], calib_ok: ca.SX,
               x_law: list[ca.SX], u_hold_ma: ca.SX) -> LawResult:
        """Warm start, gain, law, saturation and the Riccati state."""
        fin = dict(zip(CARRY, ca.vertsplit(carry), strict=True))
        A, B = lqr_model(fin["pole"], fin["lag_pole"])
        S = riccati_map(*unpack(it), solution_matrix(x_law[:3]))
        K = lqr_gain(A, B, ca.SX(1.0), S)
        u_free = fin["u_ss"] - fin["ma_per_unit"] * (K[0] * fin["x_1"] + K[1] * fin["x_2"])
        ok = in_range(u_free, -1e9, 1e9)  # NaN and infinities fail
        for entry in solution_entries(S):
            ok = both(ok, in_range(entry, -1e30, 1e30))
        u_law = clamp(select(ok, u_free, u_hold_ma), 0.0, self.limits.u_max_ma)
        # invalid calibration: the Riccati solution frozen; a failed one restarts cold
        s_next = [select(both(calib_ok, ok), new, select(calib_ok, 0.0, old))
                  for new, old in zip(solution_entries(S), x_law[:3], strict=True)]
        solved_for = (fin["pole"], fin["lag_pole"], fin["q_factor"])
        model = [select(calib_ok, new, old)
                 for new, old in zip(solved_for, x_law[3:], strict=True)]
        return LawResult(u_law, select(calib_ok, ok, 1.0), [*s_next, *model])


def make_spec(prefix: str = "k2_alqr", real: str = "double", limits: Limits | None = None,
              bases: Sequence[HammersteinModel] | None = None) -> ControllerSpec:
    """The spec of k2_alqr (``real="float"``: its twin).

    ``bases`` are the base models of the valve bank (by default the thesis's two).
    """
    # the bank judges the base model not in use by its identified model alone: more of the
    # hydraulics envelope passes (docs/hydraulics.md's candidate lines, docs/robustness.md's
    # 10,000 plants), no fewer of §8's corners and every one of §7's
    front = FrontEnd.create(limits, "ng", bases, OTHERS_NOMINAL)
    return assemble(front, LqrLaw(front.limits), prefix, real)
