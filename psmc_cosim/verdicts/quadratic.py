"""Second-order Taylor forms over boxes: centre + linear + quadratic part + remainder, rigorous in floats.

The second-order sibling of `affine` (same box symbols ε ∈ [−1, 1]^d, same K boxes at once). A `Quadratic`
holds floats ``c`` (K, *shape), ``a`` (K, *shape, d), ``q`` (K, *shape, d, d) and ``r`` ≥ 0 such that
for every x of box k the quantity lies in

    c + Σ_e a_e·ε_e + Σ_{e,f} q_ef·ε_e·ε_f + [−r, r].

The products of two linear parts are kept whole in ``q`` (the cross terms ε_e·ε_f that `affine` puts in
its remainder), and only third and higher orders go to the remainder. With L = a·ε, P = εᵀqε,
S = Σ|a|, A = Σ|q| (so |L| ≤ S, |P| ≤ A), T = |c| + S + A:

* x ± y: c, a, q added; r_x + r_y;
* x·y: c_x·c_y, c_x·a_y + c_y·a_x, c_x·q_y + c_y·q_x + a_x⊗a_y, and r = S_x·A_y + A_x·S_y + A_x·A_y
  + r_x·(T_y + r_y) + r_y·T_x (the terms L_x·P_y, P_x·L_y, P_x·P_y and the remainders);
* sin, cos: f(c) + f'(c)·τ + ½f''(c)·τ² + f'''(ξ)·τ³/6 with τ = L + P + ρ, |τ| ≤ t = S + A + r:
  ½f''(c)·L² = ½f''(c)·a⊗a is kept, ½|f''(c)|·(2S(A + r) + (A + r)²) and t³·max|f'''|/6 (f''' enclosed
  over [c − t, c + t]) go to the remainder;
* M⁻¹·B (`solve`): as `affine.solve` with one more Neumann term, X = X₀ + E·(X₀ + E·X₀) + E³·X, so the
  interval tail is third order.

The bound over the box (`Quadratic.hull`): the symbols the form is monotone in over the whole box
(|a_e| > Σ_f |q_ef + q_fe|) are pinned at the face where the maximum (minimum) is, which is exact; the others'
own terms a_e·ε_e + q_ee·ε_e² exactly (the range of a parabola over [−1, 1]) and their cross terms ε_e·ε_f
(e ≠ f) by Σ_{e<f}|q_ef + q_fe|. Without the pinning, the cross terms' bound is itself a second-order excess
(on sin(xy + x)·cos y + x²y it left the relative excess linear in the width, as the affine form's).

Rounding as in `affine`: each operation adds 2u times the magnitudes of the products summed into
its floats (at most 2u·T_x·T_y for a product) to r, and every r is multiplied by 1 + (d² + 24)·2u and
increased by TINY (the roundings of computing r, sums of at most d² + 12 nonnegative terms).
"""
from __future__ import annotations

import sys

import numpy as np

from .. import intervals as iv
from ..intervals.arith import Interval, down, up
from ..intervals.elementary import ULPS
from ..robots.tape import Ops
from . import affine, solves
from .affine import TINY, U, quiet, symbols  # noqa: F401  (quiet, symbols: the same as affine's)


def _inflate(r, d):
    return r * (1.0 + (d * d + 24) * 2.0 * U) + TINY


def _abs1(a):
    return np.add.reduce(np.abs(a), axis=-1)


def _abs2(q):
    return np.add.reduce(np.abs(q).reshape(q.shape[:-2] + (-1,)), axis=-1)


class Quadratic:
    """c + a·ε + εᵀqε + [−r, r] over K boxes (module docstring); ``q`` None is zero. Σ|a| and Σ|q| are computed
    once (``s``, ``qs``)."""
    __slots__ = ("c", "a", "q", "r", "_s", "_qs")

    def __init__(self, c, a, r, q=None):
        self.c, self.a, self.r, self._s, self._qs = c, a, r, None, None
        if q is None:
            q, self._qs = np.zeros(np.shape(a) + (np.shape(a)[-1],)), np.zeros(np.shape(c))
        self.q = q

    @property
    def d(self):
        return self.a.shape[-1]

    @property
    def s(self):
        if self._s is None:
            self._s = _abs1(self.a)
        return self._s

    @property
    def qs(self):
        if self._qs is None:
            self._qs = _abs2(self.q)
        return self._qs

    def _add(self, o, sign):
        """x ± y; each float's rounding is at most u times its magnitude, which the operands' magnitudes bound
        (|a_x ± a_y| ≤ |a_x| + |a_y| entrywise): 2u·(|c| + S_x + S_y + A_x + A_y) bounds them all."""
        if isinstance(o, Quadratic):
            c, a, q = self.c + sign * o.c, self.a + sign * o.a, self.q + sign * o.q
            r = self.r + o.r + 2 * U * (np.abs(c) + self.s + o.s + self.qs + o.qs)
            return Quadratic(c, a, _inflate(r, self.d), q)
        c = self.c + sign * np.asarray(o, float)
        r = self.r + 2 * U * np.abs(c)
        out = Quadratic(c, np.broadcast_to(self.a, c.shape + (self.d,)), _inflate(r, self.d),
                        np.broadcast_to(self.q, c.shape + (self.d, self.d)))
        out._s, out._qs = np.broadcast_to(self.s, c.shape), np.broadcast_to(self.qs, c.shape)
        return out

    def __add__(self, o):
        return self._add(o, 1.0)

    __radd__ = __add__

    def __sub__(self, o):
        return self._add(o, -1.0)

    def __rsub__(self, o):
        return (-self)._add(o, 1.0)

    def __neg__(self):
        out = Quadratic(-self.c, -self.a, self.r, -self.q)
        out._s, out._qs = self._s, self._qs
        return out

    def __mul__(self, o):
        if not isinstance(o, Quadratic):
            return self.scale(o)
        sx, sy, ax, ay = self.s, o.s, self.qs, o.qs
        tx, ty = np.abs(self.c) + sx + ax, np.abs(o.c) + sy + ay
        c = self.c * o.c
        a = self.c[..., None] * o.a + o.c[..., None] * self.a
        q = self.c[..., None, None] * o.q + o.c[..., None, None] * self.q + self.a[..., :, None] * o.a[..., None, :]
        r = (sx * ay + ax * sy + ax * ay + self.r * (ty + o.r) + o.r * tx + 4 * U * tx * ty)
        return Quadratic(c, a, _inflate(r, self.d), q)

    __rmul__ = __mul__

    def scale(self, k):
        k = np.asarray(k, float)
        c, a, q = k * self.c, k[..., None] * self.a, k[..., None, None] * self.q
        mag = np.abs(k)
        r = mag * self.r + 2 * U * (np.abs(c) + mag * (self.s + self.qs))
        return Quadratic(c, a, _inflate(r, self.d), q)

    def __getitem__(self, index):
        index = index if isinstance(index, tuple) else (index,)
        out = Quadratic(self.c[index], self.a[index + (slice(None),)], self.r[index],
                        self.q[index + (slice(None), slice(None))])
        out._s = None if self._s is None else self._s[index]
        out._qs = None if self._qs is None else self._qs[index]
        return out

    def pad(self, d):
        """The same form with d symbols (the new trailing ones with zero coefficients)."""
        extra = d - self.d
        a = np.pad(self.a, [(0, 0)] * (self.a.ndim - 1) + [(0, extra)])
        q = np.pad(self.q, [(0, 0)] * (self.q.ndim - 2) + [(0, extra), (0, extra)])
        return Quadratic(self.c, a, self.r, q)

    def bounds(self):
        """(lo, hi) of the non-constant part L + P over the box, before the remainder (`parabola_bounds`), with
        the symbols the form is monotone in pinned first: where |a_e| > Σ_f |q_ef + q_fe| (≥ |∂P/∂ε_e| on the
        whole box) the form's maximum is on the face ε_e = sign(a_e) and its minimum on ε_e = −sign(a_e), so
        those symbols contribute exactly and only the others are bounded."""
        sym = self.q + np.swapaxes(self.q, -1, -2)
        pinned = np.abs(self.a) * (1 - 4 * self.d * U) > _abs1(sym)
        free = ~pinned
        cut = self.q * (free[..., :, None] & free[..., None, :])
        out = []
        for sign in (1.0, -1.0):
            z = np.where(pinned, sign * np.sign(self.a), 0.0)
            shift = np.einsum("...e,...e->...", self.a, z) + np.einsum("...e,...ef,...f->...", z, self.q, z)
            lin = np.where(free, self.a + np.einsum("...ef,...f->...e", sym, z), 0.0)
            lo, hi = parabola_bounds(lin, cut)
            out.append(shift + (hi if sign > 0 else lo))
        return out[1], out[0]

    def hull(self):
        """The interval over the box rounded outward (unbounded where anything is not finite)."""
        lo, hi = self.bounds()
        slack = _inflate(self.r + (self.d * self.d + 16) * 2 * U * (np.abs(self.c) + 2 * self.s + 4 * self.qs), self.d)
        lo, hi = down(down(self.c + lo) - slack), up(up(self.c + hi) + slack)
        bad = ~(np.isfinite(lo) & np.isfinite(hi))
        return Interval(np.where(bad, -np.inf, lo), np.where(bad, np.inf, hi))


def parabola_bounds(a, q):
    """(lo, hi) of Σ_e a_e·ε_e + Σ_{e,f} q_ef·ε_e·ε_f over ε ∈ [−1, 1]^d (floats, before rounding): each
    symbol's own a_e·ε + q_ee·ε² exactly (ends and vertex), the cross terms by ±Σ_{e<f}|q_ef + q_fe|."""
    diag = np.diagonal(q, axis1=-2, axis2=-1)
    ends_lo, ends_hi = np.minimum(diag - a, diag + a), np.maximum(diag - a, diag + a)
    inside = np.abs(a) < 2 * np.abs(diag)
    vertex = np.where(inside, -a * a / np.where(inside, 4 * diag, 1.0), 0.0)
    lo = np.add.reduce(np.minimum(ends_lo, np.where(inside, vertex, ends_lo)), axis=-1)
    hi = np.add.reduce(np.maximum(ends_hi, np.where(inside, vertex, ends_hi)), axis=-1)
    sym = q + np.swapaxes(q, -1, -2)
    off = 0.5 * (_abs2(sym) - _abs1(np.diagonal(sym, axis1=-2, axis2=-1)))
    return lo - off, hi + off


Affine = Quadratic
"""The name `robot_enclosures` and `robot_mismatch` build forms by (``Affine(c, a, r)``: a zero quadratic part)."""


def _elementary(x, value, slope, third):
    """f(c) + f'(c)·τ + ½f''(c)·τ² + remainder for f = sin or cos (module docstring); f'' = −f, ``third(X)``
    an Interval holding f''' over the Interval X."""
    fv, fs = value(x.c), slope(x.c)
    ev, es = ULPS * np.abs(np.spacing(fv)) + TINY, ULPS * np.abs(np.spacing(fs)) + TINY
    s, qs, d = x.s, x.qs, x.d
    t = _inflate(s + qs + x.r, d)
    m3 = third(Interval(down(x.c - t), up(x.c + t))).mag()
    half = -0.5 * fv
    a = fs[..., None] * x.a
    q = fs[..., None, None] * x.q + half[..., None, None] * (x.a[..., :, None] * x.a[..., None, :])
    tail = qs + x.r
    r = (ev + np.abs(fs) * x.r + np.abs(half) * (2 * s * tail + tail * tail) + m3 * t * t * t / 6.0
         + es * t + 0.5 * ev * t * t + 4 * U * (np.abs(fv) + np.abs(fs) * (s + qs) + np.abs(half) * s * s))
    r = np.where(np.isfinite(t), r, np.inf)
    return Quadratic(fv, a, _inflate(r, d), q)


def sin(x):
    return _elementary(x, np.sin, np.cos, lambda z: -iv.elementary.cos(z))


def cos(x):
    return _elementary(x, np.cos, lambda v: -np.sin(v), iv.elementary.sin)


QUADRATIC_OPS = Ops(sin=sin, cos=cos, const=float)
"""How `robots.tape.replay` computes on Quadratic forms."""
AFFINE_OPS = QUADRATIC_OPS


def inputs(lo, hi, axes, where, d=None):
    """Quadratic forms of the box coordinates ``axes``: `affine.inputs`' forms (the same centre, radius
    and rounding) with a zero quadratic part."""
    return [Quadratic(x.c, x.a, x.r) for x in affine.inputs(lo, hi, axes, where, d)]


def constant(x, k, d):
    """`affine.constant` with a zero quadratic part."""
    f = affine.constant(x, k, d)
    return Quadratic(f.c, f.a, f.r)


def stack(items, shape):
    """One Quadratic (K, *shape) from a flat list (row-major) of scalar forms (K,)."""
    k, d = items[0].c.shape[0], items[0].d
    c = np.stack([x.c for x in items], axis=-1).reshape((k,) + shape)
    a = np.stack([x.a for x in items], axis=-2).reshape((k,) + shape + (d,))
    q = np.stack([x.q for x in items], axis=-3).reshape((k,) + shape + (d, d))
    r = np.stack([x.r for x in items], axis=-1).reshape((k,) + shape)
    return Quadratic(c, a, r, q)


def matmul(x, y):
    """X·Y for Quadratic matrices (K, n, m) and (K, m, l) (either may be a float array)."""
    m = (x.c if isinstance(x, Quadratic) else x).shape[-1]
    total = None
    for j in range(m):
        left, right = x[:, :, j:j + 1], y[:, j:j + 1, :]
        term = left * right if isinstance(left, Quadratic) else right.scale(left)
        total = term if total is None else total + term
    return total


def matvec(x, v):
    return matmul(x, v[:, :, None])[:, :, 0]


def add_interval(x, t):
    mag = np.maximum(np.abs(t.lo), np.abs(t.hi))
    r = x.r + mag
    return Quadratic(x.c, x.a, _inflate(np.where(np.isnan(r), np.inf, r), x.d), x.q)


def columns(items):
    return Quadratic(*(np.concatenate([getattr(x, f) for x in items], axis=2) for f in ("c", "a", "r", "q")))


def transpose(x):
    return Quadratic(np.swapaxes(x.c, 1, 2), np.swapaxes(x.a, 1, 2), np.swapaxes(x.r, 1, 2), np.swapaxes(x.q, 1, 2))


def solve(m, b, terms=6):
    """X = M⁻¹·B for Quadratic matrices (K, n, n), (K, n, l): `affine.solve` on these forms with one more Neumann
    term, X' = X₀ + E·(X₀ + E·X₀) + E³·X' (the last term by intervals, third order)."""
    return solves.solve(m, b, terms, forms=sys.modules[__name__], depth=2)


def exact(x):
    """The form x without its remainder."""
    return Quadratic(x.c, x.a, np.zeros_like(x.r), x.q)


def centre_radius(w):
    """t with w's values at ε = 0 (every box's centre) within c ± t: its remainder and the rounding of c, rounded up."""
    return _inflate(w.r + 4 * U * np.abs(w.c), w.d)
