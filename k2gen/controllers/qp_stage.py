"""The constrained horizon MPC's QP behind the front end, shared by k2_cmpc and k2_mmpc.

Every sample, from the first-order model of the hypothesis in use at the predicted
pressure, its current lag and the pressure when the next move starts to act
(:mod:`k2gen.controllers.front_end`), the condensed QP of :mod:`k2gen.symbolic.qp` (current
range, slew-rate and soft overshoot constraints, the move weight) puts the predicted pressure
on a first-order reference trajectory over the horizon; the output bias in the model is its
integral action. Its decision is the valve current itself: the model is linear in the
current, its dead zone a constant drive, so there is no dead-zone inverse after it. Here are
its calibration fields, its construction and solver start (the prepare stage's part) and the
move it sends (the finish stage's part).
"""

from __future__ import annotations

import casadi as ca

from k2gen.actuator.model import Limits
from k2gen.controllers.estimator_options import ESTIMATORS
from k2gen.controllers.front_end import FrontEndResult
from k2gen.controllers.front_end_fields import LAW_STATUS_BIT
from k2gen.controllers.law import Prepared
from k2gen.controllers.spec import CalibField, StatusBit
from k2gen.symbolic import dual_active_set as das
from k2gen.symbolic import valve_bank as vb
from k2gen.symbolic.logic import both, clamp, in_range, select
from k2gen.symbolic.qp import Actuator, Horizons, QpWeights, condensed_qp
from k2gen.symbolic.qp_scaling import Qp, inequality_form

DEFAULT_HORIZONS = Horizons(hp=20, hc=2, lagged_outputs=True)
CLOSED_VALVE_MA = 0.5
#: dual active-set steps per sample: every QP recorded in closed loop takes at most 7
#: (docs/cmpc.md has how many take how many; beyond, the first move stays in its range)
N_ITERATIONS = 7
#: a violation below ``tol`` counts as satisfied (scaled units: 1e-6 of U_max is 0.001 mA),
#: far above float32's rounding of a satisfied row
SOLVER_SETTINGS = {"double": das.DasSettings(tol=1e-10, eps=1e-12),
                   "float": das.DasSettings(tol=1e-6, eps=1e-6)}
ESTIMATOR = ESTIMATORS["ng"]
#: the solver's status bit, the first of the law's own
SOLVER_BIT = StatusBit(LAW_STATUS_BIT, "SOLVER_FAILED", "the QP's solution was not finite "
                       "although the state passed its check: the last move is held",
                       reaction="as STATE_RESTARTED: a trouble code when it repeats")


#: the largest ``r_dw_gain_ref / g`` the move weight takes (100 x r_dw at most)
GAIN_RATIO_MAX = 10.0


def law_fields() -> tuple[CalibField, ...]:
    """Weights, reference trajectory and constraint settings of the QP."""
    f = CalibField
    return (
        f("q_p", 1e8, 0.0, 1e12, "1/bar^2", "pressure tracking weight Q_p", lo_open=True),
        f("r_dw", 1e4, 0.0, 1e12, "1/mA^2", "weight of the change of the current per sample"),
        f("r_dw_gain_ref", 2e-3, 0.0, 1.0, "bar/mA", "the move weight is r_dw x "
          "(r_dw_gain_ref / g)^2 at the valve's local gain g (0: r_dw at every gain)"),
        f("ref_pole", 0.7, 0.0, 1.0, "-", "pole of the reference trajectory per sample "
          "(0: the reference itself at every step)", hi_open=True),
        f("rho_slack", 1e10, 0.0, 1e16, "1/bar^2", "penalty of the output-constraint slack",
          lo_open=True),
        f("overshoot_frac", 0.04, 0.0, 1.0, "-", "pressure ceiling above the reference "
          "(inside the 5 % settling band, so that riding it counts as settled)"),
        f("dw_max_ma", 100.0, 0.0, 1000.0, "mA", "slew-rate bound per sample", lo_open=True),
    )


def sample_qp(loc: vb.Local, lag_pole: ca.SX, bias_bar: ca.SX, p_bar: ca.SX,
              current_ma: ca.SX, u_prev_ma: ca.SX, r_bar: ca.SX, c: dict[str, ca.SX],
              horizons: Horizons, limits: Limits, u_ceiling_ma: ca.SX | None = None) -> Qp:
    """The QP of one sample from the predicted pressure ``p_bar`` and current.

    From there the next move acts at once through the lag ``lag_pole``; the model's dead
    zone and the output bias are a constant drive of the model in the current ``loc``.
    ``c`` holds the fields of :func:`law_fields`; ``u_ceiling_ma`` is the largest current
    (U_max by default).
    """
    actuator = Actuator(lag_pole, current_ma)
    # bounded, so that a mis-set gain cannot make the QP's Hessian overflow in float32
    ratio = ca.fmin(c["r_dw_gain_ref"] / loc.gain, GAIN_RATIO_MAX)
    r_dw = ca.if_else(c["r_dw_gain_ref"] > 0.0, c["r_dw"] * ratio * ratio, c["r_dw"])
    weights = QpWeights(c["q_p"], 0.0, 0.0, r_dw, c["rho_slack"], c["overshoot_frac"],
                        c["dw_max_ma"])
    ceiling = limits.u_max_ma if u_ceiling_ma is None else u_ceiling_ma
    return condensed_qp(loc.pole, loc.gain, p_bar, u_prev_ma, 0.0, r_bar, ceiling,
                        weights, horizons, limits, actuator,
                        drive_bar=bias_bar - loc.gain * loc.u_dz, ref_decay=c["ref_pole"])


def solver_start(fe: FrontEndResult, c: dict[str, ca.SX], horizons: Horizons,
                 limits: Limits, u_ceiling_ma: ca.SX | None = None,
                 carry: tuple[ca.SX, ...] = ()) -> Prepared:
    """The QP behind the front end ``fe``, packed for the solver, and the solver's start.

    The carry to finish is what :func:`applied_move` needs of the QP (the column scales,
    then the first move's range: ``horizons.n + 2`` entries), then ``carry``. The slack's
    bound is the last row of ``G`` (:meth:`Horizons.inequality_rows`), the iteration's
    sparsity pattern.
    """
    qp = sample_qp(fe.pred.local, fe.lag_pole, fe.model.bias_bar, fe.pred.p_bar,
                   fe.pred.current_ma, fe.bank.u_past[0], fe.r_bar, c, horizons, limits,
                   u_ceiling_ma)
    G, h = inequality_form(qp.A, qp.lower, qp.upper, *horizons.inequality_rows())
    Hinv = das.inverse(qp.H)
    start = das.start(qp.H, Hinv, qp.g, G, h, G.shape[0] - 1)
    # row 0 is the first move alone: its bounds are its range and slew, in full scale
    to_finish = ca.vertcat(qp.col_scale, qp.lower[0], qp.upper[0])
    return Prepared([*ca.vertsplit(to_finish), *carry], start,
                    data=das.pack(qp.H, qp.g, G, h, Hinv), data_name="qp", pattern=G)


def iteration(name: str, prepared: Prepared, real: str) -> ca.Function:
    """One dual active-set step on the QP of :func:`solver_start`, in precision ``real``."""
    return das.iteration_function(name, prepared.pattern, prepared.data.shape[0],
                                  SOLVER_SETTINGS[real])


def applied_move(x_scaled: ca.SX, to_finish: ca.SX, u_hold_ma: ca.SX, u_max_ma: float
                 ) -> tuple[ca.SX, ca.SX]:
    """Whether the solver held, and the current it asks for (before the front end's gate).

    ``x_scaled`` is the solver's solution, ``to_finish`` what :func:`solver_start` handed
    on; ``u_hold_ma`` the move held when the solver broke down.
    """
    n = x_scaled.shape[0]
    raw = x_scaled * to_finish[:n]  # back to full-scale units
    # a solver breakdown (a non-finite solution, from a corrupted state) must not reach
    # the valve: the last move is held
    solver_ok = ca.SX(1.0)
    for i in range(n):
        solver_ok = both(solver_ok, in_range(raw[i], -1e6, 1e6))
    # a QP that needed more steps than the solver has (none recorded, docs/cmpc.md) still
    # keeps its first move within the current range and the slew bound
    first = clamp(raw[0], to_finish[n], to_finish[n + 1])
    u0 = clamp(select(solver_ok, first * u_max_ma, u_hold_ma), 0.0, u_max_ma)
    # the solver lands on a closed valve only to within its accuracy: below half a mA
    # is that residue
    return solver_ok, ca.if_else(u0 > CLOSED_VALVE_MA, u0, 0.0)
