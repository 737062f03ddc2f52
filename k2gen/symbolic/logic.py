"""Branch-free SX helpers that never let a NaN from the branch not taken through."""

from __future__ import annotations

import casadi as ca


def select(cond: ca.SX, if_true: ca.SX, if_false: ca.SX) -> ca.SX:
    """``cond ? if_true : if_false`` as CasADi emits it: two ternaries and a sum.

    The branch not taken is multiplied by nothing: ``(c ? x : 0)`` is 0 even when
    ``x`` is NaN, so a rejected input cannot poison the result.
    """
    return ca.if_else(cond, if_true, if_false)


def blend(cond: ca.SX, if_true: ca.SX, if_false: ca.SX) -> ca.SX:
    """``cond ? if_true : if_false`` for a 0/1 ``cond`` and finite values, as products.

    ``c x + (1 - c) y`` is exact there (one product is 0, the other the value) and costs a
    third of :func:`select` in C; a NaN or infinity in the branch not taken would get
    through, so it is for values that are finite by construction (a solver's own state).
    """
    return cond * if_true + (1.0 - cond) * if_false


def clamp(x: ca.SX, lo: ca.SX | float, hi: ca.SX | float) -> ca.SX:
    """``min(max(x, lo), hi)``; a NaN ``x`` gives ``lo`` (C99 fmax ignores NaN)."""
    return ca.fmin(ca.fmax(x, lo), hi)


def in_range(x: ca.SX, lo: ca.SX | float, hi: ca.SX | float) -> ca.SX:
    """1 when ``lo <= x <= hi``, else 0; NaN and out-of-range infinities give 0."""
    return both(x >= lo, x <= hi)


def both(a: ca.SX, b: ca.SX) -> ca.SX:
    """Logical and of two 0/1 expressions, as a product.

    Exact for 0/1 values and one multiply in C, where ``&&`` on reals costs two
    NaN-aware compares, branches and a conversion back to real.
    """
    return a * b


def negate(a: ca.SX) -> ca.SX:
    """Logical not of a 0/1 expression, as ``1 - a`` (exact, one subtraction)."""
    return 1.0 - a

