"""The box of a robot spec's enclosures and the matrix functions over it (`robot_enclosures`).

Over the slices of a tube (`plants.slices.Slices`), X is the union of m boxes, each with its own u box:
the box's coordinates get one more, ``slice``, which every start box pins to its index j (never split), and
an objective reads each box's u box from it (`RobotBox.rows`): a box whose slice coordinate spans
[a, b] (only the split rules' probes do) gets the hull of the u boxes of the slices round(a)..round(b), so
the enclosure holds for every index in it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import intervals as iv
from ..errors import PsmcError
from . import affine


@dataclass
class RobotBox:
    """X = [lo, hi] over ``names`` (q…, qd…), U = operating_range.u ((n, 2) or None): what
    `enclosures.Box` is for an expression spec (no t)."""
    n: int
    names: tuple
    lo: np.ndarray
    hi: np.ndarray
    u: np.ndarray | None
    scales: int = 0          # the bodies' scale factors α as coordinates after q̇ (split like the state)
    has_t: bool = False
    starts: tuple | None = None     # over slices: the m start boxes (lo, hi), each (m, len(lo)), the last coordinate j
    us: np.ndarray | None = None    # over slices: slice j's u box, (m, n, 2) (None: no u box)

    @property
    def count(self):
        """The number of slices (1 without slices)."""
        return 1 if self.starts is None else len(self.starts[0])

    def start(self):
        """(lo, hi) of the branch and bound's start: the box, or the slices' m boxes (m, d)."""
        return (self.lo, self.hi) if self.starts is None else self.starts

    def rows(self, lo, hi):
        """(lo, hi) of K boxes without the slice coordinate, and their u boxes (K, n, 2) (None without slices:
        ``u`` is every box's)."""
        lo, hi = np.atleast_2d(np.asarray(lo, float)), np.atleast_2d(np.asarray(hi, float))
        if self.starts is None:
            return lo, hi, None
        first, last = (np.clip(np.rint(v[:, -1]), 0, self.count - 1).astype(int) for v in (lo, hi))
        u = self.us[first].copy()
        for k in np.flatnonzero(last > first):
            part = self.us[first[k]:last[k] + 1]
            u[k] = np.stack([part[:, :, 0].min(axis=0), part[:, :, 1].max(axis=0)], axis=-1)
        return lo[:, :-1], hi[:, :-1], u

    def u_of(self, x):
        """The u box (n, 2) of the point x's slice (``u`` without slices)."""
        return self.u if self.starts is None else self.rows(x, x)[2][0]

    def where(self, x):
        """The text ' in slice j' of a point x over slices, else the empty string."""
        return "" if self.starts is None else f" in slice {int(np.rint(x[-1]))}"

    def split(self, x):
        """{"q": [...], "qd": [...][, "scale": [...]]} of a point x of X."""
        n = self.n
        out = {"q": [float(v) for v in x[:n]], "qd": [float(v) for v in x[n:2 * n]]}
        if self.scales:
            out["scale"] = [float(v) for v in x[2 * n:2 * n + self.scales]]
        return out


class MatrixFunction:
    """``fn(lo, hi)``: the Interval hull of a matrix's Affine form over boxes; ``fn.affine(lo, hi)``: the form
    (what `affine_definite` takes); ``floor``: the least eigenvalue of every plant of the set is at least
    ``floor`` times that of this matrix (`RobotEnclosures.nominal_plant_form`)."""

    def __init__(self, form, floor=1.0):
        self.affine, self.floor = form, floor

    def __call__(self, lo, hi):
        with affine.quiet():
            return self.affine(lo, hi).hull()


def as_form(x, k, d, forms=affine):
    """A replay's output as a form of ``forms`` (`affine` or `quadratic`) over K boxes (a recorded constant is exact)."""
    return x if isinstance(x, forms.Affine) else forms.constant(x, k, d)


def sliced(n, names, slices, scales=None):
    """The `RobotBox` over the slices (`plants.slices.Slices`) of q and q̇, each with the scale factors'
    whole range (``scales`` (lo, hi) of α, or None: no scale coordinates) and the slice coordinate j."""
    q, qd = np.asarray(slices.q, float), np.asarray(slices.qd, float)
    m = len(q)
    if q.shape != (m, n, 2) or qd.shape != (m, n, 2) or m < 1:
        raise PsmcError(f"slices: q and qd must be arrays (m, {n}, 2) with m >= 1, got {q.shape} and {qd.shape}")
    parts = [q, qd] + ([np.broadcast_to(np.stack(scales, axis=-1), (m, n, 2))] if scales is not None else [])
    parts.append(np.broadcast_to(np.arange(m, dtype=float)[:, None, None], (m, 1, 2)))
    start = np.concatenate(parts, axis=1)
    lo, hi = start[:, :, 0].copy(), start[:, :, 1].copy()
    us = None if slices.u is None else np.asarray(slices.u, float)
    if us is not None and us.shape != (m, n, 2):
        raise PsmcError(f"slices: u must be an array ({m}, {n}, 2), got {us.shape}")
    u = None if us is None else np.stack([us[:, :, 0].min(axis=0), us[:, :, 1].max(axis=0)], axis=-1)
    return RobotBox(n, tuple(names) + ("slice",), lo.min(axis=0), hi.max(axis=0), u, 0 if scales is None else n,
                    starts=(lo, hi), us=us)


def per_u_box(corners, p, q, u, dx):
    """(sup_U |w_i| over each box, the same at its centre) as `corners.sup_over_u` (``corners``, or the
    quadratic forms' own) with ``at_centres``, each box k at its own u box u[k] ((K, n, 2), centred): one call
    per distinct u box, the same floats as a call over those boxes alone; u (n, 2): one call, every box at it."""
    if u.ndim == 2:
        return corners(p, q, u, dx, at_centres=True)
    out = [np.empty(p.c.shape) for _ in range(4)]
    for rows, one in u_groups(u):
        box_w, centre_w = corners(p[rows], q[rows], one, dx, at_centres=True)
        for x, v in zip(out, (box_w.lo, box_w.hi, centre_w.lo, centre_w.hi)):
            x[rows] = v
    return iv.Interval(out[0], out[1]), iv.Interval(out[2], out[3])


def u_groups(u):
    """[(rows, u box (n, 2))]: the indices of K boxes grouped by their distinct u box (``u`` (K, n, 2)), in the
    order of `numpy.unique`."""
    keys, inverse = np.unique(u.reshape(len(u), -1), axis=0, return_inverse=True)
    inverse = np.asarray(inverse).reshape(-1)
    groups = [np.flatnonzero(inverse == g) for g in range(len(keys))]
    return [(rows, u[rows[0]]) for rows in groups]
