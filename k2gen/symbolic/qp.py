"""The condensed QP of k2_cmpc, k2_mmpc (thesis 2.20-2.25, 2.32, 2.35; docs/requirements.md §5.1).

Decision ``z = (w_0 .. w_{Hc-1}, s)``: the virtual input over the control horizon (the tail
up to ``Hp`` holds ``w_{Hc-1}``, rule 2 after (2.26)) and one slack ``s >= 0`` that softens
every output constraint, so the problem is always feasible. Everything is in full-scale
units (``w / U_max``, ``p / P_max``) so that the solver sees a well-scaled problem. The QP is
written in OSQP's form ``min 1/2 z'Hz + g'z  s.t.  l <= A z <= u`` with the rows

- one box on the first move, ``max(0, w_{-1} - dw) <= w_0 <= min(w_max, w_{-1} + dw)``: its
  range and slew bounds in one row, since ``w_{-1}`` (the last move) is known;
- ``Hc - 1`` input bounds ``0 <= w_j <= w_max`` and ``Hc - 1`` slew bounds
  ``-dw <= w_j - w_{j-1} <= dw`` for the later moves;
- output bounds ``p_i - s <= ceiling``, the overshoot ceiling above the reference (at most
  ``P_max``), at ``i = 1 .. Hc`` and ``i = Hp`` only. That is exact, not an approximation:
  between two moves, and over the held tail, the first-order model with ``0 < pole < 1``
  (which the estimator's projection guarantees) moves monotonically, so the largest
  predicted pressure of the horizon is always at one of these samples;
- one slack row ``0 <= s``.

The cost is ``Q_p sum (r - p_i)^2 + Q_int sum q_i^2 + R sum w_j^2 + R_dw sum dw_j^2
+ rho_s (s^2 + s)``: ``Q_int > 0`` is the explicit integral action (2.32) with
``q_i = q_{i-1} + Ts (r - p_i)``; ``R_dw > 0`` with ``R = 0`` the implicit one through the
increments (2.35). Both are calibration weights of one QP.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from k2gen.actuator.model import Limits
from k2gen.symbolic.qp_scaling import UNBOUNDED, Qp, scaled_qp, sparse_rows

#: where a lagged prediction is constrained: every sample while a move still acts through
#: the delay and the lag, then every few samples
LAGGED_OUTPUT_SAMPLES = (1, 2, 3, 4, 5, 6, 8, 10, 13, 16, 20, 25, 30, 40, 50)


@dataclass(frozen=True)
class Horizons:
    """Prediction and control horizon, samples (a generation-time choice).

    ``lagged_outputs``: the prediction includes an actuator lag, with which the predicted
    pressure need not move monotonically between moves; the pressure is then constrained
    at the samples of :data:`LAGGED_OUTPUT_SAMPLES` (dense early, where a lagged response
    peaks, sparse late) instead of only after each move and at the end.
    """

    hp: int
    hc: int
    lagged_outputs: bool = False

    @property
    def n(self) -> int:
        """Decision variables."""
        return self.hc + 1

    @property
    def output_samples(self) -> list[int]:
        """Prediction steps (1-based) with an output constraint."""
        if self.lagged_outputs:
            return sorted({i for i in LAGGED_OUTPUT_SAMPLES if i <= self.hp} | {self.hp})
        return sorted(set(range(1, self.hc + 1)) | {self.hp})

    @property
    def two_sided_rows(self) -> int:
        """Rows with both bounds finite: the first move's box, then range and slew rows."""
        return 2 * self.hc - 1

    @property
    def m(self) -> int:
        """Rows of ``l <= Az <= u``."""
        return self.two_sided_rows + len(self.output_samples) + 1

    def inequality_rows(self) -> tuple[list[int], list[int]]:
        """Rows of ``l <= Az <= u`` with a finite upper side, and with a finite lower side."""
        n_out = len(self.output_samples)
        upper = list(range(self.two_sided_rows + n_out))
        lower = list(range(self.two_sided_rows)) + [self.two_sided_rows + n_out]
        return upper, lower


@dataclass(frozen=True)
class QpWeights:
    """Cost weights and constraint settings (calibration inputs, physical units)."""

    q_p: ca.SX
    q_int: ca.SX
    r_w: ca.SX
    r_dw: ca.SX
    rho_slack: ca.SX
    overshoot_frac: ca.SX
    dw_max_ma: ca.SX


@dataclass(frozen=True)
class Actuator:
    """The current lag between a move and the valve, as the QP predicts.

    ``acting_ma`` is the lagged input that acts now; each move enters it through
    ``v(k+1) = lag_pole v(k) + (1 - lag_pole) w(k)``. A transport delay is not part of
    the QP: the caller predicts through it first (k2_cmpc's front end).
    """

    lag_pole: ca.SX
    acting_ma: ca.SX


def _predictions(pole: ca.SX, gain_n: ca.SX, p_n: ca.SX, horizons: Horizons,
                 u_max_ma: float, actuator: Actuator | None, drive_n: ca.SX | None
                 ) -> list[list[ca.SX]]:
    """Predicted pressure (full scale) at steps 1..Hp, as free response and sensitivities.

    Entry 0 of each step is the free response, entry ``1 + j`` the sensitivity to the move
    ``w_j``. The prediction is linear in the moves, so each part is a recursion of its own; written
    out this way the QP costs about half the operations of differentiating the cost.
    ``drive_n`` (full scale, per sample) is a constant input of the free response.
    """
    hc = horizons.hc
    p = [p_n] + [ca.SX(0)] * hc
    if actuator is not None:
        v = [actuator.acting_ma / u_max_ma] + [ca.SX(0)] * hc
    out = []
    for i in range(horizons.hp):
        held = min(i, hc - 1)  # the move acting at step i (the tail holds the last one)
        inputs = [ca.SX(0)] + [ca.SX(1.0 if j == held else 0.0) for j in range(hc)]
        if actuator is not None:
            lag = actuator.lag_pole
            v = [lag * v[k] + (1.0 - lag) * u for k, u in enumerate(inputs)]
            inputs = v
        p = [pole * p[k] + gain_n * inputs[k] for k in range(hc + 1)]
        if drive_n is not None:
            p[0] = p[0] + drive_n
        out.append(p)
    return out


def condensed_qp(pole: ca.SX, gain_bar_per_ma: ca.SX, p_bar: ca.SX, w_prev_ma: ca.SX,
                 q_bar_s: ca.SX, r_bar: ca.SX, w_max_ma: ca.SX, weights: QpWeights,
                 horizons: Horizons, limits: Limits, actuator: Actuator | None = None,
                 drive_bar: ca.SX | None = None, ref_decay: ca.SX | None = None) -> Qp:
    """Build the QP of one sample from the estimated model and the present state.

    With an ``actuator``, the pressure is driven by the lagged move:
    ``v(k+i) = a_l v(k+i-1) + (1 - a_l) w(k+i)``, ``p(k+i+1) = pole p(k+i) + gain v(k+i)``.
    ``drive_bar`` adds a constant per sample to that model (an output bias, the dead zone
    of a model in the current itself). With ``ref_decay`` (``lambda``) the pressure tracks
    a first-order reference trajectory from ``p_bar``, ``r - lambda^i (r - p_bar)``, instead
    of ``r`` at every step; the overshoot ceiling stays relative to ``r``.
    ``H`` and ``g`` are the Hessian and the gradient at zero of the cost above, written out
    from the linear prediction (``tests/unit/test_cmpc_solver.py`` differentiates the cost
    itself and compares).
    """
    P, U = limits.p_max_bar, limits.u_max_ma
    n = horizons.n
    r_n, w_last = r_bar / P, w_prev_ma / U  # one node each: CasADi does not merge repeats
    p_n, drive_n = p_bar / P, None if drive_bar is None else drive_bar / P
    predictions = _predictions(pole, gain_bar_per_ma * (U / P), p_n, horizons, U, actuator,
                               drive_n)
    targets = [r_n] * horizons.hp
    if ref_decay is not None:
        gap, targets = r_n - p_n, []
        for _ in range(horizons.hp):
            gap = ref_decay * gap
            targets.append(r_n - gap)
    H, g = _tracking_cost(predictions, r_n, targets, q_bar_s / P, weights, horizons, limits)
    _add_move_cost(H, g, w_last, weights, horizons, limits)
    Hm = ca.SX(n, n)
    for j in range(n):
        for k in range(j + 1):
            Hm[j, k] = H[j][k]
            Hm[k, j] = H[j][k]
    outputs = [predictions[i - 1] for i in horizons.output_samples]
    unit = [{j: 1.0} for j in range(n)]
    slew = [{j: 1.0, j - 1: -1.0} for j in range(1, horizons.hc)]
    rows = [dict(enumerate([*p[1:], ca.SX(-1.0)])) for p in outputs]
    A = sparse_rows([*unit[:horizons.hc], *slew, *rows, unit[horizons.hc]], n)
    lower, upper = _row_bounds(r_n, w_last, w_max_ma / U,
                               ca.vertcat(*[p[0] for p in outputs]), weights, horizons, U)
    return scaled_qp(Hm, ca.vertcat(*g), A, lower, upper, horizons.hc)


def _tracking_cost(predictions: list[list[ca.SX]], r_n: ca.SX, targets: list[ca.SX],
                   q_n: ca.SX, weights: QpWeights, horizons: Horizons, limits: Limits
                   ) -> tuple[list[list[ca.SX]], list[ca.SX]]:
    """Lower triangle of ``H`` and ``g`` of the pressure and integral terms, and the slack's.

    The pressure tracks ``targets`` (one per step); the integral ``q_i = q_{i-1} + Ts (r -
    p_i)`` splits like the prediction: free part, per move.
    """
    P, ts = limits.p_max_bar, limits.ts_s
    hc, n = horizons.hc, horizons.n
    w_q, w_int = 2.0 * weights.q_p * (P * P), 2.0 * weights.q_int * (P * P)
    H = [[ca.SX(0)] * n for _ in range(n)]
    g = [ca.SX(0)] * n
    q = [q_n] + [ca.SX(0)] * hc
    for p, target in zip(predictions, targets, strict=True):
        q = [q[0] + ts * (r_n - p[0])] + [q[k] - ts * p[k] for k in range(1, hc + 1)]
        err = p[0] - target
        for j in range(hc):
            g[j] += w_q * err * p[1 + j] + w_int * q[0] * q[1 + j]
            for k in range(j + 1):
                H[j][k] += w_q * p[1 + j] * p[1 + k] + w_int * q[1 + j] * q[1 + k]
    H[hc][hc] = 2.0 * weights.rho_slack * (P * P)
    g[hc] = weights.rho_slack * (P * P)
    return H, g


def _add_move_cost(H: list[list[ca.SX]], g: list[ca.SX], w_last: ca.SX, weights: QpWeights,
                   horizons: Horizons, limits: Limits) -> None:
    """Add ``R sum w_j^2 + R_dw sum (w_j - w_{j-1})^2`` (``w_{-1}`` the last move)."""
    U = limits.u_max_ma
    hc = horizons.hc
    r_w, r_dw = 2.0 * weights.r_w * (U * U), 2.0 * weights.r_dw * (U * U)
    for j in range(hc):
        H[j][j] += r_w + r_dw * (2.0 if j + 1 < hc else 1.0)
        if j > 0:
            H[j][j - 1] -= r_dw
    g[0] -= r_dw * w_last


def _row_bounds(r_n: ca.SX, w_last: ca.SX, w_max: ca.SX, free: ca.SX, weights: QpWeights,
                horizons: Horizons, u_max_ma: float) -> tuple[ca.SX, ca.SX]:
    """``l`` and ``u`` of the rows, full scale; ``free`` is the free response at the rows."""
    ceiling = ca.fmin(r_n * (1.0 + weights.overshoot_frac), 1.0)
    dw = weights.dw_max_ma / u_max_ma
    n_later, n_out = horizons.hc - 1, free.shape[0]
    # a recalibrated dead zone can put the last move above the new range by more than a
    # slew step: the range wins, so that the box is never empty
    first_hi = ca.fmin(w_last + dw, w_max)
    first_lo = ca.fmin(ca.fmax(w_last - dw, 0.0), first_hi)
    lower = ca.vertcat(first_lo, ca.DM.zeros(n_later), -dw * ca.DM.ones(n_later),
                       -UNBOUNDED * ca.DM.ones(n_out), 0.0)
    upper = ca.vertcat(first_hi, w_max * ca.DM.ones(n_later), dw * ca.DM.ones(n_later),
                       ceiling - free, UNBOUNDED)
    return lower, upper
