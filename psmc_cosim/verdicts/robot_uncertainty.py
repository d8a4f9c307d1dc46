"""The stated uncertainty of a robot spec's plant, as the bodies' scale factors α (`robot_enclosures`).

`Uncertainty` (the set `design.tube_bounds.Uncertainty` states): every body's mass and rotational
inertia within ±``mass`` (relative) of the plant's, and a payload of 0..``payload`` kg on the last
body with the body's own centre of mass and its inertia scaled alike (`design.tube_bounds.scaled`).
Each plant of that set is the nominal chain with body b's spatial inertia times α_b (`scale_box`):
α_b ∈ [1 − m, 1 + m], and for the last body up to 1 + m + P/m_last.

A spec states it in the header line ``psmc plant import`` writes (``# uncertainty: mass=0.1,payload=0``,
`stated_uncertainty`): the spec's own tables hold the nominal plant only. A spec without that line
is proved for its nominal plant.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from .. import intervals as iv
from ..errors import PsmcError
from ..plants import tube

_LINE = re.compile(r"^#\s*uncertainty:\s*(\S+)", re.MULTILINE)
RANGES = {"mass": tube.Allowed(0.0, 1.0, open_hi=True), "payload": tube.Allowed()}
"""What each key of the stated set may be (`design.tube_bounds.parse_uncertainty` reads the flag with them)."""
LINE_FORM = "'# uncertainty: mass=FRACTION,payload=KG' with mass in [0, 1) and payload >= 0"


class UncertaintyLineError(PsmcError):
    """A spec's ``# uncertainty:`` header line that cannot be read."""


@dataclass(frozen=True)
class Uncertainty:
    """Every body's mass and inertia within ±``mass`` (relative), a payload of 0..``payload`` kg on the
    last body (the set `design.tube_bounds.Uncertainty` states)."""
    mass: float = 0.0
    payload: float = 0.0


NOMINAL = Uncertainty()
"""No uncertainty: the nominal plant only."""


def stated_uncertainty(spec):
    """The `Uncertainty` of the spec's ``# uncertainty: mass=M,payload=P`` header line (none: the nominal
    plant); UncertaintyLineError naming the file and the line's form."""
    path = getattr(spec, "path", None)
    try:
        text = path.read_text(encoding="utf-8") if path is not None else ""
    except OSError:
        text = ""
    found = _LINE.search(text)
    if not found:
        return Uncertainty()
    return Uncertainty(**tube.parse_keyed(found.group(1), f"{path}: the header line '# uncertainty:'", RANGES, LINE_FORM,
                                          UncertaintyLineError))


def scale_box(plant, uncertainty):
    """(lo, hi) of the bodies' scale factors α (n,), or None for the nominal plant only."""
    if uncertainty.mass == 0 and uncertainty.payload == 0:
        return None
    n = plant.n
    massive = np.array([j.body.mass > 0 for j in plant.joints])
    lo = np.where(massive, 1.0 - uncertainty.mass, 1.0)
    hi = np.where(massive, 1.0 + uncertainty.mass, 1.0)
    last = plant.joints[-1].body.mass
    if last > 0:
        hi[n - 1] = iv.arith.up(hi[n - 1] + iv.arith.up(uncertainty.payload / last))
    return lo, hi
