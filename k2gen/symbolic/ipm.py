"""A QP solver with a fixed number of primal-dual interior-point iterations (Mehrotra).

For ``min 1/2 x'Hx + g'x  s.t.  G x <= h`` (slacks ``s = h - G x >= 0``, multipliers
``lam >= 0``), each iteration solves the reduced Newton system
``(H + G' diag(lam/s) G) dx = ...`` with a dense Cholesky factor (the problem has a handful of
variables), once for the affine predictor and once for the centred corrector, and takes the
largest step that keeps ``s, lam`` positive (fraction to the boundary 0.99). There is no
convergence test and no branch: every sample costs the same. Two safeguards keep a fixed
iteration count harmless once converged: the centring target never falls below ``mu_floor``
and ``s, lam`` never below ``positive_floor``, so no ratio overflows, in float32 either.

The primal iterate is warm-started from the previous sample's solution. Slacks and
multipliers start on the central path of that point for a moderate ``mu``: ``s = max(h - Gx,
START_SLACK_FLOOR)``, ``lam = START_MU / s``. Rows the warm point has active then start with
a large multiplier and rows it leaves slack with a small one, which saves about three
iterations against ``s = max(h - Gx, 1), lam = 1`` on QPs recorded in closed loop; the floor
keeps the start far enough from the boundary that a row which becomes active (a new
reference) is still reached. Warm-starting ``s`` and ``lam`` from the previous solution
instead is worse: they sit on the boundary, where an interior-point method stalls.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

STEP_TO_BOUNDARY = 0.99
PIVOT_FLOOR = 1e-7
#: the start's centring parameter and slack floor (scaled units; the rows have unit norm).
#: A centring of 0.1 gives a row active at the warm point a multiplier of 1, far below what
#: k2_cmpc's pressure ceiling at Hp takes in a rise: there even 14 iterations missed DAQP's
#: first move by 40 mA, and with 10 the float32 twin parted from float64 by hundreds of mA
#: on a ramp once the valve bank picked another hypothesis on such a difference. This start,
#: ten times higher, needs 12 iterations
START_MU = 1.0
START_SLACK_FLOOR = 0.1


def cholesky(K: ca.SX) -> ca.SX:
    """Lower-triangular ``L`` with ``L L' = K`` (K symmetric positive definite, small)."""
    n = K.shape[0]
    L = ca.SX.zeros(n, n)
    for j in range(n):
        diag = K[j, j] - sum((L[j, k] * L[j, k] for k in range(j)), ca.SX(0))
        # rounding can drive a pivot of an ill-conditioned K (near convergence, in float32)
        # to zero or below: a floor keeps the factor finite
        L[j, j] = ca.sqrt(ca.fmax(diag, PIVOT_FLOOR * K[j, j]))
        for i in range(j + 1, n):
            L[i, j] = (K[i, j] - sum((L[i, k] * L[j, k] for k in range(j)), ca.SX(0))) / L[j, j]
    return L


def solve_cholesky(L: ca.SX, b: ca.SX) -> ca.SX:
    """``x`` with ``L L' x = b``: forward then backward substitution."""
    n = L.shape[0]
    y: list[ca.SX] = []
    for i in range(n):
        y.append((b[i] - sum((L[i, k] * y[k] for k in range(i)), ca.SX(0))) / L[i, i])
    x: list[ca.SX | None] = [None] * n
    for i in reversed(range(n)):
        x[i] = (y[i] - sum((L[k, i] * x[k] for k in range(i + 1, n)), ca.SX(0))) / L[i, i]
    return ca.vertcat(*x)


@dataclass(frozen=True)
class IpmSettings:
    """Numerical safeguards (constants of the generated code)."""

    mu_floor: float
    positive_floor: float


def _max_step(v: ca.SX, inv_v: ca.SX, dv: ca.SX) -> ca.SX:
    """Largest ``a <= 1`` with ``v + a dv >= 0`` for ``v > 0``: ``1 / max(1, max(-dv / v))``.

    No branch and no division by a step component: ``v`` is kept positive by the floor.
    """
    worst = ca.SX(1.0)
    for i in range(v.shape[0]):
        worst = ca.fmax(worst, -dv[i] * inv_v[i])
    return 1.0 / worst


def ipm_start(G: ca.SX, h: ca.SX, x_warm: ca.SX) -> ca.SX:
    """Initial iterate (x, s, lam): the warm primal point, ``s, lam`` on its central path.

    :data:`START_MU` is the centring parameter of that path.
    """
    s0 = ca.fmax(h - ca.mtimes(G, x_warm), START_SLACK_FLOOR)
    return ca.vertcat(x_warm, s0, START_MU / s0)


def ipm_iteration(H: ca.SX, g: ca.SX, G: ca.SX, h: ca.SX, it: ca.SX,
                  settings: IpmSettings) -> ca.SX:
    """One Mehrotra predictor-corrector iteration on the packed iterate (x, s, lam)."""
    n, m = H.shape[0], G.shape[0]
    x, s, lam = it[:n], it[n:n + m], it[n + m:]
    r_d = ca.mtimes(H, x) + g + ca.mtimes(G.T, lam)
    r_p = ca.mtimes(G, x) + s - h
    mu = ca.dot(s, lam) / m
    inv_s, inv_lam = 1.0 / s, 1.0 / lam
    d = lam * inv_s
    L = cholesky(H + ca.mtimes(G.T, ca.mtimes(ca.diag(d), G)))

    def direction(r_c: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
        # (H + G'DG) dx = -r_d - G'(D r_p - r_c / s); then G dx + ds = -r_p and
        # lam ds + s dlam = -r_c give ds and dlam
        rc_over_s = r_c * inv_s
        dx = solve_cholesky(L, -r_d - ca.mtimes(G.T, d * r_p - rc_over_s))
        t = ca.mtimes(G, dx) + r_p
        return dx, -t, d * t - rc_over_s

    dx_a, ds_a, dlam_a = direction(s * lam)
    a_aff = ca.fmin(_max_step(s, inv_s, ds_a), _max_step(lam, inv_lam, dlam_a))
    mu_aff = ca.dot(s + a_aff * ds_a, lam + a_aff * dlam_a) / m
    sigma = (mu_aff / mu) ** 3
    target = ca.fmax(sigma * mu, settings.mu_floor)
    dx, ds, dlam = direction(s * lam + ds_a * dlam_a - target)
    a = STEP_TO_BOUNDARY * ca.fmin(_max_step(s, inv_s, ds), _max_step(lam, inv_lam, dlam))
    floor = settings.positive_floor
    return ca.vertcat(x + a * dx, ca.fmax(s + a * ds, floor), ca.fmax(lam + a * dlam, floor))


def inequality_form(A: ca.SX, lower: ca.SX, upper: ca.SX,
                    upper_rows: list[int], lower_rows: list[int]) -> tuple[ca.SX, ca.SX]:
    """``G x <= h`` from ``l <= A x <= u``, keeping only the finite sides named."""
    G = ca.vertcat(*[A[i, :] for i in upper_rows], *[-A[i, :] for i in lower_rows])
    h = ca.vertcat(*[upper[i] for i in upper_rows], *[-lower[i] for i in lower_rows])
    return G, h


def iteration_function(name: str, G: ca.SX, n_qp: int, n: int,
                       settings: IpmSettings) -> ca.Function:
    """One iteration as a CasADi function of the packed QP and the iterate.

    The packed QP is ``H`` (n x n, column-major), ``g``, the stored entries of ``G`` (its
    pattern is fixed at generation) and ``h``; the iterate is ``(x, s, lam)``.
    """
    m = G.shape[0]
    qp_in = ca.SX.sym("qp", n_qp)
    it_in = ca.SX.sym("it", n + 2 * m)
    H_in = ca.reshape(qp_in[:n * n], n, n)
    g_in = qp_in[n * n:n * n + n]
    nnz = G.nnz()
    G_in = ca.SX(G.sparsity(), qp_in[n * n + n:n * n + n + nnz])
    h_in = qp_in[n * n + n + nnz:]
    return ca.Function(name, [qp_in, it_in],
                       [ca.densify(ipm_iteration(H_in, g_in, G_in, h_in, it_in, settings))],
                       ["qp", "it"], ["it_next"])


def pack_qp(H: ca.SX, g: ca.SX, G: ca.SX, h: ca.SX) -> ca.SX:
    """The packed QP that :func:`iteration_function` reads."""
    return ca.vertcat(ca.reshape(H, -1, 1), g, ca.vertcat(*G.nonzeros()), h)
