"""The condensed QP of the constrained horizon MPC (thesis 2.20-2.25, 2.32, 2.35, SPEC 5.1).

Decision ``z = (w_0 .. w_{Hc-1}, s)``: the virtual input over the control horizon (the tail
up to ``Hp`` holds ``w_{Hc-1}``, rule 2 after (2.26)) and one slack ``s >= 0`` that softens
every output constraint, so the problem is always feasible. Everything is in full-scale
units (``w / U_max``, ``p / P_max``) so that the solver sees a well-scaled problem. The QP is
written in OSQP's form ``min 1/2 z'Hz + g'z  s.t.  l <= A z <= u`` with the rows

- ``Hc`` input bounds ``0 <= w_j <= w_max``;
- ``Hc`` slew bounds ``dw_min <= w_j - w_{j-1} <= dw_max`` (``w_{-1}`` the last move);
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

from k2gen.model import Limits

#: an output row has no lower bound: this stands for minus infinity in the projection
UNBOUNDED = 1e20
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
    def m(self) -> int:
        """Constraint rows."""
        return 2 * self.hc + len(self.output_samples) + 1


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
    """Transport delay and current lag between a move and the valve, as the QP predicts.

    ``delay_weights`` is one-hot over the delays 0..D (a calibrated delay picks one, no
    branch), ``past_moves_ma`` holds ``w(k-1) .. w(k-D)`` and ``acting_ma`` the lagged input
    that acted over the last sample.
    """

    lag_pole: ca.SX
    delay_weights: list[ca.SX]
    past_moves_ma: list[ca.SX]
    acting_ma: ca.SX

    def delayed_move(self, i: int, future: ca.SX, u_max_ma: float) -> ca.SX:
        """``w(k + i - d)`` in full-scale units: a past move or one of the decisions."""
        out = 0
        for d, weight in enumerate(self.delay_weights):
            t = i - d
            source = future[min(t, future.shape[0] - 1)] if t >= 0 else \
                self.past_moves_ma[-t - 1] / u_max_ma
            out += weight * source
        return out


@dataclass(frozen=True)
class Qp:
    """QP data as SX: ``H`` (n x n), ``g`` (n), ``A`` (m x n), ``l``, ``u`` (m).

    The variables are scaled, ``z = col_scale * z_scaled``, so that ``H`` has a unit
    diagonal; ``A`` rows are scaled to a unit largest entry. Solvers work on the scaled
    problem; :meth:`unscale` gives the decision back.
    """

    H: ca.SX
    g: ca.SX
    A: ca.SX
    lower: ca.SX
    upper: ca.SX
    col_scale: ca.SX

    def unscale(self, z_scaled: ca.SX) -> ca.SX:
        """The decision in full-scale units."""
        return self.col_scale * z_scaled

    def scale(self, z: ca.SX) -> ca.SX:
        """The inverse of :meth:`unscale` (for a warm start)."""
        return z / self.col_scale


def condensed_qp(pole: ca.SX, gain_bar_per_ma: ca.SX, p_bar: ca.SX, w_prev_ma: ca.SX,
                 q_bar_s: ca.SX, r_bar: ca.SX, w_max_ma: ca.SX, weights: QpWeights,
                 horizons: Horizons, limits: Limits, actuator: Actuator | None = None) -> Qp:
    """Build the QP of one sample from the estimated model and the present state.

    With an ``actuator``, the pressure is driven by the delayed, lagged move:
    ``v(k+i) = a_l v(k+i-1) + (1 - a_l) w(k+i-d)``, ``p(k+i+1) = pole p(k+i) + gain v(k+i)``.
    """
    P, U, ts = limits.p_max_bar, limits.u_max_ma, limits.ts_s
    hp, hc = horizons.hp, horizons.hc
    z = ca.SX.sym("z", horizons.n)
    w, s = z[:hc], z[hc]
    gain_n = gain_bar_per_ma * (U / P)
    r_n, q_n = r_bar / P, q_bar_s / P
    p_i, q_i = p_bar / P, q_n
    v_i = actuator.acting_ma / U if actuator is not None else None
    cost = 0
    outputs = []
    for i in range(hp):
        if actuator is None:
            p_i = pole * p_i + gain_n * w[min(i, hc - 1)]
        else:
            lag = actuator.lag_pole
            v_i = lag * v_i + (1.0 - lag) * actuator.delayed_move(i, w, U)
            p_i = pole * p_i + gain_n * v_i
        q_i = q_i + ts * (r_n - p_i)
        if i + 1 in horizons.output_samples:
            outputs.append(p_i - s)
        cost += weights.q_p * (P * P) * (r_n - p_i) ** 2 + weights.q_int * (P * P) * q_i ** 2
    w_before = ca.vertcat(w_prev_ma / U, w[:-1])
    for j in range(hc):
        cost += (weights.r_w * (U * U)) * w[j] ** 2
        cost += (weights.r_dw * (U * U)) * (w[j] - w_before[j]) ** 2
    cost += weights.rho_slack * (P * P) * (s * s + s)
    rows = ca.vertcat(w, w - w_before, *outputs, s)
    grad = ca.gradient(cost, z)
    zero = ca.DM.zeros(horizons.n)
    H = ca.substitute(ca.jacobian(grad, z), z, zero)
    g = ca.substitute(grad, z, zero)
    A = ca.jacobian(rows, z)
    offset = ca.substitute(rows, z, zero)
    ceiling = ca.fmin(r_n * (1.0 + weights.overshoot_frac), 1.0)
    dw = weights.dw_max_ma / U
    n_out = len(outputs)
    lower = ca.vertcat(ca.DM.zeros(hc), -dw * ca.DM.ones(hc), -UNBOUNDED * ca.DM.ones(n_out),
                       0.0)
    upper = ca.vertcat((w_max_ma / U) * ca.DM.ones(hc), dw * ca.DM.ones(hc),
                       ceiling * ca.DM.ones(n_out), UNBOUNDED)
    return _scaled(H, g, A, lower - offset, upper - offset, hc)


def _scaled(H: ca.SX, g: ca.SX, A: ca.SX, lower: ca.SX, upper: ca.SX, hc: int) -> Qp:
    """Scale the cost, the variables and the rows so that every number is of order one.

    The cost is divided by the moves' mean Hessian diagonal (which leaves the solution
    alone); then Jacobi scaling gives every variable a unit diagonal, which mostly rescales
    the slack, whose weight is many decades above the moves'; then every row of ``A`` gets
    a unit norm. Unscaled, a float32 factorisation would lose the moves entirely.
    """
    n = H.shape[0]
    cost_scale = hc / sum(H[i, i] for i in range(hc))
    H, g = H * cost_scale, g * cost_scale
    col = ca.vertcat(*[1.0 / ca.sqrt(H[i, i]) for i in range(n)])
    Dc = ca.diag(col)
    Hs = ca.mtimes(Dc, ca.mtimes(H, Dc))
    As = ca.mtimes(A, Dc)
    row_lo, row_hi, rows = [], [], []
    for i in range(As.shape[0]):
        entries = [As[i, j] for j in range(n) if not As[i, j].is_zero()]
        norm = entries[0] if len(entries) == 1 else ca.sqrt(sum(e * e for e in entries))
        inv = 1.0 / ca.fabs(norm)
        rows.append(As[i, :] * inv)
        row_lo.append(ca.if_else(lower[i] <= -UNBOUNDED, lower[i], lower[i] * inv))
        row_hi.append(ca.if_else(upper[i] >= UNBOUNDED, upper[i], upper[i] * inv))
    return Qp(Hs, col * g, ca.vertcat(*rows), ca.vertcat(*row_lo), ca.vertcat(*row_hi), col)
