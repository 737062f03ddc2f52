"""An exact QP solver with a fixed operation count: Goldfarb and Idnani's dual active set.

For ``min 1/2 x'Hx + g'x  s.t.  G x <= h`` with a handful of variables (k2_cmpc's QP: the
first two moves and one slack). The dual method starts from the minimizer of the cost with
the slack's bound ``s >= 0`` as the only active row (the slack is decoupled in ``H`` and its
linear weight is positive, so that point is dual feasible) and adds, each step, the row the
iterate violates most; where the new row's normal is already spanned by the active ones, or
a multiplier would turn negative first, it drops an active row (a partial step) and goes on
with the same row. Every iterate is the exact minimizer on its active set, so once no row
is violated by more than the tolerance the QP is solved, to rounding.

Written without a branch, every step costs the same: its choices are products with 0/1
flags, exact on the finite values of the solver's own state. The active set lives in as
many slots as there are variables (a vertex has no more active rows); a row already
active is satisfied to rounding, far below the tolerance, so it is never picked again; and
a step taken after convergence changes nothing. The state of one step (:class:`Layout`) is
the primal point, the slots and the row to add next: each step finds the most violated row
of the point it leaves, so the state itself says whether the QP is solved (its ``work``
entry, 0 once solved), which lets the C end the steps early (:func:`work_index`) and tells
finish whether the last iterate is the solution. ``docs/cmpc.md`` has the number of steps
a recorded QP takes and the bound used.

Each step moves the point by a step length times a direction, so its rounding adds up. In
float64 that stays below 4e-7 mA of the first move; in float32, on ill-conditioned weights,
the point drifts off its active rows by up to 100 mA while the active set is the solution's.
With :attr:`DasSettings.polish` the state also holds each slot's bound, and finish puts the
point back onto its active rows (:func:`polished`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from k2gen.symbolic.logic import both, negate, select

#: an unreachable step length and violation (finite in float32 too)
BIG = 1e30
PIVOT_FLOOR = 1e-7
#: the row to add next, after its normal: its bound, its multiplier so far, pending (a
#: partial step left it), the largest violation of the point, whether a step has work
P_REST = ("bound", "mult", "pending", "worst", "work")


@dataclass(frozen=True)
class DasSettings:
    """Thresholds of the generated code, in the scaled units of the QP.

    ``tol``: a row violated by less counts as satisfied; ``eps``: a smaller curvature of the
    step or dual direction counts as zero; ``polish``: the state also holds the active rows'
    bounds, so that finish can put the point back onto them (:func:`polished`) instead of
    taking the point the steps reached.
    """

    tol: float
    eps: float
    polish: bool = False


@dataclass(frozen=True)
class Layout:
    """Where each part of the solver's state sits (``n`` variables).

    The primal point, per slot the row's normal ``n_k``, ``H^-1 n_k``, its multiplier and
    whether it is active (an empty slot's normal is zero), and the row to add next (its
    normal, then :data:`P_REST`); with ``bounds``, then each slot's bound (0 when empty).
    """

    n: int
    bounds: bool = False

    @property
    def slots(self) -> int:
        """Active-set slots: at most ``n`` rows are active at a vertex."""
        return self.n

    @property
    def parts(self) -> tuple[tuple[str, int], ...]:
        """Name and size of each part, in order."""
        n, k = self.n, self.slots
        parts = (("x", n), ("normals", k * n), ("h_normals", k * n), ("u", k),
                 ("active", k), ("p_normal", n), ("p_rest", len(P_REST)))
        # last, so that every other entry sits where it does without them
        return (*parts, ("bounds", k)) if self.bounds else parts

    @property
    def size(self) -> int:
        """Entries of the state."""
        return sum(size for _, size in self.parts)

    def progress(self) -> list[int]:
        """Entries that only a step with work changes: all, none changes without work."""
        return list(range(self.size))

    def index(self, part: str, entry: int = 0) -> int:
        """Position of entry ``entry`` of ``part`` in the state."""
        pos = 0
        for name, size in self.parts:
            if name == part:
                return pos + entry
            pos += size
        raise KeyError(part)

    @property
    def work_index(self) -> int:
        """Position of ``work``: 1 while a step would change the state, 0 once solved."""
        return self.index("p_rest", P_REST.index("work"))

    def slot_vectors(self, parts: dict[str, list[ca.SX]], part: str) -> list[list[ca.SX]]:
        """``normals`` or ``h_normals`` of :meth:`split`'s ``parts``, one list per slot."""
        n = self.n
        return [parts[part][k * n:(k + 1) * n] for k in range(self.slots)]

    def split(self, it: ca.SX) -> dict[str, list[ca.SX]]:
        """The state's parts as lists of scalars."""
        xs = ca.vertsplit(it)
        out, pos = {}, 0
        for name, size in self.parts:
            out[name], pos = xs[pos:pos + size], pos + size
        return out


def cholesky(K: ca.SX) -> ca.SX:
    """Lower-triangular ``L`` with ``L L' = K`` (K symmetric positive definite, small)."""
    n = K.shape[0]
    L = ca.SX.zeros(n, n)
    for j in range(n):
        diag = K[j, j] - sum((L[j, k] * L[j, k] for k in range(j)), ca.SX(0))
        # rounding can drive a pivot of an ill-conditioned K to zero or below (float32):
        # a floor keeps the factor finite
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


def inverse(H: ca.SX) -> ca.SX:
    """``H^-1`` of a small symmetric positive definite ``H``, column by column.

    Blocks that are zero in ``H`` stay zero (the decoupled slack's, in k2_cmpc's QP).
    """
    n = H.shape[0]
    L = cholesky(H)
    return ca.horzcat(*[solve_cholesky(L, ca.DM.eye(n)[:, j]) for j in range(n)])


def solve_ldl(M: ca.SX, b: list[ca.SX]) -> list[ca.SX]:
    """``x`` with ``M x = b`` for a small symmetric positive definite ``M``, by ``L D L'``.

    No square root; a pivot is kept above ``PIVOT_FLOOR`` times its diagonal entry, so
    that a nearly dependent active set gives a large but finite direction.
    """
    n = M.shape[0]
    L = [[ca.SX(0)] * n for _ in range(n)]
    d: list[ca.SX] = []
    for j in range(n):
        dj = M[j, j] - sum((L[j][k] * L[j][k] * d[k] for k in range(j)), ca.SX(0))
        d.append(ca.fmax(dj, PIVOT_FLOOR * M[j, j]))
        for i in range(j + 1, n):
            L[i][j] = (M[i, j] - sum((L[i][k] * L[j][k] * d[k] for k in range(j)),
                                     ca.SX(0))) / d[j]
    y: list[ca.SX] = []
    for i in range(n):
        y.append(b[i] - sum((L[i][k] * y[k] for k in range(i)), ca.SX(0)))
    x: list[ca.SX] = [ca.SX(0)] * n
    for i in reversed(range(n)):
        x[i] = y[i] / d[i] - sum((L[k][i] * x[k] for k in range(i + 1, n)), ca.SX(0))
    return x


def pack(H: ca.SX, g: ca.SX, G: ca.SX, h: ca.SX, Hinv: ca.SX) -> ca.SX:
    """The QP as the solver reads it: ``H``, ``g``, the stored entries of ``G``, ``h``, ``H^-1``.

    ``G``'s pattern is fixed at generation; ``H`` and ``g`` are there for a reference solver.
    """
    return ca.vertcat(ca.reshape(H, -1, 1), g, ca.vertcat(*G.nonzeros()), h,
                      ca.reshape(Hinv, -1, 1))


def start(H: ca.SX, Hinv: ca.SX, g: ca.SX, G: ca.SX, h: ca.SX, slack_row: int,
          bounds: bool = False) -> ca.SX:
    """The first state: the cost's minimizer with the slack on its bound.

    The slack is the last variable, decoupled in ``H``, and row ``slack_row`` of ``G`` its
    bound ``G_ss s <= h_s`` (``G_ss < 0``, a multiple of ``-s <= 0`` once scaled); ``Hinv``
    is ``H^-1``. Its multiplier ``-g_s / G_ss`` is positive when the slack's linear weight is.
    ``bounds``: the state of :attr:`DasSettings.polish`.
    """
    n = H.shape[0]
    if not all(H[n - 1, j].is_zero() for j in range(n - 1)):
        raise ValueError("the slack must be decoupled in H")
    if not all(G[slack_row, j].is_zero() for j in range(n - 1)):
        raise ValueError(f"row {slack_row} of G must bound the slack alone")
    k = Layout(n).slots
    g_ss = G[slack_row, n - 1]
    # with the slack decoupled, the moves' block of H^-1 is the inverse of theirs
    x = ca.vertcat(-ca.mtimes(Hinv[:n - 1, :n - 1], g[:n - 1]), h[slack_row] / g_ss)
    normals = [0.0] * (k * n)
    normals[n - 1] = g_ss
    h_normals = [0.0] * (k * n)
    h_normals[n - 1] = Hinv[n - 1, n - 1] * g_ss
    u = [-g[n - 1] / g_ss] + [0.0] * (k - 1)
    active = [1.0] + [0.0] * (k - 1)
    # no row to add yet: the first step only finds it (a search here would make prepare too
    # large for the C compiler to inline into the step, whose stack frame then grows by
    # prepare's); its work entry is 1, so that the C runs that step
    slot_bounds = [h[slack_row]] + [0.0] * (k - 1) if bounds else []
    return ca.vertcat(x, *normals, *h_normals, *u, *active, *([0.0] * n), 0.0, 0.0, 0.0, 0.0,
                      1.0, *slot_bounds)


#: passes of :func:`polished`: in float32 one leaves up to 5 mA of the first move on
#: docs/cmpc.md's random instances, three 0.009 mA; in exact arithmetic one is the result and
#: the others change nothing
PASSES = 3


def polished(it: ca.SX, n: int, passes: int = PASSES) -> ca.SX:
    """The point of the state ``it`` put back onto its active rows.

    ``it`` is a state with bounds (:attr:`DasSettings.polish`). With the active rows
    ``N x = b``, the point ``x`` moves in the metric of ``H`` to the nearest point on them:
    ``x - H^-1 N' l`` with ``(N H^-1 N') l = N x - b``, from the slots' ``H^-1 n_k`` (an
    empty slot has a unit diagonal, a zero normal and bound, so its ``l`` is 0). Each step
    moves the point by a step length times a direction, and in float32 those updates add
    up: on ill-conditioned weights the point left its active rows by up to 100 mA of the
    first move although the active set was the solution's (docs/cmpc.md). At a vertex (as
    many active rows as variables) the result is the vertex. In float32 one pass leaves the
    rounding of ``N x - b`` amplified by the conditioning of ``N H^-1 N'``: the correction
    is repeated (``passes``, :data:`PASSES` in the C), each from the point the last one
    left; 0 passes return the point itself.
    """
    layout = Layout(n, bounds=True)
    k_slots = layout.slots
    s = layout.split(it)
    x = s["x"]
    normals, h_normals = layout.slot_vectors(s, "normals"), layout.slot_vectors(s, "h_normals")
    M = _active_gram(normals, h_normals, s["active"])
    for _ in range(passes):
        rhs = [_dot(normals[k], x) - s["bounds"][k] for k in range(k_slots)]
        x = _less(x, solve_ldl(M, rhs), h_normals)
    return ca.vertcat(*x)


def _less(v: list[ca.SX], coeffs: list[ca.SX], vectors: list[list[ca.SX]]) -> list[ca.SX]:
    """``v - sum_k coeffs_k vectors_k`` (``v`` minus ``H^-1 N'`` times the coefficients)."""
    return [v[i] - sum((c * vec[i] for c, vec in zip(coeffs, vectors, strict=True)), ca.SX(0))
            for i in range(len(v))]


def _active_gram(normals: list[list[ca.SX]], h_normals: list[list[ca.SX]],
                 active: list[ca.SX]) -> ca.SX:
    """``N H^-1 N'`` of the slots, with a unit diagonal where a slot is empty."""
    k_slots = len(normals)
    M = ca.SX(k_slots, k_slots)
    for j in range(k_slots):
        for k in range(j + 1):
            M[j, k] = _dot(normals[j], h_normals[k])
            M[k, j] = M[j, k]
        M[j, j] = M[j, j] + (1.0 - active[j])
    return M


def unsolved(it: ca.SX, n: int) -> ca.SX:
    """1 when the state ``it`` is not yet the QP's solution (a step would change it)."""
    return it[Layout(n).work_index]


def _first(flags: list[ca.SX]) -> list[ca.SX]:
    """One-hot of the first true flag (all false if none)."""
    taken, out = ca.SX(0), []
    for f in flags:
        hit = both(f, negate(taken))
        out.append(hit)
        taken = taken + hit
    return out


def _dot(a, b) -> ca.SX:
    return sum((ai * bi for ai, bi in zip(a, b, strict=True)), ca.SX(0))


def _row_to_add(G: ca.SX, h: ca.SX, x: list[ca.SX]) -> tuple[ca.SX, list[ca.SX], ca.SX]:
    """The largest violation of ``G x <= h``, the row's normal and bound (first of equals).

    One pass over the rows keeps the worst so far with its normal and bound: a selection
    per stored entry of ``G``, no gather by the row's number afterwards.
    """
    n, m = G.shape[1], G.shape[0]
    viol = ca.vertsplit(ca.mtimes(G, ca.vertcat(*x)) - h)
    rows = [[G[i, j] for j in range(n)] for i in range(m)]
    worst, normal, bound = viol[0], rows[0], h[0]
    for i in range(1, m):
        better = viol[i] > worst
        worst = ca.fmax(worst, viol[i])
        normal = [select(better, rows[i][j], normal[j]) for j in range(n)]
        bound = select(better, h[i], bound)
    return worst, normal, bound


def step(Hinv: ca.SX, G: ca.SX, h: ca.SX, it: ca.SX, settings: DasSettings) -> ca.SX:
    """One dual step (a full step adds a row, a partial one drops one) on the state ``it``.

    Once no row is violated by more than ``tol`` and no row is pending, it changes nothing.
    An active row is never picked again: it is satisfied to rounding, far below ``tol``.
    The row to add after it is found at the point it leaves (the pending one after a
    partial step), so that the state after any step says whether it is the solution.
    """
    n = G.shape[1]
    layout = Layout(n, settings.polish)
    k_slots = layout.slots
    s = layout.split(it)
    x, u, active = s["x"], s["u"], s["active"]
    normals, h_normals = layout.slot_vectors(s, "normals"), layout.slot_vectors(s, "h_normals")
    rest = dict(zip(P_REST, s["p_rest"], strict=True))
    npv, hp, up = s["p_normal"], rest["bound"], rest["mult"]
    # work without a pending or violated row is the start's: that step only finds the row
    working = rest["work"] * ca.fmax(rest["pending"], rest["worst"] > settings.tol)

    # the step directions: primal z = H^-1 n_p - H^-1 N r in the null space of the active
    # normals, dual r = (N' H^-1 N)^-1 N' H^-1 n_p on the active multipliers; an empty
    # slot has a unit diagonal and no coupling, so its r is 0
    Hi = [[Hinv[i, j] for j in range(n)] for i in range(n)]
    h_np = [_dot(Hi[i], npv) for i in range(n)]
    # an empty slot's normal is zero, so is its entry of b
    b = [_dot(normals[k], h_np) for k in range(k_slots)]
    r = solve_ldl(_active_gram(normals, h_normals, active), b)
    z = _less(h_np, r, h_normals)
    curvature = _dot(z, npv)

    eps = settings.eps
    ratios = [select(both(active[k], r[k] > eps), u[k] / select(r[k] > eps, r[k], 1.0), BIG)
              for k in range(k_slots)]
    t_dual = ratios[0]
    for q in ratios[1:]:
        t_dual = ca.fmin(t_dual, q)
    curved = curvature > eps
    t_primal = select(curved, (_dot(npv, x) - hp) / select(curved, curvature, 1.0), BIG)
    primal_first = t_primal <= t_dual
    full = both(working, primal_first)
    partial = both(working, negate(primal_first))
    t = select(working, ca.fmin(t_dual, t_primal), 0.0)

    x_new = [x[i] - t * z[i] for i in range(n)]
    # an empty slot has u = 0 and r = 0, so it keeps u = 0
    u_new = [u[k] - t * r[k] for k in range(k_slots)]
    up_new = up + t
    # a full step puts the row into the first free slot, a partial one empties the slot
    # whose multiplier reached zero first
    add = [both(full, f) for f in _first([negate(a) for a in active])]
    remove = [both(partial, d) for d in _first([q == t_dual for q in ratios])]
    # an empty slot holds zeros, so that it adds nothing to N' H^-1 N: then filling and
    # emptying are products with the 0/1 flags, exact for finite entries
    out = {"x": x_new, "normals": [], "h_normals": [], "u": [], "active": [], "bounds": []}
    for k in range(k_slots):
        keep = 1.0 - remove[k]
        out["normals"] += [normals[k][j] * keep + add[k] * npv[j] for j in range(n)]
        out["h_normals"] += [h_normals[k][j] * keep + add[k] * h_np[j] for j in range(n)]
        out["u"].append(u_new[k] * keep + add[k] * up_new)
        out["active"].append(active[k] + add[k] - remove[k])
        if settings.polish:
            out["bounds"].append(s["bounds"][k] * keep + add[k] * hp)
    # the next row to add: the same one after a partial step, else the new point's worst;
    # after a step without work both are what they were
    worst, new_normal, new_bound = _row_to_add(G, h, x_new)
    next_normal = [select(partial, npv[j], new_normal[j]) for j in range(n)]
    work_next = ca.fmax(partial, worst > settings.tol)
    return ca.vertcat(*out["x"], *out["normals"], *out["h_normals"], *out["u"],
                      *out["active"], *next_normal, select(partial, hp, new_bound),
                      partial * up_new, partial, worst, work_next, *out["bounds"])


def iteration_function(name: str, G: ca.SX, n_qp: int, settings: DasSettings) -> ca.Function:
    """One step as a CasADi function of the packed QP (:func:`pack`) and the state."""
    m, n = G.shape
    qp_in = ca.SX.sym("qp", n_qp)
    it_in = ca.SX.sym("it", Layout(n, settings.polish).size)
    nnz = G.nnz()
    # entries of G that are one expression in the QP (the slack's column of the output
    # rows) are read once, so that their products with the point are shared
    first_of = []
    for k in range(nnz):
        same = [j for j in range(k) if ca.is_equal(G.nz[j], G.nz[k], 3)]
        first_of.append(same[0] if same else k)
    G_in = ca.SX(G.sparsity(), ca.vertcat(*[qp_in[n * n + n + j] for j in first_of]))
    h_in = qp_in[n * n + n + nnz:n * n + n + nnz + m]
    # the slack is decoupled (:func:`start` checks it): so is it in H^-1
    Hinv = ca.reshape(qp_in[n * n + n + nnz + m:], n, n)
    for j in range(n - 1):
        Hinv[j, n - 1] = 0.0
        Hinv[n - 1, j] = 0.0
    return ca.Function(name, [qp_in, it_in],
                       [ca.densify(step(Hinv, G_in, h_in, it_in, settings))],
                       ["qp", "it"], ["it_next"])
