"""The box of a robot spec's enclosures and the matrix functions over it (`robot_enclosures`)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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
