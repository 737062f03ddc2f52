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
from k2gen.symbolic.valve_fold import near_fold

DEFAULT_HORIZONS = Horizons(hp=20, hc=2, lagged_outputs=True)
CLOSED_VALVE_MA = 0.5
#: the most dual active-set steps per sample, the first of which only finds the row to
#: add (:func:`k2gen.symbolic.dual_active_set.start`); the C ends them as soon as the QP is
#: solved (most samples need no step after the first). On 10^4 plants of each envelope at
#: three levels none of the campaign's closed loops (float64) needs more, docs/cmpc.md;
#: before issue 27's bound on the trajectory the hydraulic envelope's needed up to 21 (at
#: 16, 2 of its 30,000 runs were incomplete), with it none needs more than 16 there and
#: 14 on the standard envelope (``k2gen.studies.qp_incomplete.envelope_incomplete``), so
#: 21 keeps a margin for other calibrations. Beyond, QP_INCOMPLETE is set and the first
#: move stays in its range
N_ITERATIONS = 21
#: a violation below ``tol`` counts as satisfied (scaled units: 1e-6 of U_max is 0.001 mA).
#: float32's rounding can leave a row a few 1e-6 over its bound, step after step: on the
#: hydraulic envelope that sets QP_INCOMPLETE in some runs (docs/cmpc.md); 1e-5 would flag
#: fewer but let the twin's first move part from float64's by up to 0.9 mA on a ramp (1e-6:
#: 0.05 mA, issue 28's bound). float32 also puts the point back onto its active rows in
#: finish (``polish``): the steps' own point drifts off them by up to 100 mA on
#: ill-conditioned weights, in float64 by 4e-7 mA at most (docs/cmpc.md)
SOLVER_SETTINGS = {"double": das.DasSettings(tol=1e-10, eps=1e-12),
                   "float": das.DasSettings(tol=1e-6, eps=1e-6, polish=True)}
ESTIMATOR = ESTIMATORS["ng"]
#: the solver's status bit, the first of the law's own
SOLVER_BIT = StatusBit(LAW_STATUS_BIT, "SOLVER_FAILED", "the QP's solution was not finite "
                       "although the state passed its check: the last move is held",
                       reaction="as STATE_RESTARTED: a trouble code when it repeats")
#: the QP's steps ended before its solution (docs/cmpc.md has how often)
INCOMPLETE_BIT = StatusBit(LAW_STATUS_BIT + 1, "QP_INCOMPLETE", "the QP needed more dual "
                           "steps than the solver has: the move sent is the last iterate's "
                           "first move clamped into [0, U_max] and the slew bound, feasible "
                           "but not the optimum",
                           reaction="none for a single sample; count it: one that repeats "
                                    "means a calibration or a valve far from those validated "
                                    "(docs/cmpc.md): review them")
STATUS_BITS = (SOLVER_BIT, INCOMPLETE_BIT)
#: QP_INCOMPLETE's value in the status word
INCOMPLETE_FLAG = float(1 << INCOMPLETE_BIT.bit)


#: the largest ``r_dw_gain_ref / g`` the move weight takes (100 x r_dw at most)
GAIN_RATIO_MAX = 10.0
#: how much faster than the valve alone the reference trajectory may close an error, 1/s
#: (:func:`trajectory_pole`; docs/hydraulics.md has the candidates measured)
REF_RATE_MAX_PER_S = 80.0
#: how near a folding boundary of the valve model the trajectory keeps ``ref_pole``, bar
FOLD_BAND_BAR = 3.0
#: the law before issue 27's bound on the trajectory, as a calibration
LAW_BEFORE = {"ref_rate_max_per_s": 1e4}


def law_fields() -> tuple[CalibField, ...]:
    """Weights, reference trajectory and constraint settings of the QP."""
    f = CalibField
    return (
        f("q_p", 1e8, 0.0, 1e12, "1/bar^2", "pressure tracking weight Q_p", lo_open=True),
        f("r_dw", 1e4, 0.0, 1e12, "1/mA^2", "weight of the change of the current per sample"),
        f("r_dw_gain_ref", 2e-3, 0.0, 1.0, "bar/mA", "the move weight is r_dw x "
          "(r_dw_gain_ref / g)^2 at the valve's local gain g (0: r_dw at every gain)"),
        f("ref_pole", 0.7, 0.0, 1.0, "-", "fastest pole of the reference trajectory per "
          "sample, and its pole near a fold of the valve model (0: the reference itself at "
          "every step)", hi_open=True),
        f("ref_rate_max_per_s", REF_RATE_MAX_PER_S, 0.0, 1e4, "1/s", "the reference "
          "trajectory closes the error at most this much faster than the valve alone: its "
          "pole is at least the valve's local pole - Ts x this (1e4: ref_pole alone)"),
        f("fold_band_bar", FOLD_BAND_BAR, 0.0, 1000.0, "bar", "within this of a region "
          "boundary where the valve model folds, ref_pole alone (0: nowhere)"),
        f("rho_slack", 1e10, 0.0, 1e16, "1/bar^2", "penalty of the output-constraint slack",
          lo_open=True),
        f("overshoot_frac", 0.04, 0.0, 1.0, "-", "pressure ceiling above the reference "
          "(inside the 5 % settling band, so that riding it counts as settled)"),
        f("dw_max_ma", 100.0, 0.0, 1000.0, "mA", "slew-rate bound per sample", lo_open=True),
    )


def front_end_qp(fe: FrontEndResult, c: dict[str, ca.SX], horizons: Horizons,
                 limits: Limits) -> Qp:
    """The QP of one sample behind the front end ``fe``: :func:`sample_qp` on its prediction."""
    fold = near_fold(fe.model.bases, fe.pred.hypothesis, fe.pred.p_bar, c["fold_band_bar"])
    return sample_qp(fe.pred.local, fe.lag_pole, fe.model.bias_bar, fe.pred.p_bar,
                     fe.pred.current_ma, fe.bank.u_past[0], fe.r_bar, c, horizons, limits,
                     fold)


def sample_qp(loc: vb.Local, lag_pole: ca.SX, bias_bar: ca.SX, p_bar: ca.SX,
              current_ma: ca.SX, u_prev_ma: ca.SX, r_bar: ca.SX, c: dict[str, ca.SX],
              horizons: Horizons, limits: Limits, near_fold: ca.SX) -> Qp:
    """The QP of one sample from the predicted pressure ``p_bar`` and current.

    From there the next move acts at once through the lag ``lag_pole``; the model's dead
    zone and the output bias are a constant drive of the model in the current ``loc``.
    ``c`` holds the fields of :func:`law_fields`; the current's range is 0 .. U_max.
    ``near_fold`` (0/1) says the pressure is near a folding boundary of the valve model
    (:func:`trajectory_pole`).
    """
    actuator = Actuator(lag_pole, current_ma)
    # bounded, so that a mis-set gain cannot make the QP's Hessian overflow in float32
    ratio = ca.fmin(c["r_dw_gain_ref"] / loc.gain, GAIN_RATIO_MAX)
    r_dw = ca.if_else(c["r_dw_gain_ref"] > 0.0, c["r_dw"] * ratio * ratio, c["r_dw"])
    weights = QpWeights(c["q_p"], 0.0, 0.0, r_dw, c["rho_slack"], c["overshoot_frac"],
                        c["dw_max_ma"])
    return condensed_qp(loc.pole, loc.gain, p_bar, u_prev_ma, 0.0, r_bar, limits.u_max_ma,
                        weights, horizons, limits, actuator,
                        drive_bar=bias_bar - loc.gain * loc.u_dz,
                        ref_decay=trajectory_pole(loc.pole, near_fold, c, limits))


def trajectory_pole(valve_pole: ca.SX, near_fold: ca.SX, c: dict[str, ca.SX],
                    limits: Limits) -> ca.SX:
    """The reference trajectory's pole per sample: ``ref_pole``, or slower than it.

    Tracking the trajectory, the loop closes an error at its pole, and the faster that is
    than the valve's own pole the more gain the feedback has. The oil line, the sensor
    filter and the delays no model here carries (docs/requirements.md §8) need less: the
    pole stays at least ``valve_pole - Ts * ref_rate_max_per_s``, the error closed at most
    that rate faster than the valve alone closes it. Near a boundary where the valve model
    folds (``near_fold`` 1, :func:`k2gen.symbolic.valve_fold.near_fold`) only a fast loop
    holds the pressure, and the trajectory keeps ``ref_pole``.

    Examples
    --------
    >>> c = {"ref_pole": 0.7, "ref_rate_max_per_s": 80.0}
    >>> lim = Limits(u_max_ma=1000.0, p_max_bar=42.0, ts_s=1e-3)
    >>> [round(float(trajectory_pole(ca.SX(a), ca.SX(f), c, lim)), 4)
    ...  for a, f in ((0.9513, 0.0), (0.9939, 0.0), (0.9513, 1.0), (0.7, 0.0))]
    [0.8713, 0.9139, 0.7, 0.7]

    """
    capped = ca.fmax(c["ref_pole"], valve_pole - limits.ts_s * c["ref_rate_max_per_s"])
    return select(near_fold, c["ref_pole"], capped)


def solver_start(fe: FrontEndResult, c: dict[str, ca.SX], horizons: Horizons,
                 limits: Limits, real: str, carry: tuple[ca.SX, ...] = ()) -> Prepared:
    """The QP behind the front end ``fe``, packed for the solver, and the solver's start.

    ``real`` is the C real type (the solver's thresholds).

    The carry to finish is what :func:`applied_move` needs of the QP (the column scales,
    then the first move's range: ``horizons.n + 2`` entries), then ``carry``. The slack's
    bound is the last row of ``G`` (:meth:`Horizons.inequality_rows`), the iteration's
    sparsity pattern.
    """
    qp = front_end_qp(fe, c, horizons, limits)
    G, h = inequality_form(qp.A, qp.lower, qp.upper, *horizons.inequality_rows())
    Hinv = das.inverse(qp.H)
    polish = SOLVER_SETTINGS[real].polish
    start = das.start(qp.H, Hinv, qp.g, G, h, G.shape[0] - 1, bounds=polish)
    # row 0 is the first move alone: its bounds are its range and slew, in full scale
    to_finish = ca.vertcat(qp.col_scale, qp.lower[0], qp.upper[0])
    return Prepared([*ca.vertsplit(to_finish), *carry], start,
                    data=das.pack(qp.H, qp.g, G, h, Hinv), data_name="qp", pattern=G,
                    work_index=das.Layout(horizons.n).work_index)


def iteration(name: str, prepared: Prepared, real: str) -> ca.Function:
    """One dual active-set step on the QP of :func:`solver_start`, in precision ``real``."""
    return das.iteration_function(name, prepared.pattern, prepared.data.shape[0],
                                  SOLVER_SETTINGS[real])


def sent_point(it: ca.SX, n: int, real: str, passes: int | None = None) -> ca.SX:
    """The point finish takes from the solver's last state ``it`` (``n`` variables).

    The steps' own point, or where ``real``'s solver polishes, that point put back onto
    its active rows (:func:`k2gen.symbolic.dual_active_set.polished`). ``passes`` of that
    instead of the C's is for measuring them (0: the steps' own point).
    """
    if passes is None:
        passes = das.PASSES if SOLVER_SETTINGS[real].polish else 0
    return das.polished(it, n, passes) if passes else it[:n]


def applied_move(it: ca.SX, to_finish: ca.SX, u_hold_ma: ca.SX, u_max_ma: float, real: str
                 ) -> tuple[ca.SX, ca.SX, ca.SX]:
    """Whether the solver held, the current it asks for and whether the QP is unsolved.

    ``it`` is the solver's last state, ``to_finish`` what :func:`solver_start` handed on;
    ``u_hold_ma`` the move held when the solver broke down; ``real`` the C real type. The
    current is before the front end's gate. The third is 1 when the steps ended before the
    solution (status bit QP_INCOMPLETE): the move is then the last iterate's first move
    clamped into its range and slew bound. The point is :func:`sent_point`'s.
    """
    n = to_finish.shape[0] - 2
    raw = sent_point(it, n, real) * to_finish[:n]  # back to full-scale units
    # a solver breakdown (a non-finite solution, from a corrupted state) must not reach
    # the valve: the last move is held
    solver_ok = ca.SX(1.0)
    for i in range(n):
        solver_ok = both(solver_ok, in_range(raw[i], -1e6, 1e6))
    # the last iterate of an unsolved QP is the minimizer on fewer rows than the
    # solution's: its first move, kept within the current range and the slew bound, is sent
    first = clamp(raw[0], to_finish[n], to_finish[n + 1])
    u0 = clamp(select(solver_ok, first * u_max_ma, u_hold_ma), 0.0, u_max_ma)
    incomplete = both(solver_ok, das.unsolved(it, n))
    # the solver lands on a closed valve only to within its accuracy: below half a mA
    # is that residue
    return solver_ok, ca.if_else(u0 > CLOSED_VALVE_MA, u0, 0.0), incomplete
