"""The multi-MPC's QP with blocked moves (MPC Toolbox form (3.6), SPEC.md section 5.2).

One controller predicts with a fixed first-order model ``x(k+1) = a x(k) + b w(k)`` and an
output disturbance ``d``: ``y = x + d``. Its moves are increments ``dw`` of the virtual
input over the prediction horizon Hp, blocked: the *increment* is held over each block
(``starts[0] = 0``), so the input ramps, and the QP has one variable per block plus one
slack that softens the upper pressure bound. Blocking the increments rather than the input
keeps what the thesis's problem can do: a per-sample bound ``dw >= dw_min`` still allows a
descent of ``L * dw_min`` over a block of ``L`` samples, where a held input would allow one
step of ``dw_min`` per block. (Held-input blocks rise 20-25 % faster than the full problem
on the Table 1 steps; ramps stay within 10 %, docs/mmpc.md.)

Because the model is fixed, everything the horizon contributes is a constant of generation
(:class:`Prediction`); a sample only combines those constants with its state, weights and
bounds. The input bounds are imposed at the block ends, which is exact (a ramp has its
extremes there); the pressure bound too, which is exact for the held tail and close within a
block, where a ramp's first-order response can peak once between the ends.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from k2gen.symbolic.qp_scaling import UNBOUNDED, Qp, scaled_qp, sparse_rows

#: the first block's length and the last block's start over the first's (Blocks.spread)
FIRST_START = 2
LAST_START = 20.0


@dataclass(frozen=True)
class Blocks:
    """Prediction horizon and the samples where a blocked move may change the input."""

    hp: int
    starts: tuple[int, ...]

    @classmethod
    def spread(cls, hp: int, n_blocks: int) -> Blocks:
        """A first block of 2 samples, then starts in geometric steps up to sample 40.

        The last block holds its increment to the end of the horizon; a horizon too short
        for a start moves it to the latest sample that leaves one for each later block. The
        layout was chosen on the Table 1 steps against the unblocked bank (docs/mmpc.md).

        Examples
        --------
        >>> Blocks.spread(150, 4).starts, Blocks.spread(20, 4).starts, Blocks.spread(150, 2).starts
        ((0, 2, 9, 40), (0, 2, 9, 19), (0, 2))

        """
        starts = [0]
        for j in range(1, n_blocks):
            ratio = LAST_START ** ((j - 1) / (n_blocks - 2)) if n_blocks > 2 else 1.0
            starts.append(min(max(int(round(FIRST_START * ratio)), starts[-1] + 1),
                              hp - n_blocks + j))
        return cls(hp, tuple(starts))

    @property
    def n(self) -> int:
        """Blocked moves."""
        return len(self.starts)

    @property
    def ends(self) -> tuple[int, ...]:
        """One past the last sample of each block."""
        return (*self.starts[1:], self.hp)

    @property
    def lengths(self) -> tuple[int, ...]:
        """Samples in each block."""
        return tuple(e - s for s, e in zip(self.starts, self.ends, strict=True))

    @property
    def output_samples(self) -> tuple[int, ...]:
        """Prediction steps (1-based) where the bounds are imposed: the block ends."""
        return self.ends


@dataclass(frozen=True)
class Prediction:
    """What a horizon of one fixed model contributes, in full-scale units (numbers).

    ``phi`` (Hp x n): effect of each blocked move (per U_max) on ``y / P_max``;
    ``free_x``, ``free_w``: effect of the present ``x / P_max`` and of the last input
    (per U_max) on ``y / P_max``. ``M = phi' phi`` and the ``c_*`` vectors are their sums
    over the horizon; ``rows`` and ``row_x``, ``row_w`` their values at the bounded samples;
    ``w_rows`` the input at each block end per increment; ``ends`` and ``lengths`` the
    blocks'.
    """

    M: np.ndarray
    c_one: np.ndarray
    c_x: np.ndarray
    c_w: np.ndarray
    rows: np.ndarray
    row_x: np.ndarray
    row_w: np.ndarray
    w_rows: np.ndarray
    ends: np.ndarray
    lengths: np.ndarray


def prediction(pole: float, gain_bar_per_ma: float, blocks: Blocks, u_max_ma: float,
               p_max_bar: float) -> Prediction:
    """The constants of one model over ``blocks``."""
    hp = blocks.hp
    b_n = gain_bar_per_ma * u_max_ma / p_max_bar
    free_x = np.array([pole ** (i + 1) for i in range(hp)])
    # free_w[i]: y at step i+1 from a unit input held since k
    free_w = np.cumsum([pole ** i for i in range(hp)]) * b_n
    # tri[j, m]: increments of block m that the input of step j has received
    tri = np.array([[float(np.clip(j - st + 1, 0, ln)) for st, ln in
                     zip(blocks.starts, blocks.lengths, strict=True)] for j in range(hp)])
    gamma = np.array([[b_n * pole ** (i - j) if j <= i else 0.0 for j in range(hp)]
                      for i in range(hp)])
    phi = gamma @ tri
    rows = [s - 1 for s in blocks.output_samples]
    return Prediction(M=phi.T @ phi, c_one=phi.sum(axis=0), c_x=phi.T @ free_x,
                      c_w=phi.T @ free_w, rows=phi[rows], row_x=free_x[rows],
                      row_w=free_w[rows], w_rows=tri[[e - 1 for e in blocks.ends]],
                      ends=np.array(blocks.ends, dtype=float),
                      lengths=np.array(blocks.lengths, dtype=float))


def selected(weights: list[ca.SX], predictions: list[Prediction]) -> dict[str, ca.SX]:
    """``sum_k weights[k] * prediction_k`` for each constant: a one-hot picks one model."""
    out = {}
    for name in Prediction.__dataclass_fields__:
        values = [getattr(p, name) for p in predictions]
        out[name] = sum((w * ca.DM(v) for w, v in zip(weights, values, strict=True)),
                        ca.SX.zeros(*ca.DM(values[0]).shape))
    return out


@dataclass(frozen=True)
class BlockedInputs:
    """The sample's data of the active controller (physical units)."""

    x_bar: ca.SX
    d_bar: ca.SX
    w_prev_ma: ca.SX
    r_bar: ca.SX
    q_p: ca.SX
    r_dw: ca.SX
    w_max_ma: ca.SX
    dw_min_ma: ca.SX
    rho_slack: ca.SX


def blocked_qp(pred: dict[str, ca.SX], data: BlockedInputs, blocks: Blocks, u_max_ma: float,
               p_max_bar: float) -> Qp:
    """The scaled QP in ``z = (dw_1 .. dw_n) / U_max`` and the slack ``s / P_max``.

    ``blocks`` gives the layout (how many moves and bounded samples); the block starts and
    every number come from ``pred``, which may be a one-hot pick of several horizons.

    Cost ``Q_p sum (r - y)^2 + R sum dw^2 + rho (s^2 + s)`` (a block's increment counts once
    a sample); rows: the input range at each block end (its upper side no lower than the
    fastest descent ``dw_min`` allows, so that a controller taking over above its own
    ``w_max`` is never infeasible), ``dw >= dw_min`` per block, the pressure bound at the
    block ends, ``s >= 0``.
    """
    U, P, n = u_max_ma, p_max_bar, blocks.n
    x_n, d_n, w_n, r_n = data.x_bar / P, data.d_bar / P, data.w_prev_ma / U, data.r_bar / P
    w_q, w_r = 2.0 * data.q_p * (P * P), 2.0 * data.r_dw * (U * U)
    H = ca.SX.zeros(n + 1, n + 1)
    H[:n, :n] = w_q * pred["M"] + w_r * ca.diag(pred["lengths"])
    H[n, n] = 2.0 * data.rho_slack * (P * P)
    g = ca.vertcat(-w_q * (pred["c_one"] * (r_n - d_n) - pred["c_x"] * x_n - pred["c_w"] * w_n),
                   data.rho_slack * (P * P))
    cumulative = [{j: pred["w_rows"][b, j] for j in range(b + 1)} for b in range(n)]
    unit = [{b: 1.0} for b in range(n)]
    n_out = len(blocks.output_samples)
    outputs = [{**{j: pred["rows"][i, j] for j in range(n)}, n: -1.0} for i in range(n_out)]
    A = sparse_rows([*cumulative, *unit, *outputs, {n: 1.0}], n + 1)
    w_hi = [ca.fmax(data.w_max_ma, data.w_prev_ma + pred["ends"][b] * data.dw_min_ma) / U - w_n
            for b in range(n)]
    y_free = pred["row_x"] * x_n + pred["row_w"] * w_n + d_n
    lower = ca.vertcat(-w_n * ca.DM.ones(n), data.dw_min_ma / U * ca.DM.ones(n),
                       -UNBOUNDED * ca.DM.ones(n_out), 0.0)
    upper = ca.vertcat(*w_hi, UNBOUNDED * ca.DM.ones(n), 1.0 - y_free, UNBOUNDED)
    return scaled_qp(H, g, A, lower, upper, n)


def inequality_rows(blocks: Blocks) -> tuple[list[int], list[int]]:
    """Rows of :func:`blocked_qp`'s ``l <= Az <= u`` with a finite upper, and lower, side."""
    n, n_out = blocks.n, len(blocks.output_samples)
    upper = [*range(n), *range(2 * n, 2 * n + n_out)]
    lower = [*range(2 * n), 2 * n + n_out]
    return upper, lower
