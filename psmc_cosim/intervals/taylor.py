r"""Second-order forward derivatives over boxes, and the Taylor form of a composite.

A `Jet2` holds, for K boxes X, enclosures ``val`` (K, *s) of f(X), ``der`` (K, *s, d) of
$\nabla f(X)$ and ``hes`` (K, *s, d, d) of the Hessian $\nabla^2 f(X)$. The rules of calculus
in interval arithmetic keep all three, e.g. $(fg)'' = f''g + f' \otimes g' + g' \otimes f' + fg''$
and $(1/g)'' = 2 g' \otimes g' / g^3 - g''/g^2$.

`taylor_form` is the second-order centred form: with c the box's centre,
$\Delta = X - c$ and Taylor's theorem with the Lagrange remainder ($h$ twice differentiable on X),

$$h(X) \subseteq h(c) + \sum_j \partial_j h(c)\,\Delta_j + \tfrac12 \sum_{j,k} \partial_{jk} h(X)\,\Delta_j \Delta_k,$$

with $h(c)$, $\nabla h(c)$ enclosed on the point box (tight) and $\Delta_j^2 \in [0, r_j^2]$.
The first-order form's excess $w(\nabla h(X)) \cdot r$ carries the cancellation of a composite's
factors (products of ill-conditioned inverses whose variations cancel); here it moves to the
Hessian, whose excess multiplies $r^2$: the loose part is one order smaller.
"""
from __future__ import annotations

import numpy as np

from . import linalg
from .arith import Interval, down, lift, power, total, up


def _tail(x, k):
    """x with ``k`` more axes at the end (for broadcasting against der or hes)."""
    x = lift(x)
    index = (...,) + (None,) * k
    return Interval(x.lo[index], x.hi[index])


def _outer(a, b):
    """a_j·b_k over the last axis of each: (…, d) × (…, d) → (…, d, d)."""
    return Interval(a.lo[..., :, None], a.hi[..., :, None]) * Interval(b.lo[..., None, :], b.hi[..., None, :])


def _swap(x):
    return Interval(np.swapaxes(x.lo, -1, -2), np.swapaxes(x.hi, -1, -2))


class Jet2:
    """Enclosures of f, ∇f and ∇²f over K boxes: ``val`` (K, *s), ``der`` (K, *s, d), ``hes`` (K, *s, d, d)."""
    __slots__ = ("val", "der", "hes")
    __array_priority__ = 1002

    def __init__(self, val, der, hes):
        self.val, self.der, self.hes = lift(val), lift(der), lift(hes)

    def __getitem__(self, index):
        index = index if isinstance(index, tuple) else (index,)
        return Jet2(self.val[index], self.der[index + (slice(None),)], self.hes[index + (slice(None),) * 2])

    def per_box(self, ndim):
        """A Jet2 of shape (K,) as (K, 1, …, 1) with ``ndim`` more axes."""
        def grow(x, extra):
            lo, hi = np.broadcast_arrays(x.lo, x.hi)
            shape = lo.shape[:1] + (1,) * ndim + lo.shape[1:] if extra else lo.shape + (1,) * ndim
            return Interval(lo.reshape(shape), hi.reshape(shape))
        return Jet2(grow(self.val, False), grow(self.der, True), grow(self.hes, True))

    def __add__(self, other):
        if isinstance(other, Jet2):
            return Jet2(self.val + other.val, self.der + other.der, self.hes + other.hes)
        return Jet2(self.val + other, self.der, self.hes)

    __radd__ = __add__

    def __sub__(self, other):
        if isinstance(other, Jet2):
            return Jet2(self.val - other.val, self.der - other.der, self.hes - other.hes)
        return Jet2(self.val - other, self.der, self.hes)

    def __rsub__(self, other):
        return Jet2(other - self.val, -self.der, -self.hes)

    def __neg__(self):
        return Jet2(-self.val, -self.der, -self.hes)

    def __mul__(self, other):
        if not isinstance(other, Jet2):
            o = lift(other)
            return Jet2(self.val * o, self.der * _tail(o, 1), self.hes * _tail(o, 2))
        cross = _outer(self.der, other.der)
        return Jet2(self.val * other.val, _tail(self.val, 1) * other.der + self.der * _tail(other.val, 1),
                    self.hes * _tail(other.val, 2) + cross + _swap(cross) + _tail(self.val, 2) * other.hes)

    __rmul__ = __mul__

    def reciprocal(self):
        """1/f: (1/f)' = −f'/f², (1/f)'' = 2 f'⊗f'/f³ − f''/f²."""
        r = 1.0 / self.val
        r2 = power(r, 2)
        return Jet2(r, -(_tail(r2, 1) * self.der), _tail(2.0 * r2 * r, 2) * _outer(self.der, self.der) - _tail(r2, 2) * self.hes)

    def __truediv__(self, other):
        if isinstance(other, Jet2):
            return self * other.reciprocal()
        return self * (1.0 / lift(other))

    def __rtruediv__(self, other):
        return self.reciprocal() * other


def _front(x, k):
    """The last ``k`` (derivative) axes of x (K, n, m, d…) moved beside the box axis: (K, d…, n, m)."""
    lo, hi = x.lo, x.hi
    for _ in range(k):
        lo, hi = np.moveaxis(lo, -1, 1), np.moveaxis(hi, -1, 1)
    return Interval(lo, hi)


def _back(x, k):
    """The inverse of `_front`."""
    lo, hi = x.lo, x.hi
    for _ in range(k):
        lo, hi = np.moveaxis(lo, 1, -1), np.moveaxis(hi, 1, -1)
    return Interval(lo, hi)


def _beside(x, k):
    """A value (K, n, m) as (K, 1…, n, m) with ``k`` unit axes after the box axis."""
    x = lift(x)
    index = (slice(None),) + (None,) * k
    return Interval(x.lo[index], x.hi[index])


def _parts(x):
    if isinstance(x, Jet2):
        return x.val, x.der, x.hes
    return lift(x), None, None


def matmul(a, b):
    """A·B for Jet2s or Intervals (K, n, m)·(K, m, l): (AB)'' = A''B + A'⊗B' + B'⊗A' + AB''."""
    (av, ad, ah), (bv, bd, bh) = _parts(a), _parts(b)
    val = linalg.matmul(av, bv)
    der, hes = None, None

    def add(x, y):
        return y if x is None else x + y
    if ad is not None:
        der = add(der, linalg.matmul(_front(ad, 1), _beside(bv, 1)))
        hes = add(hes, linalg.matmul(_front(ah, 2), _beside(bv, 2)))
    if bd is not None:
        der = add(der, linalg.matmul(_beside(av, 1), _front(bd, 1)))
        hes = add(hes, linalg.matmul(_beside(av, 2), _front(bh, 2)))
    if ad is not None and bd is not None:
        fa, fb = _front(ad, 1), _front(bd, 1)
        left = Interval(fa.lo[:, :, None], fa.hi[:, :, None])      # (K, d, 1, n, m)
        right = Interval(fb.lo[:, None], fb.hi[:, None])          # (K, 1, d, m, l)
        cross = linalg.matmul(left, right)                         # (K, d, d, n, l): A'_j·B'_k
        hes = hes + cross + Interval(np.swapaxes(cross.lo, 1, 2), np.swapaxes(cross.hi, 1, 2))
    return Jet2(val, _back(der, 1), _back(hes, 2))


def matvec(a, v):
    """A·v for Jet2s or Intervals (K, n, m)·(K, m)."""
    if isinstance(v, Jet2):
        col = v[..., None]
    else:
        col = lift(v)
        col = Interval(col.lo[..., None], col.hi[..., None])
    return matmul(a, col)[..., 0]


def steps(lo, hi):
    """(c, Δ (K, d), Δ_jΔ_k (K, d, d)) of K boxes, rounded outward; the diagonal is Δ_j² ∈ [0, r_j²]."""
    c = 0.5 * lo + 0.5 * hi
    delta = Interval(down(lo - c), up(hi - c))
    prod = _outer(delta, delta)
    square = power(delta, 2)
    d = lo.shape[1]
    diag = np.eye(d, dtype=bool)
    return c, delta, Interval(np.where(diag, square.lo[:, :, None], prod.lo), np.where(diag, square.hi[:, :, None], prod.hi))


def remainder_form(at_c, grad_c, hes, delta, pairs):
    r"""$h(c) + \sum_j \partial_j h(c) \Delta_j + \frac12 \sum_{jk} H_{jk} \Delta_j \Delta_k$ for h of shape (K, *s).

    Args:
        at_c: h(c), (K, *s).
        grad_c: ∇h(c), (K, *s, d).
        hes: the Hessian over X, (K, *s, d, d).
        delta: Δ = X − c, (K, d).
        pairs: Δ_jΔ_k, (K, d, d) (`steps`).

    Returns:
        The enclosure of h(X), (K, *s).
    """
    extra = len(lift(at_c).shape) - 1
    shape1 = (delta.shape[0],) + (1,) * extra + delta.shape[1:]
    shape2 = (delta.shape[0],) + (1,) * extra + pairs.shape[1:]
    d1 = Interval(delta.lo.reshape(shape1), delta.hi.reshape(shape1))
    d2 = Interval(pairs.lo.reshape(shape2), pairs.hi.reshape(shape2))
    second = total(total(lift(hes) * d2, axis=-1), axis=-1) * 0.5
    return lift(at_c) + total(lift(grad_c) * d1, axis=-1) + second


def remainder_shares(hes, lo, hi):
    r"""Each axis's share of the remainder's excess, floats (K, *s, d): $\sum_k w(H_{jk}) r_j r_k$ with
    r the boxes' radii and w the width of the Hessian's enclosure (a constant Hessian's remainder is
    exact up to the products' dependency; measured on arm3: the width splits to 1.10 in 30 s where
    the magnitude $\lvert H_{jk} \rvert$ stays at 10.7); for choosing a split (`splits`), not a bound."""
    hes = lift(hes)
    r = 0.5 * (np.asarray(hi, dtype=float) - np.asarray(lo, dtype=float))
    extra = len(hes.shape) - 3
    shape = (r.shape[0],) + (1,) * extra + r.shape[1:]
    rj = r.reshape(shape)
    with np.errstate(invalid="ignore"):
        return np.sum((hes.hi - hes.lo) * rj[..., None, :], axis=-1) * rj
