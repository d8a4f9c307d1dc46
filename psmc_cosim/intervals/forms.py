r"""The mean-value form for any function given with its gradient, and the intersection of enclosures.

For f Lipschitz on the box X with centre c and $\partial f(X)$ an enclosure of its (Clarke) gradient over
X, the mean-value theorem (Lebourg's, for Lipschitz f) gives $f(x) - f(c) \in \partial f(\xi) (x - c)$ for a $\xi$
on the segment $[c, x] \subseteq X$, hence

$$f(X) \subseteq f([c, c]) + \sum_j \partial_j f(X) (X_j - c_j).$$

It suits a tape too: replay f on the centre's point boxes and its forward-mode partials (the
generated code's) on X. Its overestimate is $O(\mathrm{width}^2)$ against the natural form's $O(\mathrm{width})$.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .arith import Interval, down, lift, total, up

if TYPE_CHECKING:
    from collections.abc import Callable

    from numpy.typing import ArrayLike

    BoxFunction = Callable[[np.ndarray, np.ndarray], Interval]


def mean_value(fn: BoxFunction, grad: BoxFunction, lo: ArrayLike, hi: ArrayLike) -> Interval:
    r"""$f([c, c]) + \sum_j \partial_j f(X) (X_j - c_j)$ for K boxes (lo, hi of shape (K, d)).

    ``fn(lo, hi) -> Interval (K, *shape)`` and ``grad(lo, hi) -> Interval (K, *shape, d)`` are
    enclosures; $c = \tfrac12 \mathrm{lo} + \tfrac12 \mathrm{hi}$ (a double inside each box), $X - c$ rounded outward.

    Args:
        fn: Encloses f: ``fn(lo, hi) -> Interval (K, *shape)``.
        grad: Encloses its gradient: ``grad(lo, hi) -> Interval (K, *shape, d)``.
        lo: The boxes' lower ends, (K, d) or (d,).
        hi: Their upper ends, of lo's shape.

    Returns:
        The enclosure of f over each box, (K, *shape).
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


def inverse_mean_value(matrix: BoxFunction, gradient: BoxFunction, lo: ArrayLike, hi: ArrayLike) -> Interval:
    r"""An enclosure of $M(x)^{-1}$ over each box, second-order tight.

    With $\partial_k(M^{-1}) = -M^{-1} \, \partial_k M \, M^{-1}$,

    $$M(X)^{-1} \subseteq M(c)^{-1} - \sum_k M(X)^{-1} \, \partial_k M(X) \, M(X)^{-1} (X_k - c_k),$$

    intersected with $M(X)^{-1}$, where $M(X)^{-1}$ and $M(c)^{-1}$ are `linalg.inverse` of the enclosures. ``matrix(lo, hi) -> Interval
    (K, n, n)``, ``gradient(lo, hi) -> Interval (K, n, n, d)`` (the partials $\partial M / \partial x_k$, e.g. a tape's Duals).

    Args:
        matrix: Encloses M over boxes.
        gradient: Encloses its partials over boxes.
        lo: The boxes' lower ends, (K, d) or (d,).
        hi: Their upper ends, of lo's shape.

    Returns:
        The enclosure of the inverse over each box, (K, n, n).
    """
    from .linalg import inverse, matmul

    lo, hi = np.atleast_2d(np.asarray(lo, dtype=float)), np.atleast_2d(np.asarray(hi, dtype=float))
    c = 0.5 * lo + 0.5 * hi
    inv_box = inverse(matrix(lo, hi))
    inv_c = inverse(matrix(c, c))
    dm = lift(gradient(lo, hi))
    out = inv_c
    for k in range(lo.shape[1]):
        dk = Interval(dm.lo[..., k], dm.hi[..., k])
        step = Interval(down(lo[:, k] - c[:, k]), up(hi[:, k] - c[:, k]))
        term = matmul(matmul(inv_box, dk), inv_box)
        out = out - term * Interval(step.lo[:, None, None], step.hi[:, None, None])
    return intersect(out, inv_box)
