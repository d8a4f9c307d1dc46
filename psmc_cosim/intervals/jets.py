"""Forward-mode derivatives over boxes, and the mean-value form of a composite.

A `Jet` holds, for K boxes X, an enclosure ``val`` (K, *s) of f(X) and an enclosure ``der``
(K, *s, d) of ∂f/∂x over X (d the box's coordinates). The rules of calculus applied in interval
arithmetic keep both enclosures: for x ∈ X, (f·g)'(x) = f'(x)·g(x) + f(x)·g'(x) lies in
F'·G + F·G' when f(x) ∈ F, f'(x) ∈ F', …, and the same for +, −, /, products of matrices.

`centred(formula, pieces, lo, hi)` is the mean-value form of a composite h = formula(pieces):
the formula runs once on the pieces' values at the centre c (point boxes: tight) and once on
their Jets over X, and

    h(X) ⊆ h([c, c]) + Σ_j ∂_j h(X)·(X_j − c_j)   ∩   the Jets' own value enclosure.

Its overestimate shrinks like width² where the composite of interval products (natural form)
shrinks like width: composing M⁻¹, M̂ − M, M̂⁻¹ and C₂ + J₂ box by box loses that the factors are
functions of the same x (the dependency problem), the centred form keeps it to first order.
"""
from __future__ import annotations

import numpy as np

from . import linalg, taylor
from .arith import Interval, down, lift, total, up
from .forms import intersect


class Jet:
    """An enclosure ``val`` (K, *s) and a derivative enclosure ``der`` (K, *s, d) over K boxes."""
    __slots__ = ("val", "der")
    __array_priority__ = 1001

    def __init__(self, val, der):
        self.val, self.der = lift(val), lift(der)

    @property
    def d(self):
        return self.der.shape[-1]

    def __getitem__(self, index):
        index = index if isinstance(index, tuple) else (index,)
        return Jet(self.val[index], self.der[index + (slice(None),)])

    def per_box(self, ndim):
        """A Jet of shape (K,) broadcast against arrays of ``ndim`` more axes: (K, 1, …, 1)."""
        shape = self.val.shape + (1,) * ndim
        return Jet(_reshape(self.val, shape), _reshape(self.der, shape + (self.d,)))

    def __add__(self, other):
        if isinstance(other, Jet):
            return Jet(self.val + other.val, self.der + other.der)
        return Jet(self.val + other, self.der)

    __radd__ = __add__

    def __sub__(self, other):
        if isinstance(other, Jet):
            return Jet(self.val - other.val, self.der - other.der)
        return Jet(self.val - other, self.der)

    def __rsub__(self, other):
        return Jet(other - self.val, -self.der)

    def __neg__(self):
        return Jet(-self.val, -self.der)

    def __mul__(self, other):
        if isinstance(other, Jet):
            return Jet(self.val * other.val, _last(self.val) * other.der + self.der * _last(other.val))
        o = lift(other)
        return Jet(self.val * o, self.der * _last(o))

    __rmul__ = __mul__

    def __truediv__(self, other):
        """(f/g)' = (f' − (f/g)·g')/g."""
        if not isinstance(other, Jet):
            return self * (1.0 / lift(other))
        q = self.val / other.val
        return Jet(q, (self.der - _last(q) * other.der) / _last(other.val))

    def __rtruediv__(self, other):
        return Jet(lift(other), np.zeros(1)) / self


def per_box(x, ndim):
    """An Interval or Jet of shape (K,) as (K, 1, …, 1) with ``ndim`` more axes (to broadcast)."""
    if isinstance(x, (Jet, taylor.Jet2)):
        return x.per_box(ndim)
    x = lift(x)
    return _reshape(x, x.shape + (1,) * ndim)


def _reshape(x, shape):
    lo, hi = np.broadcast_arrays(x.lo, x.hi)
    return Interval(lo.reshape(shape), hi.reshape(shape))


def _last(x):
    """x with one more axis at the end (the derivative's), for broadcasting against a ``der``."""
    x = lift(x)
    return Interval(x.lo[..., None], x.hi[..., None])


def _derivative_first(x):
    """der (K, *s, d) as (K, d, *s): the derivative index beside the box index."""
    return Interval(np.moveaxis(x.lo, -1, 1), np.moveaxis(x.hi, -1, 1))


def _derivative_last(x):
    return Interval(np.moveaxis(x.lo, 1, -1), np.moveaxis(x.hi, 1, -1))


def _with_d(x):
    """A value (K, *s) beside the derivative axis: (K, 1, *s)."""
    x = lift(x)
    return Interval(x.lo[:, None], x.hi[:, None])


def matmul(a, b):
    """A·B for Jets or Intervals (K, n, m)·(K, m, l): (A·B)' = A'·B + A·B'."""
    if isinstance(a, taylor.Jet2) or isinstance(b, taylor.Jet2):
        return taylor.matmul(a, b)
    if not isinstance(a, Jet) and not isinstance(b, Jet):
        return linalg.matmul(a, b)
    av, bv = (x.val if isinstance(x, Jet) else lift(x) for x in (a, b))
    val = linalg.matmul(av, bv)
    der = None
    if isinstance(a, Jet):
        der = linalg.matmul(_derivative_first(a.der), _with_d(bv))
    if isinstance(b, Jet):
        term = linalg.matmul(_with_d(av), _derivative_first(b.der))
        der = term if der is None else der + term
    return Jet(val, _derivative_last(der))


def matvec(a, v):
    """A·v for Jets or Intervals (K, n, m)·(K, m)."""
    if isinstance(a, taylor.Jet2) or isinstance(v, taylor.Jet2):
        return taylor.matvec(a, v)
    if not isinstance(a, Jet) and not isinstance(v, Jet):
        return linalg.matvec(a, v)
    col = v[..., None] if isinstance(v, Jet) else Interval(lift(v).lo[..., None], lift(v).hi[..., None])
    out = matmul(a, col)
    return out[..., 0]


def of(fn, lo, hi, at_c=None):
    """The Jet of an `IntervalFunction` over boxes: its natural form ∩ its mean-value form about the
    centres (``at_c``, fn's enclosure there, is computed when not given) as the value, and its sympy
    gradient in the natural form as the derivative; None when it has no Lipschitz gradient."""
    grad = fn.gradient()
    if grad is None:
        return None
    c = 0.5 * lo + 0.5 * hi
    at_c = fn(c, c) if at_c is None else at_c
    der = grad(lo, hi)
    return Jet(intersect(fn(lo, hi), _mean_value(at_c, der, lo, hi, c)), der)


def _mean_value(at_c, der, lo, hi, c):
    """f(c) + Σ_j der_j·(X_j − c_j) for ``der`` (K, *s, d)."""
    extra = (lo.shape[0],) + (1,) * (len(der.shape) - 2) + (lo.shape[1],)
    delta = Interval(down(lo - c).reshape(extra), up(hi - c).reshape(extra))
    return lift(at_c) + total(der * delta, axis=-1)


def centred(formula, pieces, lo, hi):
    """The mean-value form of ``formula(get)`` over K boxes (the module docstring).

    ``pieces`` {key: IntervalFunction}; ``formula(get)`` computes its outputs (an Interval or a tuple
    of them) from ``get(key)``, the enclosure of a piece, with +, −, ×, / and this module's `matmul`,
    `matvec` (they take Intervals and Jets alike). On point boxes, and where a piece has no
    gradient, it is the formula on the pieces' enclosures (the natural form).
    """
    lo, hi = np.atleast_2d(np.asarray(lo, dtype=float)), np.atleast_2d(np.asarray(hi, dtype=float))
    if np.array_equal(lo, hi) or any(fn.gradient() is None for fn in pieces.values()):
        return formula(lambda k: pieces[k].enclose(lo, hi))
    c = 0.5 * lo + 0.5 * hi
    centres = {key: fn(c, c) for key, fn in pieces.items()}
    jets = {key: of(fn, lo, hi, centres[key]) for key, fn in pieces.items()}
    at_c = formula(lambda k: centres[k])
    over = formula(lambda k: jets[k])
    single = not isinstance(over, tuple)
    at_c, over = ((at_c,), (over,)) if single else (at_c, over)
    out = tuple(intersect(_mean_value(v, jet.der, lo, hi, c), jet.val) for v, jet in zip(at_c, over))
    return out[0] if single else out


def _hessian(fn):
    grad = fn.gradient()
    return None if grad is None else grad.gradient()


def taylor_centred(formula, pieces, lo, hi, shares=False):
    r"""The second-order (Taylor) form of ``formula(get)`` over K boxes (`taylor` says why), intersected
    with the first-order centred form and the natural form; `centred` where a piece has no Lipschitz Hessian.

    The pieces' values, gradients and Hessians over X come from sympy (the Hessian as the gradient's
    gradient), each value and gradient intersected with its own Taylor / mean-value form; at the centre c
    the formula runs on first-order `Jet` s of point boxes, giving $h(c)$ and $\nabla h(c)$.
    ``shares``: also each output's `taylor.remainder_shares` (K, *s, d), zeros where the form is `centred`:
    (outputs, shares).
    """
    lo, hi = np.atleast_2d(np.asarray(lo, dtype=float)), np.atleast_2d(np.asarray(hi, dtype=float))
    if np.array_equal(lo, hi) or any(_hessian(fn) is None for fn in pieces.values()):
        out = centred(formula, pieces, lo, hi)
        if not shares:
            return out
        many = out if isinstance(out, tuple) else (out,)
        zero = tuple(np.zeros(o.shape + lo.shape[1:]) for o in many)
        return out, (zero if isinstance(out, tuple) else zero[0])
    c, delta, pairs = taylor.steps(lo, hi)
    at_c, over = {}, {}
    for key, fn in pieces.items():
        grad, hes_fn = fn.gradient(), _hessian(fn)
        v_c, g_c, hes = fn(c, c), grad(c, c), hes_fn(lo, hi)
        at_c[key] = Jet(v_c, g_c)
        der = intersect(grad(lo, hi), _mean_value(g_c, hes, lo, hi, c))
        over[key] = taylor.Jet2(intersect(fn(lo, hi), taylor.remainder_form(v_c, g_c, hes, delta, pairs)), der, hes)
    centre = formula(lambda k: at_c[k])
    whole = formula(lambda k: over[k])
    single = not isinstance(whole, tuple)
    centre, whole = ((centre,), (whole,)) if single else (centre, whole)
    out = tuple(intersect(intersect(taylor.remainder_form(h.val, h.der, w.hes, delta, pairs), w.val),
                          _mean_value(h.val, w.der, lo, hi, c)) for h, w in zip(centre, whole))
    if not shares:
        return out[0] if single else out
    share = tuple(taylor.remainder_shares(w.hes, lo, hi) for w in whole)
    return (out[0], share[0]) if single else (out, share)
