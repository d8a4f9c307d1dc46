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
* X·Y for matrices (`matmul`): Σ_j of the products' forms, the sums over j batched matrix products (one pass,
  not m products and m − 1 sums of forms);
* M⁻¹·B (`solve`): as `affine.solve` with one more Neumann term, X = X₀ + E·(X₀ + E·X₀) + E³·X, so the
  interval tail is third order.

The bound over the box (`Quadratic.hull`): the symbols the form is monotone in over the whole box
(|a_e| > Σ_f |q_ef + q_fe|) are pinned at the face where the maximum (minimum) is, which is exact; the others'
own terms a_e·ε_e + q_ee·ε_e² exactly (the range of a parabola over [−1, 1]) and their cross terms ε_e·ε_f
(e ≠ f) by Σ_{e<f}|q_ef + q_fe|. Without the pinning, the cross terms' bound is itself a second-order excess
(on sin(xy + x)·cos y + x²y it left the relative excess linear in the width, as the affine form's).

Rounding as in `affine`: each operation adds 2u times the magnitudes of the products summed into
its floats (at most 2u·T_x·T_y for a product) to r, and every r is multiplied by 1 + (d² + 24)·2u and
increased by TINY (the roundings of computing r, sums of at most d² + 12 nonnegative terms). The sums of m terms
(`matmul`, `corners.at_corners`) are bounded term by term instead, in any order of summation (a matrix product's): a term
rounded at most k times (its product and the sums on its way to the result) is off by at most γ_k = k·u/(1 − k·u)
of its magnitude (`gamma`), a zero term is exact (adding it is exact), so the rounding of an entry of c, a or q is
at most Σ_j γ_{k_j}·|term_j|; their r are multiplied by 1 + (d² + 24 + m)·2u (m more roundings in r's sums).
"""
from __future__ import annotations

import sys

import numpy as np

from .. import intervals as iv
from ..intervals.arith import Interval, down, up
from ..intervals.elementary import ULPS
from ..robots.tape import Ops
from . import affine, solves, supports
from .affine import TINY, U, Sums, quiet, symbols  # noqa: F401  (quiet, symbols: the same as affine's)


def inflate(r, d, extra=0):
    """r rounded up: times 1 + (d² + 24 + extra)·2u, plus TINY (module docstring)."""
    return r * (1.0 + (d * d + 24 + extra) * 2.0 * U) + TINY


def gamma(k):
    """γ_k = k·u/(1 − k·u), the bound of the relative error of a term rounded k times (|∏(1 + δ) − 1| with |δ| ≤ u,
    k products and sums), as the float k·u·(1 + 2k·u) ≥ γ_k (k·u < 1/4)."""
    k = np.asarray(k, float)
    return k * U * (1 + 2 * k * U)


def _abs1(a):
    return np.add.reduce(np.abs(a), axis=-1)


def _abs2(q):
    return np.add.reduce(np.abs(q).reshape(q.shape[:-2] + (-1,)), axis=-1)


class Quadratic(Sums):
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

    def like(self, c, a, r, q):
        return Quadratic(c, a, r, q)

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
            op = np.add if sign > 0 else np.subtract           # x + (−1)·y is x − y: the same floats
            c, a, q = op(self.c, o.c), op(self.a, o.a), op(self.q, o.q)
            r = self.r + o.r + 2 * U * (np.abs(c) + self.s + o.s + self.qs + o.qs)
            return Quadratic(c, a, inflate(r, self.d), q)
        c = self.c + sign * np.asarray(o, float)
        r = self.r + 2 * U * np.abs(c)
        out = Quadratic(c, np.broadcast_to(self.a, c.shape + (self.d,)), inflate(r, self.d),
                        np.broadcast_to(self.q, c.shape + (self.d, self.d)))
        out._s, out._qs = np.broadcast_to(self.s, c.shape), np.broadcast_to(self.qs, c.shape)
        return out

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
        q = np.empty(np.broadcast_shapes(self.q.shape, o.q.shape))         # (c_x·q_y + c_y·q_x) + a_x⊗a_y in place
        np.multiply(self.c[..., None, None], o.q, out=q)
        q += o.c[..., None, None] * self.q
        q += self.a[..., :, None] * o.a[..., None, :]
        r = (sx * ay + ax * sy + ax * ay + self.r * (ty + o.r) + o.r * tx + 4 * U * tx * ty)
        return Quadratic(c, a, inflate(r, self.d), q)

    __rmul__ = __mul__

    def scale(self, k):
        c, a, r, q = supports.scaled(self, k)
        return Quadratic(c, a, inflate(r, self.d), q)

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
        those symbols contribute exactly and only the others are bounded. The minimum's pinned point is the
        maximum's negated, so the sums over it are the maximum's negated (the same floats: negation is exact) and
        are formed once, as is the cross terms' bound."""
        q, a = self.q, self.a
        sym = q + np.swapaxes(q, -1, -2)
        mag = np.abs(sym)
        pinned = np.abs(a) * (1 - 4 * self.d * U) > np.add.reduce(mag, axis=-1)
        free = ~pinned
        z = np.where(pinned, np.sign(a), 0.0)
        linear, square = np.einsum("...e,...e->...", a, z), np.einsum("...e,...ef,...f->...", z, q, z)
        turn = np.einsum("...ef,...f->...e", sym, z)
        diag = np.diagonal(q, axis1=-2, axis2=-1) * free
        off = cross_bound(mag * (free[..., :, None] & free[..., None, :]))
        hi = own_bounds(np.where(free, a + turn, 0.0), diag, np.maximum) + off
        lo = own_bounds(np.where(free, a - turn, 0.0), diag, np.minimum) - off
        return -linear + square + lo, linear + square + hi

    def hull(self):
        """The interval over the box rounded outward (unbounded where anything is not finite)."""
        lo, hi = self.bounds()
        slack = inflate(self.r + (self.d * self.d + 16) * 2 * U * (np.abs(self.c) + 2 * self.s + 4 * self.qs), self.d)
        lo, hi = down(down(self.c + lo) - slack), up(up(self.c + hi) + slack)
        bad = ~(np.isfinite(lo) & np.isfinite(hi))
        return Interval(np.where(bad, -np.inf, lo), np.where(bad, np.inf, hi))


def own_bounds(a, diag, pick):
    """Σ_e of the maximum (``pick`` np.maximum) or minimum (np.minimum) of a_e·ε + diag_e·ε² over ε ∈ [−1, 1]:
    at the ends ±1 or at the vertex −a_e/(2·diag_e) where it is inside (floats, before rounding)."""
    ends = pick(diag - a, diag + a)
    inside = np.abs(a) < 2 * np.abs(diag)
    vertex = np.where(inside, -a * a / np.where(inside, 4 * diag, 1.0), 0.0)
    return np.add.reduce(pick(ends, np.where(inside, vertex, ends)), axis=-1)


def cross_bound(mag):
    """Σ_{e<f} |q_ef + q_fe| from ``mag`` = |q + qᵀ| (…, d, d) (floats)."""
    return 0.5 * (_abs2(mag) - _abs1(np.diagonal(mag, axis1=-2, axis2=-1)))


def parabola_bounds(a, q):
    """(lo, hi) of Σ_e a_e·ε_e + Σ_{e,f} q_ef·ε_e·ε_f over ε ∈ [−1, 1]^d (floats, before rounding): each
    symbol's own a_e·ε + q_ee·ε² exactly (ends and vertex), the cross terms by ±Σ_{e<f}|q_ef + q_fe|."""
    diag, off = np.diagonal(q, axis1=-2, axis2=-1), cross_bound(np.abs(q + np.swapaxes(q, -1, -2)))
    return own_bounds(a, diag, np.minimum) - off, own_bounds(a, diag, np.maximum) + off


Affine = Quadratic
"""The name `robot_enclosures` and `robot_mismatch` build forms by (``Affine(c, a, r)``: a zero quadratic part)."""


def _elementary(x, value, slope, third):
    """f(c) + f'(c)·τ + ½f''(c)·τ² + remainder for f = sin or cos (module docstring); f'' = −f, ``third(X)``
    an Interval holding f''' over the Interval X."""
    fv, fs = value(x.c), slope(x.c)
    ev, es = ULPS * np.abs(np.spacing(fv)) + TINY, ULPS * np.abs(np.spacing(fs)) + TINY
    s, qs, d = x.s, x.qs, x.d
    t = inflate(s + qs + x.r, d)
    m3 = third(Interval(down(x.c - t), up(x.c + t))).mag()
    half = -0.5 * fv
    a = fs[..., None] * x.a
    q = fs[..., None, None] * x.q + half[..., None, None] * (x.a[..., :, None] * x.a[..., None, :])
    tail = qs + x.r
    r = (ev + np.abs(fs) * x.r + np.abs(half) * (2 * s * tail + tail * tail) + m3 * t * t * t / 6.0
         + es * t + 0.5 * ev * t * t + 4 * U * (np.abs(fv) + np.abs(fs) * (s + qs) + np.abs(half) * s * s))
    r = np.where(np.isfinite(t), r, np.inf)
    return x.like(fv, a, inflate(r, d), q)


def sin(x):
    return _elementary(x, np.sin, np.cos, lambda z: -iv.elementary.cos(z))


def cos(x):
    return _elementary(x, np.cos, lambda v: -np.sin(v), iv.elementary.sin)


def _leave(x):
    if not isinstance(x, supports.Sparse):
        return x
    c, a, r, q, s, qs = supports.dense(x)
    out = Quadratic(c, a, r, q)
    out._s, out._qs = s, qs
    return out


QUADRATIC_OPS = Ops(sin=sin, cos=cos, const=float, enter=supports.enter, leave=_leave)
"""How `robots.tape.replay` computes on Quadratic forms: on their supports (`supports.Sparse`), dense at its ends."""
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
    """X·Y for Quadratic matrices (K, n, m) and (K, m, l) (either may be a float array (K, …, …)), summed over j
    at once (`products`: batched matrix products; the module docstring's rounding of a sum of m products)."""
    if not isinstance(x, Quadratic):
        return _float_times(np.asarray(x, float), y)
    if not isinstance(y, Quadratic):
        return transpose(_float_times(np.swapaxes(np.asarray(y, float), -1, -2), transpose(x)))
    return products(x, y)


def _float_times(x, y):
    """X·Y for floats X (K, n, m) and a Quadratic Y (K, m, l). An entry of c, a, q is a sum over j of the x_ij·y_jl
    with x_ij ≠ 0 (adding a zero product is exact), each rounded at most z_i times (z_i those x_ij's count), so
    Σ_j γ_{z_i}·|x_ij|·(|c| + S + A)_jl bounds their roundings (module docstring). A square X is split into its
    diagonal D and the rest O (exact), X·Y = O·Y + D·Y: O's terms rounded at most z_i times in their sum, D's once
    (the product), and the sum of the two at most u times the result's magnitude: 2u·(|c| + S + A) of the result
    (the solves' X are near I or triangular: their largest terms, and the cancellation between them, not counted
    m times)."""
    m, cols, d = *y.c.shape[-2:], y.d
    n = x.shape[-2]
    square = n == m
    diag = np.diagonal(x, axis1=-2, axis2=-1) if square else None
    rest = x - diag[..., :, None] * np.eye(m) if square else x
    c = rest @ y.c
    k, ky = c.shape[0], y.c.shape[0]
    a = (rest @ y.a.reshape(ky, m, cols * d)).reshape(k, n, cols, d)
    q = (rest @ y.q.reshape(ky, m, cols * d * d)).reshape(k, n, cols, d, d)
    charge = gamma(np.count_nonzero(rest, axis=-1)[..., None]) * np.abs(rest)
    if square:
        c, a, q = c + diag[..., None] * y.c, a + diag[..., None, None] * y.a, q + diag[..., None, None, None] * y.q
        charge = charge + gamma(1) * np.abs(diag)[..., None] * np.eye(m)
    out = Quadratic(c, a, None, q)
    r = np.abs(x) @ y.r + charge @ (np.abs(y.c) + y.s + y.qs)
    if square:
        r = r + 2 * U * (np.abs(c) + out.s + out.qs)
    out.r = inflate(r, d, m)
    return out


def products(x, y):
    """X·Y for Quadratic matrices X (K, n, m), Y (K, m, l): Σ_j of the products' forms (module docstring), the sums
    over j batched matrix products. Their remainders add, Σ_j (S_x·A_y + A_x·S_y + A_x·A_y + r_x·(T_y + r_y) + r_y·T_x).
    An entry of c is a sum of m products (each rounded at most m times), of a two such sums added (m + 1), of q
    three (m + 2: the c_x·q_y, the c_y·q_x and the a_x⊗a_y parts), so their roundings are at most
    Σ_j γ_m·|c_x||c_y| + γ_{m+1}·(|c_x|·S_y + S_x·|c_y|) + γ_{m+2}·(|c_x|·A_y + A_x·|c_y| + S_x·S_y)."""
    n, m = x.c.shape[-2:]
    cols, d = y.c.shape[-1], x.d
    c = x.c @ y.c
    k, kx, ky = c.shape[0], x.c.shape[0], y.c.shape[0]
    a = (x.c @ y.a.reshape(ky, m, cols * d)).reshape(k, n, cols, d)
    a = a + np.swapaxes(np.swapaxes(x.a, 2, 3) @ y.c[:, None], 2, 3)
    q = (x.c @ y.q.reshape(ky, m, cols * d * d)).reshape(k, n, cols, d, d)
    xq = np.moveaxis(x.q, 2, -1).reshape(kx, n, d * d, m)
    q = q + np.swapaxes(xq @ y.c[:, None], 2, 3).reshape(k, n, cols, d, d)
    outer = np.swapaxes(x.a, 2, 3).reshape(kx, n * d, m) @ y.a.reshape(ky, m, cols * d)
    q += np.swapaxes(outer.reshape(k, n, d, cols, d), 2, 3)
    sx, sy, ax, ay = x.s, y.s, x.qs, y.qs
    cx, cy = np.abs(x.c), np.abs(y.c)
    tx, ty = cx + sx + ax, cy + sy + ay
    rem = sx @ ay + ax @ (sy + ay) + x.r @ (ty + y.r) + tx @ y.r
    r = rem + gamma(m) * (cx @ cy) + gamma(m + 1) * (cx @ sy + sx @ cy) + gamma(m + 2) * (cx @ ay + ax @ cy + sx @ sy)
    return Quadratic(c, a, inflate(r, d, m), q)


def matvec(x, v):
    return matmul(x, v[:, :, None])[:, :, 0]


def add_interval(x, t):
    mag = np.maximum(np.abs(t.lo), np.abs(t.hi))
    r = x.r + mag
    return Quadratic(x.c, x.a, inflate(np.where(np.isnan(r), np.inf, r), x.d), x.q)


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


def centre_radius(c, r, d):
    """t with the values at ε = 0 (every box's centre) of a form with centre c, remainder r and d symbols within
    c ± t: its remainder and the rounding of c, rounded up."""
    return inflate(r + 4 * U * np.abs(c), d)
