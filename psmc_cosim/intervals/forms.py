"""The mean-value form for any function given with its gradient, and the intersection of enclosures.

For f Lipschitz on the box X with centre c and ∂f(X) an enclosure of its (Clarke) gradient over
X, the mean-value theorem (Lebourg's, for Lipschitz f) gives f(x) − f(c) ∈ ∂f(ξ)·(x − c) for a ξ
on the segment [c, x] ⊆ X, hence

    f(X) ⊆ f([c, c]) + Σ_j ∂_j f(X)·(X_j − c_j).

It suits a tape too: replay f on the centre's point boxes and its forward-mode partials (the
generated code's) on X. Its overestimate is O(width²) against the natural form's O(width).
"""
from __future__ import annotations

import numpy as np

from .arith import Interval, down, lift, total, up


def mean_value(fn, grad, lo, hi):
    """f([c, c]) + Σ_j ∂_j f(X)·(X_j − c_j) for K boxes (lo, hi of shape (K, d)).

    ``fn(lo, hi) -> Interval (K, *shape)`` and ``grad(lo, hi) -> Interval (K, *shape, d)`` are
    enclosures; c = ½lo + ½hi (a double inside each box), X − c rounded outward.
    """
    lo, hi = np.atleast_2d(np.asarray(lo, dtype=float)), np.atleast_2d(np.asarray(hi, dtype=float))
    c = 0.5 * lo + 0.5 * hi
    at_c = lift(fn(c, c))
    g = lift(grad(lo, hi))
    extra = (lo.shape[0],) + (1,) * (len(g.shape) - 2) + (lo.shape[1],)
    step = Interval(down(lo - c).reshape(extra), up(hi - c).reshape(extra))
    return at_c + total(g * step, axis=-1)


def intersect(a, b):
    """[max lo, min hi]: both enclose the same set of values, so their intersection does."""
    a, b = lift(a), lift(b)
    return Interval(np.maximum(a.lo, b.lo), np.minimum(a.hi, b.hi))
