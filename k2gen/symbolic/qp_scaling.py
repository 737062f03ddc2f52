"""The form every condensed QP of k2gen takes: scaled variables and rows, sparse ``A``.

The condensed QP of :mod:`k2gen.symbolic.qp` (k2_cmpc's, and each controller's of
k2_mmpc) takes it.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

#: an output row has no lower bound: this stands for minus infinity in the projection
UNBOUNDED = 1e20


@dataclass(frozen=True)
class Qp:
    """QP data as SX: ``H`` (n x n), ``g`` (n), ``A`` (m x n), ``l``, ``u`` (m).

    The variables are scaled, ``z = col_scale * z_scaled``, so that ``H`` has a unit
    diagonal; solvers work on the scaled problem.
    """

    H: ca.SX
    g: ca.SX
    A: ca.SX
    lower: ca.SX
    upper: ca.SX
    col_scale: ca.SX


def sparse_rows(rows: list[dict[int, ca.SX | float]], n: int) -> ca.SX:
    """A matrix from its rows (column -> entry), keeping symbolic zeros structural.

    The solver's cost follows the pattern of ``A``: an entry that is zero for every
    calibration (a move that has not reached the valve yet) must not be stored.
    """
    A = ca.SX(len(rows), n)
    for i, row in enumerate(rows):
        for j, entry in row.items():
            if not ca.SX(entry).is_zero():
                A[i, j] = entry
    return A


def scaled_qp(H: ca.SX, g: ca.SX, A: ca.SX, lower: ca.SX, upper: ca.SX, hc: int) -> Qp:
    """Scale the cost and the variables so that every number is of order one.

    The cost is divided by the moves' mean Hessian diagonal (which leaves the solution
    alone); then Jacobi scaling gives every variable a unit diagonal, which mostly rescales
    the slack, whose weight is many decades above the moves'. Unscaled, a float32
    factorisation would lose the moves entirely. The rows keep their scale: the dual
    active-set solver does not depend on it (a multiplier takes it up), and in these units
    every entry of ``A`` is of order one already.
    """
    n = H.shape[0]
    cost_scale = hc / sum(H[i, i] for i in range(hc))
    H, g = H * cost_scale, g * cost_scale
    col = ca.vertcat(*[1.0 / ca.sqrt(H[i, i]) for i in range(n)])
    Dc = ca.diag(col)
    return Qp(ca.mtimes(Dc, ca.mtimes(H, Dc)), col * g, ca.mtimes(A, Dc), lower, upper, col)


def inequality_form(A: ca.SX, lower: ca.SX, upper: ca.SX,
                    upper_rows: list[int], lower_rows: list[int]) -> tuple[ca.SX, ca.SX]:
    """``G x <= h`` from ``l <= A x <= u``, keeping only the finite sides named."""
    G = ca.vertcat(*[A[i, :] for i in upper_rows], *[-A[i, :] for i in lower_rows])
    h = ca.vertcat(*[upper[i] for i in upper_rows], *[-lower[i] for i in lower_rows])
    return G, h
