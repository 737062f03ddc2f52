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
