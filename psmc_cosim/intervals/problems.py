"""Objectives for `bnb`: each is ``enclose(lo, hi) -> Interval (K,)`` for K boxes of x.

A *function* here is anything called ``fn(lo, hi) -> Interval (K, …)`` over boxes: an
`IntervalFunction`'s ``enclose`` (natural ∩ mean-value form), an `IntervalFunction` itself, or
a tape replayed on `ops.IntervalOps` wrapped by the caller.

- `component` / `abs_component`: g = f_i, g = |f_i| (f_i indexed by a tuple for matrices).
- `AffineInU`: w(x, u) = p(x) + Q(x)·u over u ∈ U = c ± r. For fixed x,
  sup_U |w_i| = |p_i + (Q·c)_i| + Σ_j |Q_ij|·r_j exactly (each u_j at the end that agrees in sign
  with Q_ij·(p + Qc)_i), so u is not branched on. Over a box of x it is enclosed by
  [mig(p + Q·c)_i + Σ_j mig(Q_ij)·r_j, mag(p + Q·c)_i + Σ_j mag(Q_ij)·r_j] (rounded outward).
  DESIGN §8: w = A·a + A·G·u with A = C₂ + J₂, p = A·a, Q = A·G.
- `least_eigenvalue`, `condition`, `positive_stable`: matrix functions (K, n, n) to the
  quantities of `definite` (λ_min of a symmetric matrix, cond₂, min Re λ).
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
        radius: U's radius r, (m,), >= 0.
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
        """The objective of component i.

        Args:
            i: The component of w.

        Returns:
            ``enclose(lo, hi) -> Interval (K,)`` holding sup_U |w_i|.
        """
        return lambda lo, hi: self(lo, hi)[:, i]


def sup_abs_affine_point(p, q, centre, radius):
    """The exact sup_U |p + Q·u| at one x in floats (for checks): |p + Q·c| + |Q|·r."""
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    return np.abs(p + q @ np.asarray(centre, dtype=float)) + np.abs(q) @ np.asarray(radius, dtype=float)


def least_eigenvalue(matrix_fn):
    """g(x) = λ_min(S(x)) for symmetric S: [least_eigenvalue_lower, Rayleigh upper] per box."""
    f = _as_fn(matrix_fn)

    def enclose(lo, hi):
        s = f(lo, hi)
        return Interval(definite.least_eigenvalue_lower(s), definite.least_eigenvalue_upper(s))
    return enclose


def condition(matrix_fn):
    """g(x) = cond₂(S(x)) = λ_max/λ_min for S ≻ 0: [Rayleigh λ_max lower / λ_min upper, proved upper]."""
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
    """g(x) = min Re λ(A(x)): [`definite.positive_stable_lower`, the centre's min Re λ in floats].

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
