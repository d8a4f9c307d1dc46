r"""The split rules of `bnb.maximize`: which axis of a box is cut in two.

Only the order of the splits depends on them, never a bound.

- ``"sensitivity"`` (the default): one weight per axis, how much g changes along it at sample points.
- ``"overshoot"``: one weight per axis, how far the upper end of a thin box (an ``overshoot_width``
  part of X along that axis, a point along the others) rises above the value at its centre,
  square-rooted (a centred form's excess grows like width²).
- ``"excess"``: per box. The objective returns, with its Interval, each box's share of its excess
  per axis, ``enclose(lo, hi) -> (Interval (K,), shares (K, d))`` (floats ≥ 0: e.g. the Taylor
  remainder $\frac12 \sum_{jk} \lvert H_{jk} \rvert \lvert\Delta_j\rvert \lvert\Delta_k\rvert$ split by rows,
  `taylor.remainder_shares`), and each box is cut along its own largest share; a box whose shares
  are all 0 (or one is not finite: its enclosure is unbounded) is cut as by ``"overshoot"``.
"""
from __future__ import annotations

import numpy as np

RULES = ("sensitivity", "overshoot", "excess")
"""The split rules `bnb.maximize` takes."""


def sensitivity(enclose, pts, lo, hi, scale, expired):
    """Axis weights: the mean |g(p + h·e_j) − g(p)|/h·width_j over sample points, over its maximum,
    floored at 1e-3 (1e-6 for an axis g did not change along at all); ones if ``expired()``."""
    h = 1e-3 * scale
    change = np.zeros(lo.size)
    base = np.asarray(enclose(pts, pts).mid(), dtype=float).reshape(len(pts))
    for j in range(lo.size):
        if expired():
            return np.ones(lo.size)
        moved = pts.copy()
        step = np.where(moved[:, j] + h[j] <= hi[j], h[j], -h[j])
        moved[:, j] += step
        diff = np.asarray(enclose(moved, moved).mid(), dtype=float).reshape(len(pts)) - base
        change[j] = np.nanmean(np.abs(diff)) / h[j] * scale[j] if np.isfinite(diff).any() else 1.0
    change = np.where(np.isfinite(change), change, 1.0)
    top = change.max()
    if not top > 0:
        return np.ones(lo.size)
    return np.where(change > 0, np.maximum(change / top, 1e-3), 1e-6)


def overshoot(enclose, pts, lo, hi, scale, expired, width):
    """Axis weights of ``"overshoot"`` (the module docstring): sqrt of the mean excess of the upper end
    over the point's lower end along each axis, over its maximum, floored at 1e-3."""
    base = np.asarray(enclose(pts, pts).lo, dtype=float).reshape(len(pts))
    excess = np.ones(lo.size)
    for j in range(lo.size):
        if expired():
            return np.ones(lo.size)
        half = np.zeros(lo.size)
        half[j] = 0.5 * width * scale[j]
        blo, bhi = np.maximum(lo, pts - half), np.minimum(hi, pts + half)
        rise = np.asarray(enclose(blo, bhi).hi, dtype=float).reshape(len(pts)) - base
        rise = rise[np.isfinite(rise)]
        excess[j] = np.mean(np.maximum(rise, 0.0)) if rise.size else np.inf
    excess = np.where(np.isfinite(excess), excess, np.max(excess[np.isfinite(excess)], initial=1.0) * 1e3)
    root = np.sqrt(excess)
    top = root.max()
    return np.maximum(root / top, 1e-3) if top > 0 else np.ones(lo.size)


def axes(blo, bhi, scale, weight, shares=None):
    """The axis to cut of each box (K,): the largest weighted scaled width, or with ``shares`` (K, d)
    the largest share among the box's splittable axes (the weighted widest where none is positive or one
    is not finite)."""
    width = (bhi - blo) / scale * weight
    axis = np.argmax(width, axis=1)
    if shares is None:
        return axis
    share = np.where(bhi > blo, shares, -np.inf)
    best = np.argmax(share, axis=1)
    rows = np.arange(len(blo))
    usable = np.all(np.isfinite(shares) | (bhi <= blo), axis=1) & (share[rows, best] > 0)
    return np.where(usable, best, axis)


def halves(blo, bhi, axis):
    """Each box cut in two at the midpoint of its ``axis``: (lower ends, upper ends) of the 2K children."""
    rows = np.arange(len(blo))
    cut = 0.5 * blo[rows, axis] + 0.5 * bhi[rows, axis]
    left_hi, right_lo = bhi.copy(), blo.copy()
    left_hi[rows, axis], right_lo[rows, axis] = cut, cut
    return np.vstack([blo, right_lo]), np.vstack([left_hi, bhi])
