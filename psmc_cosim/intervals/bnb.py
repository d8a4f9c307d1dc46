r"""Branch and bound: a rigorous upper bound of $\sup_X g$ and a witnessed lower estimate.

``maximize(enclose, lo, hi)`` takes ``enclose(lo, hi) -> Interval (K,)``: for K boxes, an interval
holding g's values on each box (rigorous; `IntervalFunction.enclose` and `problems` make them).
On a point box [p, p] its lower end is a rigorous lower bound of g(p).

$$U = \max_{B \text{ live}} \mathrm{hi}(\mathrm{enclose}(B)) \ \ge\ \sup_X g
  \ \ge\ L = \max_{p \text{ tried}} \mathrm{lo}(\mathrm{enclose}([p, p]))$$

1. Lower estimate: the centre and ``samples`` uniform points, then a local maximization
   (L-BFGS-B within X, gradient by central differences in one vectorized call) from the best
   three, all within a fifth of the budget; every value kept is a point enclosure's lower end,
   so $L \le \sup g$ is rigorous too.
2. Loop: take the ``batch`` live boxes with the largest upper ends, split each at the midpoint
   of its widest axis, widths scaled by X's and weighted by g's sampled sensitivity along each
   axis (an axis g does not depend on is split last), enclose the children, try their centres.
   Boxes whose upper end is $\le L$ cannot hold a larger value and are pruned (their largest upper
   end is still kept in U, so U is an enclosure even if L were not). With ``split="overshoot"``
   the axis weights measure the enclosure instead of g: how far the upper end of a thin box
   (an ``overshoot_width`` part of X along one axis, default ``OVERSHOOT_WIDTH``, a point along the others) rises above the
   value at its centre, square-rooted (a centred form's excess grows like $\mathrm{width}^2$). An axis along
   which g is flat but its enclosure is loose (the dependency of factors that cancel) is then
   split first, where the default splits it last. With ``split="excess"`` the objective reports
   each box's share of its excess per axis and each box is cut along its own largest (`splits`).
3. Stop when $U - L \le \mathrm{rtol} \cdot \max(\lvert U \rvert, \lvert L \rvert) + \mathrm{atol}$
   ("tolerance"), when a ``threshold`` is decided
   ($U <$ threshold or $L \ge$ threshold: "threshold"), when ``budget`` seconds are spent ("budget"; CPU
   seconds of the calling thread, `clock`, so that other processes on a loaded machine do not change
   what a budget decides), at ``max_boxes`` live boxes ("box limit"), or when only point boxes are
   left ("resolution"). U is an enclosure whichever way it stops.

`minimize` is the same on $-g$. The result, `Bound`, carries its `verdict(threshold)`.

Several start boxes (``lo``, ``hi`` of shape (m, d)): X is their union (the slices of a tube, which may
overlap). Each is a live box from the start, the first lower estimate takes every box's centre and
samples each of them (round robin), the local maximization stays within the box its point came from, and
every witness lies in a start box. The axis scale is the largest width of the start boxes along each
axis, so an axis every start box pins to a point (a tag the objective reads, say) is never cut; the
split rules' probes see the union's hull. One start box ((d,), or (1, d)) is the single-box search,
the same floats.
"""
from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.optimize

from ..errors import ParameterError, check_number
from . import splits
from .bound import Bound
from .arith import box

if TYPE_CHECKING:
    from collections.abc import Callable

    from numpy.typing import ArrayLike

    from .arith import Interval

    Enclosure = Callable[[np.ndarray, np.ndarray], Interval]

clock = time.thread_time
"""The budget's clock: the calling thread's CPU seconds (a wall clock would give a loaded machine
fewer boxes in the same budget, so the same spec could be proved on one run and not on the next)."""

BATCH = 512
"""The default ``batch``: the live boxes with the largest upper ends split per round."""
SAMPLES = 1024
"""The default ``samples``: the uniform points of the first lower estimate."""
OVERSHOOT_WIDTH = 0.02
"""``split="overshoot"``: the thin boxes' width along the measured axis, a part of X's."""
OVERSHOOT_POINTS = 64
"""``split="overshoot"``: the sample points at which each axis's excess is measured."""


def _point_values(enclose, points):
    return np.asarray(enclose(points, points).lo, dtype=float).reshape(len(points))


def _local(enclose, x0, lo, hi, deadline):
    """L-BFGS-B from x0 on the point enclosures' midpoints; gradient by one batch of central differences."""
    width = np.where(hi > lo, hi - lo, 1.0)
    free = hi > lo

    def fun(x):
        if clock() > deadline:
            raise TimeoutError
        h = 1e-7 * width
        pts = np.vstack([x, x + np.diag(h)[free], x - np.diag(h)[free]])
        pts = np.clip(pts, lo, hi)
        e = enclose(pts, pts)
        v = np.asarray(e.mid(), dtype=float).reshape(len(pts))
        grad = np.zeros_like(x)
        k = int(free.sum())
        grad[free] = (v[1:k + 1] - v[k + 1:]) / np.maximum(pts[1:k + 1, free].diagonal() - pts[k + 1:, free].diagonal(), 1e-300)
        return -v[0], -grad

    try:
        res = scipy.optimize.minimize(fun, x0, jac=True, method="L-BFGS-B", bounds=list(zip(lo, hi)),
                                      options={"maxiter": 60})
        return np.clip(res.x, lo, hi)
    except (TimeoutError, ValueError, FloatingPointError):
        return x0


class _Search:
    """The state of one maximization: live boxes, the best point, the counters."""

    def __init__(self, enclose, lo, hi, seed, split="sensitivity", overshoot_width=OVERSHOOT_WIDTH):
        self.starts = None                  # several start boxes (m, d): lo, hi their hull, scale their widest
        if lo.ndim == 2:
            self.starts = lo, hi
            width = (hi - lo).max(axis=0)
            lo, hi = lo.min(axis=0), hi.max(axis=0)
        self.raw, self.lo, self.hi, self.split_rule = enclose, lo, hi, split
        self.overshoot_width = overshoot_width
        self.last_shares, self.shares = None, None     # split="excess": of the last call, of the live boxes
        self.scale = np.where(hi > lo, hi - lo, 1.0) if self.starts is None else np.where(width > 0, width, 1.0)
        self.weight = np.ones(lo.size)
        self.rng = np.random.default_rng(seed)
        self.best, self.witness = -np.inf, 0.5 * lo + 0.5 * hi
        self.boxes, self.pruned_upper = 0, -np.inf

    def enclose(self, lo, hi):
        """The objective's Interval; with split="excess" its shares are kept in ``last_shares``."""
        out = self.raw(lo, hi)
        if self.split_rule != "excess":
            return out
        value, shares = out
        self.last_shares = np.asarray(shares, dtype=float).reshape(len(lo), self.lo.size)
        return value

    def offer(self, points):
        values = _point_values(self.enclose, points)
        values = np.where(np.isnan(values), -np.inf, values)
        i = int(np.argmax(values))
        if values[i] > self.best:
            self.best, self.witness = float(values[i]), points[i].copy()
        return values

    def start(self, samples, deadline, batch):
        """The centre, then ``samples`` uniform points (in chunks, until ``deadline``), the axis
        weights, a local maximization from the best three, and the root box's enclosure."""
        d = self.lo.size
        if self.starts is None:
            pts = np.vstack([0.5 * self.lo + 0.5 * self.hi, self.lo + self.rng.random((samples, d)) * (self.hi - self.lo)])
            owner, first = np.zeros(len(pts), int), 1
            slo, shi = self.lo[None], self.hi[None]
        else:
            pts, owner = self.points(samples)
            slo, shi = self.starts
            first = len(slo)
        values = self.offer(pts[:first])
        for k in range(first, len(pts), batch):
            if clock() > deadline:
                pts = pts[:k]
                break
            values = np.concatenate([values, self.offer(pts[k:k + batch])])
        def expired():
            return clock() > deadline
        if self.split_rule in ("overshoot", "excess") and not expired():     # excess: where a box's shares are not finite
            self.weight = splits.overshoot(self.enclose, pts[:OVERSHOOT_POINTS], self.lo, self.hi, self.scale, expired,
                                           self.overshoot_width)
        elif self.split_rule == "sensitivity" and not expired():
            self.weight = splits.sensitivity(self.enclose, pts[:128], self.lo, self.hi, self.scale, expired)
        for i in np.argsort(values)[::-1][:3]:
            if clock() > deadline:
                break
            j = owner[i]
            self.offer(_local(self.enclose, pts[i], slo[j], shi[j], deadline)[None])
        up = np.asarray(self.enclose(slo, shi).hi, dtype=float).reshape(len(slo))
        self.shares = self.last_shares
        self.boxes = len(slo)
        return slo.copy(), shi.copy(), np.where(np.isnan(up), np.inf, up)

    def points(self, samples):
        """Several start boxes: (their centres, then ``samples`` uniform points dealt to the boxes in turn;
        the start box of each point)."""
        slo, shi = self.starts
        m = len(slo)
        owner = np.concatenate([np.arange(m), np.arange(samples) % m])
        inside = slo[owner[m:]] + self.rng.random((samples, self.lo.size)) * (shi - slo)[owner[m:]]
        return np.vstack([0.5 * slo + 0.5 * shi, np.minimum(inside, shi[owner[m:]])]), owner

    def split(self, blo, bhi, rows):
        """The live boxes ``rows`` each cut in two along the axis `splits.axes` picks."""
        shares = None if self.shares is None else self.shares[rows]
        return splits.halves(blo, bhi, splits.axes(blo, bhi, self.scale, self.weight, shares))


def _check(lo, hi, budget, rtol, atol, batch, samples, split="sensitivity", overshoot_width=OVERSHOOT_WIDTH):
    if split not in splits.RULES:
        raise ParameterError(f"split must be one of {', '.join(map(repr, splits.RULES))}, got {split!r}")
    if not 0 < check_number("overshoot_width", overshoot_width, minimum=0) <= 1:
        raise ParameterError(f"overshoot_width must be a number in (0, 1], got {overshoot_width!r}")
    lo, hi = box(lo, hi, "box")
    if lo.ndim == 2 and len(lo) == 1:
        lo, hi = lo[0], hi[0]                          # one start box: the single-box search
    if lo.ndim not in (1, 2) or lo.size == 0:
        raise ParameterError(f"box: bounds must be arrays (d,) or (m, d) of at least one coordinate, got shape {lo.shape}")
    check_number("budget", budget, minimum=0)
    check_number("rtol", rtol, minimum=0, strict=False)
    check_number("atol", atol, minimum=0, strict=False)
    for name, v in (("batch", batch), ("samples", samples)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ParameterError(f"{name} must be an integer >= 1, got {v!r}")
    return lo, hi


def maximize(enclose: Enclosure, lo: ArrayLike, hi: ArrayLike, *, budget: float = 10.0, rtol: float = 1e-3,
             atol: float = 0.0, threshold: float | None = None, batch: int = BATCH, samples: int = SAMPLES,
             max_boxes: int = 2_000_000, seed: int = 0, names: tuple = (), split: str = "sensitivity",
             overshoot_width: float = OVERSHOOT_WIDTH) -> Bound:
    r"""sup over the box [lo, hi] (or the union of m boxes) of the scalar g enclosed by ``enclose`` (the
    module docstring says how).

    Args:
        enclose: ``enclose(lo, hi) -> Interval (K,)``, g's values on K boxes (rigorous).
        lo: The box's lower ends, (d,); or (m, d), the lower ends of m start boxes, X their union.
        hi: Its upper ends, of lo's shape.
        budget: CPU seconds (`clock`) to spend, $> 0$.
        rtol: The relative gap at which to stop.
        atol: The absolute gap at which to stop.
        threshold: Stop once it is decided (sup below it, or a point at or above it); None: no threshold.
        batch: The live boxes split per round, $\ge 1$.
        samples: The uniform points of the first lower estimate, $\ge 1$.
        max_boxes: The live boxes at which to stop.
        seed: The sampling's random seed.
        names: The coordinates' names, for `Bound.point`.
        split: The split rule (`splits`): "sensitivity" (of g, the default), "overshoot" (of the enclosure),
            or "excess" (per box: ``enclose`` returns ``(Interval (K,), shares (K, d))``, each box cut
            along its largest share of its excess).
        overshoot_width: ``split="overshoot"``: the thin boxes' width, a part of X's, in (0, 1]
            (a second-order form's excess shows on wider boxes: 0.25 suits `jets.taylor_centred`).

    Returns:
        The `Bound`, sense "sup".
    """
    t0 = clock()
    lo, hi = _check(lo, hi, budget, rtol, atol, batch, samples, split, overshoot_width)
    deadline = t0 + float(budget)
    with np.errstate(all="ignore"):
        search = _Search(enclose, lo, hi, seed, split, overshoot_width)
        return _run(search, t0, deadline, threshold, rtol, atol, batch, samples, max_boxes, names)


def _run(s, t0, deadline, threshold, rtol, atol, batch, samples, max_boxes, names):
    """The loop of `maximize` (its docstring)."""
    blo, bhi, bup = s.start(samples, t0 + 0.2 * (deadline - t0), batch)
    reason = "budget"
    while True:
        live_up = bup.max() if len(bup) else -np.inf
        upper = max(live_up, s.pruned_upper)
        if threshold is not None and (upper < threshold or s.best >= threshold):
            reason = "threshold"
            break
        if not len(bup) or (np.isfinite(upper) and upper - s.best <= rtol * max(abs(upper), abs(s.best)) + atol):
            reason = "tolerance"
            break
        if clock() > deadline:
            break
        if len(bup) > max_boxes:
            reason = "box limit"
            break
        stepped = _step(s, blo, bhi, bup, batch)
        if stepped is None:               # only point boxes left: their enclosures are final
            reason = "resolution"
            break
        blo, bhi, bup = stepped
    return Bound("sup", float(max(upper, s.best)), s.best, s.witness, s.boxes, clock() - t0, reason, tuple(names))


def _step(s, blo, bhi, bup, batch):
    """One round: split the ``batch`` boxes with the largest upper ends, enclose the children, prune
    (None when no box can be split)."""
    splittable = np.any(bhi > blo, axis=1)
    order = np.argsort(np.where(splittable, -bup, np.inf))
    take = order[:min(batch, int(splittable.sum()))]
    if not take.size:
        return None
    keep = np.ones(len(bup), dtype=bool)
    keep[take] = False
    clo, chi = s.split(blo[take], bhi[take], take)
    cup = np.asarray(s.enclose(clo, chi).hi, dtype=float).reshape(len(clo))
    cup = np.where(np.isnan(cup), np.inf, cup)
    if s.shares is not None:
        s.shares = np.vstack([s.shares[keep], s.last_shares])
    s.boxes += len(clo)
    s.offer(0.5 * clo + 0.5 * chi)
    blo, bhi, bup = np.vstack([blo[keep], clo]), np.vstack([bhi[keep], chi]), np.concatenate([bup[keep], cup])
    dead = bup <= s.best
    if dead.any():
        s.pruned_upper = max(s.pruned_upper, float(bup[dead].max()))
        blo, bhi, bup = blo[~dead], bhi[~dead], bup[~dead]
        if s.shares is not None:
            s.shares = s.shares[~dead]
    return blo, bhi, bup


def minimize(enclose: Enclosure, lo: ArrayLike, hi: ArrayLike, *, threshold: float | None = None, **options: Any) -> Bound:
    r"""$\inf g$ over [lo, hi] (or the union of m boxes): `maximize` of $-g$.

    Args:
        enclose: ``enclose(lo, hi) -> Interval (K,)``, g's values on K boxes (rigorous).
        lo: The box's lower ends, (d,); or (m, d): m start boxes, X their union.
        hi: Its upper ends, of lo's shape.
        threshold: Stop once it is decided (inf above it, or a point at or below it); None: no threshold.
        **options: `maximize`'s other keywords.

    Returns:
        The `Bound`, sense "inf" ($\inf g \ge$ bound).
    """
    def negated(a, b):
        out = enclose(a, b)
        return (-out[0], out[1]) if isinstance(out, tuple) else -out

    r = maximize(negated, lo, hi, threshold=None if threshold is None else -threshold, **options)
    return Bound("inf", -r.bound, -r.estimate, r.witness, r.boxes, r.seconds, r.reason, r.names)
