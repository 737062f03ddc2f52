"""The discrete algebraic Riccati equation of a small system, in a fixed number of steps.

The Riccati difference equation of ``x+ = A x + B u`` with cost ``x'Qx + u'Ru``,

    S <- F(S) = Q + A' S (I + G S)^-1 A,    G = B R^-1 B',

converges to the stabilizing solution of the DARE (5.5) (the thesis prints its minus sign
as a plus) from any ``S >= 0``, but only as fast as the closed loop settles: at 1 ms
sampling a pressure loop's poles sit near 1, and plain iterations would need hundreds per
sample. The doubling algorithm composes the map with itself instead: ``(A_k, G_k, H_k)``
with ``F^(2^k)(X) = H_k + A_k' X (I + G_k X)^-1 A_k``, so ``k`` doublings are ``2^k``
Riccati iterations and the error shrinks like ``rho^(2^(k+1))`` (``rho`` the closed-loop
spectral radius). Applying the composed map to the previous sample's solution is the warm
start. Every step is a handful of 2x2 products: no data-dependent loop, no branch.
"""

from __future__ import annotations

import casadi as ca


def _inverse_2x2(M: ca.SX) -> ca.SX:
    """``M^-1`` of a 2x2 matrix, by its adjugate (``I + G H`` here: never singular)."""
    det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
    adj = ca.vertcat(ca.horzcat(M[1, 1], -M[0, 1]), ca.horzcat(-M[1, 0], M[0, 0]))
    return adj / det


def _symmetric_from_upper(M: ca.SX) -> ca.SX:
    """The symmetric matrix with ``M``'s upper triangle.

    Used where ``M`` is symmetric in exact arithmetic (``W G``, ``H W``, ``A' P A``): the
    lower entries are then never computed, and rounding cannot make the iterates drift
    apart from symmetric.
    """
    return ca.vertcat(ca.horzcat(M[0, 0], M[0, 1]), ca.horzcat(M[0, 1], M[1, 1]))


def _congruence(A: ca.SX, P: ca.SX) -> ca.SX:
    """``A' P A`` for a symmetric ``P``, upper triangle only."""
    return _symmetric_from_upper(ca.mtimes(A.T, ca.mtimes(P, A)))


def doubling_step(A: ca.SX, G: ca.SX, H: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """One doubling: ``F_{k+1} = F_k o F_k`` for ``F_k(X) = H + A'X(I+GX)^-1 A``.

    With ``W = (I + G H)^-1``: ``A <- A W A``, ``G <- G + A (W G) A'``,
    ``H <- H + A' (H W) A``; ``W G`` and ``H W`` are symmetric (push-through identity).
    """
    W = _inverse_2x2(ca.SX.eye(2) + ca.mtimes(G, H))
    return (ca.mtimes(A, ca.mtimes(W, A)),
            G + _congruence(A.T, _symmetric_from_upper(ca.mtimes(W, G))),
            H + _congruence(A, _symmetric_from_upper(ca.mtimes(H, W))))


def doubling(A: ca.SX, G: ca.SX, H: ca.SX, n_doublings: int) -> tuple[ca.SX, ca.SX, ca.SX]:
    """``(A_k, G_k, H_k)`` after ``n_doublings`` doublings of ``X -> H + A'X(I+GX)^-1 A``."""
    for _ in range(n_doublings):
        A, G, H = doubling_step(A, G, H)
    return A, G, H


def riccati_map(A: ca.SX, G: ca.SX, H: ca.SX, X: ca.SX) -> ca.SX:
    """``H + A' X (I + G X)^-1 A``: one (composed) Riccati step applied to ``X``."""
    XW = _symmetric_from_upper(ca.mtimes(X, _inverse_2x2(ca.SX.eye(2) + ca.mtimes(G, X))))
    return H + _congruence(A, XW)


def pack(A: ca.SX, G: ca.SX, H: ca.SX) -> ca.SX:
    """``(A, G, H)`` as 10 numbers: A column-major, then the upper triangles of G and H."""
    return ca.vertcat(ca.vec(A), G[0, 0], G[0, 1], G[1, 1], H[0, 0], H[0, 1], H[1, 1])


def unpack(v: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """The inverse of :func:`pack`."""
    def sym(a: ca.SX, b: ca.SX, c: ca.SX) -> ca.SX:
        return ca.vertcat(ca.horzcat(a, b), ca.horzcat(b, c))
    return ca.reshape(v[:4], 2, 2), sym(v[4], v[5], v[6]), sym(v[7], v[8], v[9])


def riccati_solution(A: ca.SX, B: ca.SX, Q: ca.SX, R: ca.SX, S_warm: ca.SX,
                     n_doublings: int) -> ca.SX:
    """``2^n_doublings`` Riccati iterations from ``S_warm`` (scalar input ``R``).

    Examples
    --------
    >>> import casadi as ca, numpy as np
    >>> A, B = ca.DM([[0.99, 0.0], [-1e-3, 1.0]]), ca.DM([0.01, 0.0])
    >>> S = riccati_solution(ca.SX(A), ca.SX(B), ca.SX(ca.diag([1.0, 10.0])), ca.SX(1.0),
    ...                      ca.SX.zeros(2, 2), 16)
    >>> import scipy.linalg as sl
    >>> ref = sl.solve_discrete_are(np.array(A), np.array(B), np.diag([1.0, 10.0]), 1.0)
    >>> bool(np.allclose(np.array(ca.evalf(S)), ref, rtol=1e-9))
    True

    """
    G = ca.mtimes(B, B.T) / R
    A_k, G_k, H_k = doubling(A, G, Q, n_doublings)
    return riccati_map(A_k, G_k, H_k, S_warm)


def lqr_gain(A: ca.SX, B: ca.SX, R: ca.SX, S: ca.SX) -> ca.SX:
    """``K = (B'SB + R)^-1 B'SA`` (5.6) for a scalar input: a row."""
    return ca.mtimes(B.T, ca.mtimes(S, A)) / (ca.mtimes(B.T, ca.mtimes(S, B)) + R)
