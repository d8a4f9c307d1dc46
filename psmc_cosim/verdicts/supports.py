"""Second-order forms on the symbols they depend on: the scalar forms of a replay (`quadratic.QUADRATIC_OPS`).

A replay of a chain's recording (`robots.tape.replay`) computes on scalar forms (K,) most of which depend on a few
of the d symbols (sin q_j on q_j's alone, a link's velocity on the joints before it), and a form on s of them needs
s² of the d² floats of a quadratic part. A `Sparse` form holds the floats of `quadratic.Quadratic` on its support
only, c (K,), a (K, s), q (K, s, s) and r (K,) over the symbols ``support`` (s of them, ascending; the others'
coefficients are zero) of ``dim``. The operations are `quadratic.Quadratic`'s on the union of the operands' supports:
the same floats for every coefficient and the same remainder rule with the same d (``dim``), except that Σ|a| and
Σ|q| are summed over the support (the zeros left out, which can change their last bits). `enter` and `leave` convert
at the replay's ends.
"""
from __future__ import annotations

import numpy as np

from .affine import TINY, U, Sums

_UNIONS = {}


def inflate(r, d):
    """`quadratic.inflate` (the same factor for the same d)."""
    return r * (1.0 + (d * d + 24) * 2.0 * U) + TINY


def _union(a, b):
    """(the sorted union of the supports a and b, a's and b's positions in it), computed once per pair."""
    key = (a, b)
    if key not in _UNIONS:
        both = tuple(sorted(set(a) | set(b)))
        place = {e: j for j, e in enumerate(both)}
        _UNIONS[key] = (both, np.array([place[e] for e in a], int), np.array([place[e] for e in b], int))
    return _UNIONS[key]


def _embed(x, support, where):
    """x's a and q on the larger ``support`` (x's symbols at positions ``where``), zeros elsewhere."""
    if len(where) == len(support):
        return x.a, x.q
    k, s = x.c.shape[0], len(support)
    a, q = np.zeros((k, s)), np.zeros((k, s, s))
    a[:, where] = x.a
    q[:, where[:, None], where[None, :]] = x.q
    return a, q


class Sparse(Sums):
    """c + a·ε_support + ε_supportᵀ q ε_support + [−r, r] over K boxes (module docstring)."""
    __slots__ = ("c", "a", "q", "r", "support", "dim", "_s", "_qs")

    def __init__(self, c, a, r, q, support, dim):
        self.c, self.a, self.r, self.q, self.support, self.dim = c, a, r, q, support, dim
        self._s = self._qs = None

    @property
    def d(self):
        return self.dim

    @property
    def s(self):
        if self._s is None:
            self._s = np.add.reduce(np.abs(self.a), axis=-1)
        return self._s

    @property
    def qs(self):
        if self._qs is None:
            self._qs = np.add.reduce(np.abs(self.q).reshape(self.q.shape[:-2] + (-1,)), axis=-1)
        return self._qs

    def like(self, c, a, r, q):
        return Sparse(c, a, r, q, self.support, self.dim)

    def _pair(self, o):
        if o.dim != self.dim:
            raise ValueError(f"supports: forms over {self.dim} and {o.dim} symbols")
        support, mine, theirs = _union(self.support, o.support)
        return support, _embed(self, support, mine), _embed(o, support, theirs)

    def _add(self, o, sign):
        op = np.add if sign > 0 else np.subtract
        if isinstance(o, Sparse):
            support, (ax, qx), (ay, qy) = self._pair(o)
            c = op(self.c, o.c)
            r = self.r + o.r + 2 * U * (np.abs(c) + self.s + o.s + self.qs + o.qs)
            return Sparse(c, op(ax, ay), inflate(r, self.dim), op(qx, qy), support, self.dim)
        c = op(self.c, np.asarray(o, float))
        out = self.like(c, self.a, inflate(self.r + 2 * U * np.abs(c), self.dim), self.q)
        out._s, out._qs = self._s, self._qs
        return out

    def __neg__(self):
        out = self.like(-self.c, -self.a, self.r, -self.q)
        out._s, out._qs = self._s, self._qs
        return out

    def __mul__(self, o):
        if not isinstance(o, Sparse):
            return self.scale(o)
        support, (ax, qx), (ay, qy) = self._pair(o)
        sx, sy, tx_q, ty_q = self.s, o.s, self.qs, o.qs
        tx, ty = np.abs(self.c) + sx + tx_q, np.abs(o.c) + sy + ty_q
        a = self.c[..., None] * ay + o.c[..., None] * ax
        q = self.c[..., None, None] * qy                       # (c_x·q_y + c_y·q_x) + a_x⊗a_y, as `Quadratic`
        q += o.c[..., None, None] * qx
        q += ax[..., :, None] * ay[..., None, :]
        r = (sx * ty_q + tx_q * sy + tx_q * ty_q + self.r * (ty + o.r) + o.r * tx + 4 * U * tx * ty)
        return Sparse(self.c * o.c, a, inflate(r, self.dim), q, support, self.dim)

    __rmul__ = __mul__

    def scale(self, k):
        c, a, r, q = scaled(self, k)
        return self.like(c, a, inflate(r, self.dim), q)


def scaled(x, k):
    """(c, a, r, q) of k·x for a second-order form x (`quadratic.Quadratic` or `Sparse`) and floats k, r not yet
    inflated: each float's rounding is at most u times its magnitude, 2u·(|k·c| + |k|·(Σ|a| + Σ|q|)) for them all."""
    k = np.asarray(k, float)
    c, a, q = k * x.c, k[..., None] * x.a, k[..., None, None] * x.q
    mag = np.abs(k)
    return c, a, mag * x.r + 2 * U * (np.abs(c) + mag * (x.s + x.qs)), q


def enter(x):
    """A scalar `quadratic.Quadratic` (K,) as a `Sparse` form on the symbols with a nonzero coefficient in some box
    (anything else, a float, unchanged)."""
    if not hasattr(x, "q") or np.ndim(x.c) != 1:
        return x
    used = np.any(x.a != 0, axis=0) | np.any(x.q != 0, axis=1).any(axis=0) | np.any(x.q != 0, axis=2).any(axis=0)
    support = np.flatnonzero(used)
    return Sparse(x.c, x.a[:, support], x.r, x.q[:, support[:, None], support[None, :]],
                  tuple(int(e) for e in support), x.a.shape[-1])


def dense(x):
    """(c, a, r, q, Σ|a|, Σ|q|) of a `Sparse` form on all its ``dim`` symbols (zeros off its support)."""
    k, d = x.c.shape[0], x.dim
    where = np.array(x.support, int)
    a, q = np.zeros((k, d)), np.zeros((k, d, d))
    a[:, where] = x.a
    q[:, where[:, None], where[None, :]] = x.q
    return x.c, a, x.r, q, x.s, x.qs
