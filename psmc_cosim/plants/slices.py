"""The reference's tube cut in time: one box of (q, q̇, u) per slice of the window (issue 29).

The box hull of `tube` holds every state the loop visits, but also every combination of the
coordinates' extremes, which it never visits (on an arm whose joints follow one sine, the hull of
q is a cube where the tube is a thin curve along its diagonal). A verdict needs its bound only at
the states the loop is in at each time, so the set may be the union of the slices' boxes: slice j
holds the reference over t in [edges[j], edges[j + 1]] (times taken modulo ``window``), widened by
the margins. The premise run verifies that the state at each time lies in the box of its slice.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Slices:
    """The tube's boxes per slice of time.

    Attributes:
        edges: The slices' ends in time, (m + 1,), increasing, from 0 to ``window``.
        window: The span the slices repeat with [s]: t is taken modulo it.
        q: Slice j's box of q, (m, n, 2) ([..., 0] the low ends).
        qd: Slice j's box of q̇, (m, n, 2).
        u: Slice j's box of u, (m, n, 2), or None (no u box).
    """
    edges: np.ndarray
    window: float
    q: np.ndarray
    qd: np.ndarray
    u: np.ndarray | None

    @property
    def count(self) -> int:
        """The number of slices m."""
        return len(self.edges) - 1

    def index(self, t) -> np.ndarray:
        """The slice of each time ``t`` (array): the j with edges[j] <= t mod window < edges[j + 1]."""
        phase = np.mod(np.asarray(t, float), self.window)
        return np.clip(np.searchsorted(self.edges, phase, side="right") - 1, 0, self.count - 1)
