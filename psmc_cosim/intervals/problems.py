r"""Objectives for `bnb`: each is ``enclose(lo, hi) -> Interval (K,)`` for K boxes of x.

A *function* here is anything called ``fn(lo, hi) -> Interval (K, …)`` over boxes: an
`IntervalFunction`'s ``enclose`` (natural $\cap$ mean-value form), an `IntervalFunction` itself, or
a tape replayed on `ops.IntervalOps` wrapped by the caller.

- `component` / `abs_component`: $g = f_i$, $g = \lvert f_i \rvert$ ($f_i$ indexed by a tuple for matrices).
- `AffineInU`: $w(x, u) = p(x) + Q(x) u$ over $u \in U = c \pm r$. For fixed x,
  $\sup_U \lvert w_i \rvert = \lvert p_i + (Q c)_i \rvert + \sum_j \lvert Q_{ij} \rvert r_j$ exactly (each $u_j$ at the end
  that agrees in sign with $Q_{ij} (p + Q c)_i$), so u is not branched on. Over a box of x it is enclosed by
  $[\operatorname{mig}(p + Q c)_i + \sum_j \operatorname{mig}(Q_{ij}) r_j,
  \ \operatorname{mag}(p + Q c)_i + \sum_j \operatorname{mag}(Q_{ij}) r_j]$
  (rounded outward). The reaching problem: $w = A a + A G u$ with $A = C_2 + J_2$, $p = A a$, $Q = A G$.
- `least_eigenvalue`, `condition`, `positive_stable`: matrix functions (K, n, n) to the
  quantities of `definite` ($\lambda_{\min}$ of a symmetric matrix, $\operatorname{cond}_2$, $\min \operatorname{Re} \lambda$).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import definite
from .arith import INF, Interval, absolute, down, lift, total, up
from .linalg import matvec

if TYPE_CHECKING:
    from collections.abc import Callable

    from numpy.typing import ArrayLike

    BoxFunction = Callable[[np.ndarray, np.ndarray], Interval]


def _as_fn(fn):
    return fn.enclose if hasattr(fn, "enclose") else fn


def component(fn, index):
    """g(x) = f(x)[index] (index an int or a tuple of ints)."""
    f = _as_fn(fn)
    index = index if isinstance(index, tuple) else (index,)

    def enclose(lo, hi):
        return f(lo, hi)[(slice(None),) + index]
    return enclose


def abs_component(fn: BoxFunction, index: int | tuple[int, ...]) -> BoxFunction:
    r"""$g(x) = \lvert f(x)_{\mathrm{index}} \rvert$.

    Args:
        fn: A function over boxes (an `IntervalFunction` or its ``enclose``).
        index: The component, an int or a tuple of ints.

    Returns:
        The objective ``enclose(lo, hi) -> Interval (K,)``.
    """
    g = component(fn, index)
    return lambda lo, hi: absolute(g(lo, hi))


class AffineInU:
    r"""$\sup_{u \in c \pm r} \lvert p(x) + Q(x) u \rvert$, per component, enclosed over boxes of x.

    ``offset(lo, hi) -> Interval (K, n)`` encloses p, ``gain(lo, hi) -> Interval (K, n, m)`` Q;
    ``centre``, ``radius`` (m,) describe U (radius $\ge 0$). ``self(lo, hi)`` → Interval (K, n) holding
    $\sup_U \lvert w_i(x, \cdot) \rvert$ for every x of each box; ``component(i)`` is the objective of one i.

    Args:
        offset: Encloses p: ``offset(lo, hi) -> Interval (K, n)``.
        gain: Encloses Q: ``gain(lo, hi) -> Interval (K, n, m)``.
        centre: U's centre c, (m,).
        radius: U's radius r, (m,), $\ge 0$.
    """

    def __init__(self, offset: BoxFunction, gain: BoxFunction, centre: ArrayLike, radius: ArrayLike):
        self.offset, self.gain = _as_fn(offset), _as_fn(gain)
        self.centre = np.asarray(centre, dtype=float)
        self.radius = np.asarray(radius, dtype=float)

    def __call__(self, lo, hi):
        q = lift(self.gain(lo, hi))
        p = lift(self.offset(lo, hi)) + matvec(q, self.centre)          # p + Q·c
        r = Interval(self.radius)
        spread_hi = total(Interval(q.mag()) * r, axis=-1).hi             # Σ_j mag(Q_ij)·r_j, up
        spread_lo = total(Interval(q.mig()) * r, axis=-1).lo             # Σ_j mig(Q_ij)·r_j, down
        return Interval(down(p.mig() + spread_lo), up(p.mag() + spread_hi))

    def component(self, i: int) -> BoxFunction:
        r"""The objective of component i.

        Args:
            i: The component of w.

        Returns:
            ``enclose(lo, hi) -> Interval (K,)`` holding $\sup_U \lvert w_i \rvert$.
        """
        return lambda lo, hi: self(lo, hi)[:, i]


def sup_abs_affine_point(p, q, centre, radius):
    r"""The exact $\sup_U \lvert p + Q u \rvert$ at one x in floats (for checks): $\lvert p + Q c \rvert + \lvert Q \rvert r$."""
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    return np.abs(p + q @ np.asarray(centre, dtype=float)) + np.abs(q) @ np.asarray(radius, dtype=float)


def least_eigenvalue(matrix_fn):
    r"""$g(x) = \lambda_{\min}(S(x))$ for symmetric S: [least_eigenvalue_lower, Rayleigh upper] per box."""
    f = _as_fn(matrix_fn)

    def enclose(lo, hi):
        s = f(lo, hi)
        return Interval(definite.least_eigenvalue_lower(s), definite.least_eigenvalue_upper(s))
    return enclose


def condition(matrix_fn):
    r"""$g(x) = \operatorname{cond}_2(S(x)) = \lambda_{\max}/\lambda_{\min}$ for $S \succ 0$:
    [Rayleigh $\lambda_{\max}$ lower / $\lambda_{\min}$ upper, proved upper]."""
    f = _as_fn(matrix_fn)

    def enclose(lo, hi):
        s = f(lo, hi)
        low_min = definite.least_eigenvalue_upper(s)
        high_max = definite.rayleigh(s, largest=True).lo
        with np.errstate(all="ignore"):
            lower = np.where((low_min > 0) & (high_max > 0), down(high_max / low_min), 1.0)
        return Interval(np.maximum(lower, 1.0), definite.condition_upper(s))
    return enclose


def positive_stable(matrix_fn):
    r"""$g(x) = \min \operatorname{Re} \lambda(A(x))$: [`definite.positive_stable_lower`,
    the centre's $\min \operatorname{Re} \lambda$ in floats].

    The upper end is the float eigenvalue of the box's centre matrix, an estimate (no error bound),
    so a "fails at" of this objective is as good as numpy's eigenvalues; the lower end is rigorous.
    """
    f = _as_fn(matrix_fn)

    def enclose(lo, hi):
        a = f(lo, hi)
        low = definite.positive_stable_lower(a)
        mid = a.mid()
        with np.errstate(all="ignore"):
            ok = np.all(np.isfinite(mid), axis=(-2, -1))
            est = np.linalg.eigvals(np.where(ok[..., None, None], mid, 0.0)).real.min(axis=-1)
        return Interval(low, np.where(ok, np.maximum(est, low), INF))
    return enclose
