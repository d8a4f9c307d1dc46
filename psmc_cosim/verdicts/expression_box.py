"""The box of a sympy spec's enclosures (`enclosures`): its operating range, or the slices of its tube.

Over the slices of a tube (`plants.slices.Slices`), X is the union of start boxes, each with its own u box,
as a robot's is (`robot_box`): the box gets one more coordinate, ``slice``, the last, which each start box
pins to its slice's index j (the branch and bound never cuts it), and an objective that reads u takes each
box's u box from it (`Box.rows`; a box whose slice coordinate spans [a, b], as only the split rules' probes
do, gets the hull of the u boxes of the slices round(a)..round(b)). The expressions' interval functions are
compiled over (q, q̇[, t]) and never see it: `StateFunction` drops it (`Box.drop`).

**t per slice.** Slice j holds the times t of [0, horizon] with t mod T in [e_j, e_{j+1}] (T the slices'
window, e their edges). Where an expression depends on t itself, not only on the state, that set is a union
of intervals, one per period the horizon reaches: slice j gets one start box per period p, t in
[pT + e_j, pT + e_{j+1}] ∩ [0, horizon] (widened by a few ulps, as the premise run's t mod T is a float),
each with slice j's q, q̇ and u boxes. Beyond MAX_STARTS start boxes (many periods in the horizon) every
slice's t is the hull [0, horizon] instead: sound (it holds every t of the slice), looser.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import intervals as iv
from ..errors import PsmcError
from ..intervals.arith import Interval, down, lift, total, up
from ..intervals.linalg import matvec

MAX_STARTS = 4096
"""The most start boxes over slices where t is exact per period (slices × periods); beyond, t in [0, horizon]."""


@dataclass
class Box:
    """X = [lo, hi] over ``names`` (q…, qd…, [t]), and U = operating_range.u ((n, 2) or None).

    Over slices (`sliced`): ``names`` ends with "slice", [lo, hi] is the start boxes' hull, U the hull of their
    u boxes, ``starts`` the start boxes (lo, hi), each (S, len(lo)), the last column slice j's index, and
    ``us`` slice j's u box, (count, n, 2) (None: no u box)."""
    n: int
    names: tuple
    lo: np.ndarray
    hi: np.ndarray
    u: np.ndarray | None
    has_t: bool
    starts: tuple | None = None
    us: np.ndarray | None = None
    count: int = 1

    def split(self, x):
        """{"q": [...], "qd": [...], "t": float} of a point x of X."""
        n = self.n
        out = {"q": [float(v) for v in x[:n]], "qd": [float(v) for v in x[n:2 * n]]}
        if self.has_t:
            out["t"] = float(x[2 * n])
        return out

    def start(self):
        """(lo, hi) of the branch and bound's start: the box, or the start boxes over slices ((S, d) each)."""
        return (self.lo, self.hi) if self.starts is None else self.starts

    def drop(self, lo, hi):
        """(lo, hi) of K boxes without the slice coordinate (column len(lo) - 1 of X; any columns after it,
        u's, stay); the arguments themselves without slices."""
        if self.starts is None:
            return lo, hi
        tag = len(self.lo) - 1
        lo, hi = np.atleast_2d(np.asarray(lo, float)), np.atleast_2d(np.asarray(hi, float))
        return np.delete(lo, tag, axis=1), np.delete(hi, tag, axis=1)

    def rows(self, lo, hi):
        """(lo, hi) of K boxes without the slice coordinate, and their u boxes (K, n, 2) (None without slices)."""
        if self.starts is None:
            return lo, hi, None
        lo, hi = np.atleast_2d(np.asarray(lo, float)), np.atleast_2d(np.asarray(hi, float))
        tag = len(self.lo) - 1
        first, last = (np.clip(np.rint(v[:, tag]), 0, self.count - 1).astype(int) for v in (lo, hi))
        return (*self.drop(lo, hi), None if self.us is None else slice_hulls(self.us, first, last))

    def u_of(self, x):
        """The u box (n, 2) of the point x's slice (``u`` without slices)."""
        return self.u if self.starts is None else self.rows(x, x)[2][0]

    def where(self, x):
        """The text ' in slice j' of a point x over slices, else the empty string."""
        return "" if self.starts is None else f" in slice {int(np.rint(x[len(self.lo) - 1]))}"

    def with_u(self):
        """(lo, hi) of the start with each box's u box appended ((d + n,), or (S, d + n) over slices)."""
        if self.starts is None:
            return np.concatenate([self.lo, self.u[:, 0]]), np.concatenate([self.hi, self.u[:, 1]])
        lo, hi = self.starts
        u = self.us[np.rint(lo[:, -1]).astype(int)]
        return np.concatenate([lo, u[:, :, 0]], axis=1), np.concatenate([hi, u[:, :, 1]], axis=1)

    def collapse(self, keep):
        """The start boxes (S', d) for a function of the state's axes ``keep`` (bools) alone, which reads no u:
        every other axis at the centre of its slice's first start box, and each box whose ``keep`` axes lie in
        another's removed (of equal ones the first stays): the same supremum, fewer boxes, each witness in a
        slice (measured: 48 of arm2's 64 slices hold no q2 another does not)."""
        lo, hi = self.starts
        tags = np.rint(lo[:, -1]).astype(int)
        first = np.unique(tags, return_index=True)[1]
        centre = np.empty_like(lo)
        centre[tags[first]] = 0.5 * lo[first] + 0.5 * hi[first]
        centre = centre[tags]
        keep = np.append(np.asarray(keep, bool), True)
        lo, hi = np.where(keep, lo, centre), np.where(keep, hi, centre)
        index = _outermost(lo[:, keep[:-1].nonzero()[0]], hi[:, keep[:-1].nonzero()[0]])
        return lo[index], hi[index]


def _outermost(lo, hi, chunk=256):
    """The indices, increasing, of the boxes (S, e) that lie in no other (of equal boxes, the first)."""
    count = len(lo)
    out = []
    for a in range(0, count, chunk):
        inside = np.all((lo[a:a + chunk, None] >= lo[None]) & (hi[a:a + chunk, None] <= hi[None]), axis=-1)
        same = np.all((lo[a:a + chunk, None] == lo[None]) & (hi[a:a + chunk, None] == hi[None]), axis=-1)
        rows = np.arange(a, min(a + chunk, count))[:, None]
        others = np.arange(count)[None]
        covered = inside & (others != rows) & (~same | (others < rows))
        out.extend(rows[~covered.any(axis=1), 0].tolist())
    return np.array(out, int)


def slice_hulls(us, first, last):
    """(K, n, 2): the hull of the u boxes ``us[first[k]..last[k]]`` for each k (``us[first[k]]`` where they agree)."""
    u = us[first].copy()
    for k in np.flatnonzero(last > first):
        part = us[first[k]:last[k] + 1]
        u[k] = np.stack([part[:, :, 0].min(axis=0), part[:, :, 1].max(axis=0)], axis=-1)
    return u


def time_ranges(edges, window, horizon):
    """[(j, t_lo, t_hi)]: the intervals of t in [0, horizon] with t mod window in [edges[j], edges[j + 1]], one
    per period (the module docstring), each widened by 8 ulps of horizon + window and cut to [0, horizon]."""
    edges, window, horizon = np.asarray(edges, float), float(window), float(horizon)
    periods = int(np.floor(horizon / window)) + 1
    if periods * (len(edges) - 1) > MAX_STARTS:
        return [(j, 0.0, horizon) for j in range(len(edges) - 1)]
    pad = 8 * np.spacing(horizon + window)
    out = []
    for j in range(len(edges) - 1):
        for p in range(periods):
            a, b = max(p * window + edges[j] - pad, 0.0), min(p * window + edges[j + 1] + pad, horizon)
            if a <= b:
                out.append((j, a, b))
    return out


def sliced(n, names, slices, has_t, horizon):
    """The `Box` over the slices (`plants.slices.Slices`) of q, q̇ and u, t per slice as the module docstring says
    where ``has_t`` (t over [0, ``horizon``] otherwise unused).

    Raises:
        PsmcError: the slices' arrays are not (m, n, 2).
    """
    q, qd = np.asarray(slices.q, float), np.asarray(slices.qd, float)
    m = len(q)
    if m < 1 or q.shape != (m, n, 2) or qd.shape != (m, n, 2):
        raise PsmcError(f"slices: q and qd must be arrays (m, {n}, 2) with m >= 1, got {q.shape} and {qd.shape}")
    us = None if slices.u is None else np.asarray(slices.u, float)
    if us is not None and us.shape != (m, n, 2):
        raise PsmcError(f"slices: u must be an array ({m}, {n}, 2), got {us.shape}")
    ranges = time_ranges(slices.edges, slices.window, horizon) if has_t else [(j,) for j in range(m)]
    tags = np.array([r[0] for r in ranges])
    state = np.concatenate([q, qd], axis=1)[tags]                       # (S, 2n, 2)
    if has_t:
        state = np.concatenate([state, np.array([[r[1:]] for r in ranges])], axis=1)
    start = np.concatenate([state, np.broadcast_to(tags[:, None, None].astype(float), (len(tags), 1, 2))], axis=1)
    lo, hi = start[:, :, 0].copy(), start[:, :, 1].copy()
    u = None if us is None else np.stack([us[:, :, 0].min(axis=0), us[:, :, 1].max(axis=0)], axis=-1)
    return Box(n, tuple(names) + ("slice",), lo.min(axis=0), hi.max(axis=0), u, has_t, starts=(lo, hi), us=us, count=m)


class StateFunction:
    """An `intervals.IntervalFunction` of the state called on boxes of X with the slice coordinate: it is dropped
    (`Box.drop`) before each call; ``exprs``, ``shape`` and ``symbols`` are the function's."""

    def __init__(self, fn, box):
        self.raw, self.box = fn, box
        self.exprs, self.shape, self.symbols = fn.exprs, fn.shape, fn.symbols

    def __call__(self, lo, hi):
        return self.raw(*self.box.drop(lo, hi))

    def enclose(self, lo, hi):
        return self.raw.enclose(*self.box.drop(lo, hi))

    def at(self, points):
        return self.raw.at(self.box.drop(points, points)[0])


def over_state(fn, box):
    """``fn`` itself without slices, else its `StateFunction`."""
    return fn if box.starts is None else StateFunction(fn, box)


class SlicedAffine(iv.AffineInU):
    r"""$\sup_{u \in U_k} \lvert p(x) + Q(x) u \rvert$ per component over K boxes of X over slices, each box k at
    its own slice's u box $U_k$ (`Box.rows`): the formula of `intervals.AffineInU`, with a centre and a radius per
    box. ``offset`` and ``gain`` take the boxes with the slice coordinate. ``remainders(lo, hi)`` (or None): the
    Taylor form's shares of p and Q per state axis (`enclosures.ExcessAffine`); ``shares`` then weights Q's by
    max |u| over each box's U and gives the slice axis a share of 0."""

    def __init__(self, offset, gain, box, remainders=None):
        u = box.u
        super().__init__(offset, gain, u.mean(axis=1), 0.5 * (u[:, 1] - u[:, 0]))
        self.box, self.remainders = box, remainders

    def _centres(self, lo, hi):
        u = self.box.rows(lo, hi)[2]
        return 0.5 * u[:, :, 0] + 0.5 * u[:, :, 1], 0.5 * (u[:, :, 1] - u[:, :, 0])

    def __call__(self, lo, hi):
        centre, radius = self._centres(lo, hi)
        q = lift(self.gain(lo, hi))
        p = lift(self.offset(lo, hi)) + matvec(q, centre)                  # p + Q·c_k
        r = Interval(radius[:, None, :])
        spread_hi = total(Interval(q.mag()) * r, axis=-1).hi                # Σ_j mag(Q_ij)·r_kj, up
        spread_lo = total(Interval(q.mig()) * r, axis=-1).lo                # Σ_j mig(Q_ij)·r_kj, down
        return Interval(down(p.mig() + spread_lo), up(p.mag() + spread_hi))

    def shares(self, lo, hi):
        """(K, n, d) floats: component i's share along each axis of X (the slice axis 0)."""
        centre, radius = self._centres(lo, hi)
        sp, sq = self.remainders(lo, hi)
        state = sp + np.sum(sq * (np.abs(centre) + radius)[:, None, :, None], axis=-2)
        return np.concatenate([state, np.zeros(state.shape[:-1] + (1,))], axis=-1)
