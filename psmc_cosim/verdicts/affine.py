"""First-order affine forms over boxes: a value as centre + linear part + remainder, rigorous in floats.

Over a box X with centre m and radius ρ (per coordinate), every x is m + ρ∘ε with ε ∈ [−1, 1]^d.
An `Affine` holds, for K boxes at once, floats ``c`` (K, *shape), ``a`` (K, *shape, d) and
``r`` ≥ 0 (K, *shape) such that for every x of box k the quantity lies in

    c[k] + Σ_e a[k, e]·ε_e + [−r[k], r[k]]      (ε the x's coordinates in the box).

The linear part keeps the correlations that interval arithmetic loses (the wrapping of a chain's
rotations: a replay of RNEA/CRBA on intervals over a box of 1/16 of the range was 30x wider than
the affine one here), and the remainder collects the second-order terms, so enclosures shrink like
the box's width squared. The rules (x = c_x + L_x + ρ_x, |L_x| ≤ S_x = Σ|a_x|, |ρ_x| ≤ r_x):

* x ± y: c_x ± c_y, a_x ± a_y, r_x + r_y;
* x·y: c_x·c_y + ½Σ_e a_xe·a_ye, c_x·a_y + c_y·a_x, and r = S_x·S_y − ½Σ_e|a_xe·a_ye| + r_x(|c_y| + S_y)
  + r_y(|c_x| + S_x) + r_x·r_y: L_x·L_y = Σ_e a_xe·a_ye·ε_e² + Σ_{e≠f} a_xe·a_yf·ε_e·ε_f with ε_e² ∈ [0, 1]
  centred at ½ (the squares of one coordinate's terms, most of a chain's second order, at half the cost);
* sin, cos: Taylor at c_x with the Lagrange remainder ½f''(ξ)·τ², |τ| ≤ t = S_x + r_x, f'' enclosed over
  [c_x − t, c_x + t] (`_elementary`);
* a linear solve M⁻¹·B (`solve`, `solves`): in the basis P of the centre's Cholesky factor, with Y the float
  inverse of the centre of N = P·M·Pᵀ and E = I − Y·N (an affine form), X₀ = Y·P·B, N⁻¹PB = X₀ + E·X₀ + E²·N⁻¹PB,
  the last term enclosed by interval arithmetic (second order, of the size of the solution); ‖Ê‖_v < 1 (Ê the
  hull of E, v the Perron weights of |Ê|) proves M nonsingular on the box.
  No inverse is formed: |M⁻¹|·|B| of an ill-conditioned M is much larger than |M⁻¹B|, and the
  remainders would carry it.

Rounding. Every float operation's error is bounded by the unit roundoff u = 2⁻⁵³ times its
result's magnitude (IEEE 754, round to nearest). Each operation adds those bounds,
2u·(|c| + the magnitudes of the products summed into c and a), to r, and every r is computed
from nonnegative terms and then multiplied by (1 + (d + 24)·2u) and increased by TINY, which
bounds the rounding of computing r itself (at most d + 12 roundings of nonnegative sums and
products) and any underflow. sin and cos of numpy are taken as accurate to ULPS ulp (as
`intervals.elementary`). A non-finite value anywhere makes r infinite or NaN: the hull is then unbounded.
"""
from __future__ import annotations

import sys

import numpy as np

from .. import intervals as iv
from ..intervals.arith import Interval, down, up
from ..intervals.elementary import ULPS
from ..robots.tape import Ops
from . import solves
from .solves import neumann_bound, perron_weights, remainder_image, scaled_inverse, weighted_norm, whitened  # noqa: F401

U = 2.0 ** -53
TINY = 1e-300


def _inflate(r, d):
    """r rounded up (module docstring); a NaN stays NaN, and `Affine.hull` makes it unbounded."""
    return r * (1.0 + (d + 24) * 2.0 * U) + TINY


def _absum(a):
    return np.add.reduce(np.abs(a), axis=-1)


class Sums:
    """x + y, y + x, x − y and y − x of a form class from its ``_add(o, sign)`` (x + sign·y) and its negation:
    the one spelling `Affine`, `quadratic.Quadratic` and `supports.Sparse` share."""
    __slots__ = ()

    def __add__(self, o):
        return self._add(o, 1.0)

    __radd__ = __add__

    def __sub__(self, o):
        return self._add(o, -1.0)

    def __rsub__(self, o):
        return (-self)._add(o, 1.0)


class Affine(Sums):
    """c + a·ε + [−r, r] over K boxes (module docstring). Callers run it under
    ``np.errstate(all="ignore")`` (`quiet`): an overflow becomes an infinite remainder."""
    __slots__ = ("c", "a", "r", "_s")

    def __init__(self, c, a, r, s=None):
        self.c, self.a, self.r, self._s = c, a, r, s

    @property
    def d(self):
        return self.a.shape[-1]

    @property
    def s(self):
        """Σ_e |a_e| (computed once)."""
        if self._s is None:
            self._s = _absum(self.a)
        return self._s

    # ------------------------------------------------------------ arithmetic
    def _add(self, o, sign):
        if isinstance(o, Affine):
            c, a = (self.c + o.c, self.a + o.a) if sign > 0 else (self.c - o.c, self.a - o.a)
            s = _absum(a)          # each a_e's rounding is at most u·|its float|: 2u·Σ|a_e| of the result bounds them all
            r = self.r + o.r + 2 * U * (np.abs(c) + s)
            return Affine(c, a, _inflate(r, self.d), s)
        else:
            c, a = self.c + sign * o, self.a
            r = self.r + 2 * U * np.abs(c)
            return Affine(c, a, _inflate(r, self.d), self._s)

    def __neg__(self):
        return Affine(-self.c, -self.a, self.r, self._s)

    def __mul__(self, o):
        if not isinstance(o, Affine):
            return self.scale(o)
        both = self.a * o.a
        same = np.add.reduce(both, axis=-1)                              # Σ_e a_xe·a_ye
        same_abs = np.add.reduce(np.abs(both, out=both), axis=-1)
        c = self.c * o.c + 0.5 * same
        a = self.c[..., None] * o.a + o.c[..., None] * self.a
        sx, sy = self.s, o.s
        tx, ty = np.abs(self.c) + sx, np.abs(o.c) + sy
        # r_x·t_y + r_y·t_x + r_x·r_y + 2u·t_x·t_y (the roundings of c and a: 2u·(|c_x c_y| + |c_x| S_y + |c_y| S_x),
        # here with 2u·S_x·S_y more), as (r_x + 2u·t_x)·t_y + r_y·(t_x + r_x)
        r = (np.maximum(sx * sy - 0.5 * same_abs, 0.0) + (self.r + 2 * U * tx) * ty + o.r * (tx + self.r)
             + (self.d + 4) * 2 * U * same_abs)
        return Affine(c, a, _inflate(r, self.d))

    __rmul__ = __mul__

    def scale(self, k):
        """k·x for floats k (broadcast against c)."""
        k = np.asarray(k, float)
        c, a = k * self.c, k[..., None] * self.a
        s = _absum(a)              # as in _add: the roundings of a within 2u·Σ|a_e| of the result
        r = np.abs(k) * self.r + 2 * U * (np.abs(c) + s)
        return Affine(c, a, _inflate(r, self.d), s)

    # ------------------------------------------------------------ views
    def __getitem__(self, index):
        index = index if isinstance(index, tuple) else (index,)
        return Affine(self.c[index], self.a[index + (slice(None),)], self.r[index],
                      None if self._s is None else self._s[index])

    def pad(self, d):
        """The same form with the linear part extended by zeros to d symbols (the trailing ones)."""
        width = [(0, 0)] * (self.a.ndim - 1) + [(0, d - self.d)]
        return Affine(self.c, np.pad(self.a, width), self.r, self._s)

    def hull(self):
        """The interval [c − S − r, c + S + r] rounded outward (unbounded where anything is not finite)."""
        t = _inflate(self.s + self.r, self.d)
        lo, hi = down(self.c - t), up(self.c + t)
        bad = ~(np.isfinite(lo) & np.isfinite(hi))
        return Interval(np.where(bad, -np.inf, lo), np.where(bad, np.inf, hi))


def quiet():
    """The floating-point state the forms are computed in: no warnings (overflow → infinite remainder)."""
    return np.errstate(all="ignore")


def _elementary(x, value, slope, curvature):
    """f(c) + f'(c)·L + remainder for f = sin or cos (``value``, ``slope`` numpy's; ``curvature(X)`` an
    Interval of f'' over the Interval X). With τ = L + ρ, |τ| ≤ t: f(c + τ) = f(c) + f'(c)·τ + ½f''(ξ)·τ²
    with ξ in [c − t, c + t], and ½f''(ξ)·τ² lies in ½t²·[min(k_lo, 0), max(k_hi, 0)] for [k_lo, k_hi] ∋ f''
    there: its midpoint moves the centre, its radius goes to the remainder (at most ½t²·max|f''|: near
    0, |sin''| = |sin| is small, and cos'' = −cos keeps its sign, so this is 2-6 times below the ½t² of
    |f''| ≤ 1)."""
    fv, fs = value(x.c), slope(x.c)
    ev, es = ULPS * np.abs(np.spacing(fv)) + TINY, ULPS * np.abs(np.spacing(fs)) + TINY
    a = fs[..., None] * x.a
    sx = x.s
    t = _inflate(sx + x.r, x.d)
    k = curvature(Interval(down(x.c - t), up(x.c + t)))
    klo, khi = np.minimum(k.lo, 0.0), np.maximum(k.hi, 0.0)
    t2 = up(t * t)
    mid, rad = 0.25 * t2 * (klo + khi), up(0.25 * t2 * (khi - klo))
    c = fv + mid
    slack = 8 * U * 0.25 * t2 * (np.abs(klo) + khi) + 2 * U * np.abs(c)        # the roundings of mid, rad and c
    r = (ev + (np.abs(fs) + es) * x.r + rad + slack + es * sx + 2 * U * (np.abs(fv) + np.abs(fs) * sx))
    r = np.where(np.isfinite(t), r, np.inf)
    return Affine(c, a, _inflate(r, x.d))


def sin(x):
    return _elementary(x, np.sin, np.cos, lambda z: -iv.elementary.sin(z))


def cos(x):
    return _elementary(x, np.cos, lambda v: -np.sin(v), lambda z: -iv.elementary.cos(z))


def reciprocal(x):
    """1/x for a scalar form whose hull excludes 0 (else an infinite remainder): with t = S + r < |c|,
    1/x = 1/c − (L + ρ)/c² + (L + ρ)²/(c²·x), so the linear part is −a/c² and the remainder at most
    r/c² + t²/(c²·(|c| − t)) (plus the roundings of 1/c and 1/c², each within 4u relative)."""
    t = _inflate(x.s + x.r, x.d)
    ac = np.abs(x.c)
    room = down(ac - t)
    inv = 1.0 / x.c
    inv2 = inv * inv
    a = -x.a * inv2[..., None]
    r = (x.r * np.abs(inv2) * (1 + 8 * U) + t * t * np.abs(inv2) / np.where(room > 0, room, np.nan) * (1 + 8 * U)
         + 8 * U * (np.abs(inv) + x.s * np.abs(inv2)))
    r = np.where(room > 0, r, np.inf)
    return Affine(inv, a, _inflate(r, x.d))


AFFINE_OPS = Ops(sin=sin, cos=cos, const=float)
"""How `robots.tape.replay` computes on Affine forms (constants stay exact doubles)."""


_SELF = sys.modules[__name__]


def symbols(lo, hi):
    """{box coordinate: symbol index} of the coordinates some box of (K, D) lo, hi is wide along
    (a coordinate every box pins to a point needs no symbol)."""
    wide = np.flatnonzero(np.any(hi > lo, axis=0))
    return {int(e): j for j, e in enumerate(wide)}


def inputs(lo, hi, axes, where, d=None):
    """Affine forms of the box coordinates ``axes`` of the (K, D) boxes lo, hi, with d symbols
    (default len(where)): coordinate e is m_e + ρ_e·ε_{where[e]} (exact m_e where e has no symbol),
    the rounding of m, ρ in r."""
    out = []
    k, d = lo.shape[0], len(where) if d is None else d
    for e in axes:
        c = 0.5 * lo[:, e] + 0.5 * hi[:, e]
        rad = 0.5 * hi[:, e] - 0.5 * lo[:, e]
        a = np.zeros((k, d))
        if e in where:
            a[:, where[e]] = rad
        r = _inflate(2 * U * (np.abs(c) + np.abs(rad)) + 2 * U * np.maximum(np.abs(lo[:, e]), np.abs(hi[:, e])), d)
        out.append(Affine(c, a, r))
    return out


def constant(x, k, d):
    """A float (or array broadcast to (K, *shape)) as an exact form with d symbols."""
    c = np.broadcast_to(np.asarray(x, float), (k,) + np.shape(x)).copy()
    return Affine(c, np.zeros(c.shape + (d,)), np.zeros(c.shape))


def stack(items, shape):
    """One Affine (K, *shape) from a flat list (row-major) of scalar Affines (K,)."""
    c = np.stack([x.c for x in items], axis=-1)
    a = np.stack([x.a for x in items], axis=-2)
    r = np.stack([x.r for x in items], axis=-1)
    k = c.shape[0]
    return Affine(c.reshape((k,) + shape), a.reshape((k,) + shape + a.shape[-1:]), r.reshape((k,) + shape))


def matmul(x, y):
    """X·Y for Affine matrices (K, n, m) and (K, m, l) (either may be a float array (K, …, …))."""
    m = (x.c if isinstance(x, Affine) else x).shape[-1]
    total = None
    for j in range(m):
        left = x[:, :, j:j + 1] if isinstance(x, Affine) else x[:, :, j:j + 1]
        right = y[:, j:j + 1, :] if isinstance(y, Affine) else y[:, j:j + 1, :]
        term = left * right if isinstance(left, Affine) else right.scale(left)
        total = term if total is None else total + term
    return total


def matvec(x, v):
    """X·v for an Affine matrix (K, n, m) and an Affine vector (K, m)."""
    return matmul(x, v[:, :, None] if isinstance(v, Affine) else v[:, :, None])[:, :, 0]


def add_interval(x, t):
    """x + t for an Interval t (its magnitude into the remainder): an enclosure of the sum."""
    mag = np.maximum(np.abs(t.lo), np.abs(t.hi))
    r = x.r + mag
    return Affine(x.c, x.a, _inflate(np.where(np.isnan(r), np.inf, r), x.d))


def columns(items):
    """One Affine matrix (K, n, l_1 + … + l_m) from Affine matrices (K, n, l_j) side by side (a solve's
    right-hand sides: `solve` bounds each column on its own, so one solve of them all gives what one
    solve each would, with M's residual E formed once)."""
    return Affine(np.concatenate([x.c for x in items], axis=2), np.concatenate([x.a for x in items], axis=2),
                  np.concatenate([x.r for x in items], axis=2))


def transpose(x):
    """The transpose of Affine matrices (K, n, m) -> (K, m, n)."""
    return Affine(np.swapaxes(x.c, 1, 2), np.swapaxes(x.a, 1, 2), np.swapaxes(x.r, 1, 2))


def solve(m, b, terms=6):
    """X = M⁻¹·B for Affine matrices M (K, n, n) and B (K, n, l): `solves.solve` on these forms (X₀ + E·X₀ and a
    second-order tail); unbounded where M is not proved nonsingular on the box."""
    return solves.solve(m, b, terms, forms=_SELF, depth=1)


def exact(x):
    """The form x without its remainder (c + a·ε exactly)."""
    return Affine(x.c, x.a, np.zeros_like(x.r), x._s)
