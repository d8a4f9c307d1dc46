"""A robot spec's enclosures over its operating set, and the proved reaching bounds (issue 29).

The set is the spec's box, or the union of the tube's slices (`plants.slices.Slices`), each with its own u box
(`robot_box.sliced`); the bodies' scale factors of the stated uncertainty come with it (`robot_uncertainty`).
`reaching_bounds` runs the branch and bound of W_i = sup |((C2 + J2)·d)_i| on a `robot_enclosures.RobotEnclosures`;
`proved_reaching` and `proved_reaching_on` give the import's gain rule its proved upper bounds.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from .. import intervals as iv
from ..errors import PsmcError
from .robot_box import RobotBox, sliced
from .robot_enclosures import SPLIT_SCALES, RobotEnclosures
from .robot_uncertainty import NOMINAL, scale_box, stated_uncertainty

REACHING_RTOL = 0.02    # proved_reaching stops each W_i when its bound is within 2 % of its estimate


def from_models(plant, estimate, q_box, qd_box, u_box, uncertainty=NOMINAL, spec=None, split=SPLIT_SCALES, slices=None):
    """`RobotEnclosures` of the chains ``plant`` and ``estimate`` (`robots.model.Model`s) over the box
    q_box × qd_box (each (n, 2)) [× the scale factors of ``uncertainty``: box coordinates with ``split``,
    else symbols over their whole range], u in ``u_box`` ((n, 2) or None); with ``slices``
    (`plants.slices.Slices`) over the union of the slices' boxes instead, each with its own u box
    (`robot_box.sliced`; q_box, qd_box and u_box are not used)."""
    n = plant.n
    names = tuple(f"q{i + 1}" for i in range(n)) + tuple(f"qd{i + 1}" for i in range(n))
    if slices is not None:        # the box of the slices' hull, then its slices (`over_slices`)
        q_box, qd_box = (np.stack([v[..., 0].min(axis=0), v[..., 1].max(axis=0)], axis=-1)
                         for v in (np.asarray(slices.q, float), np.asarray(slices.qd, float)))
    lo = np.concatenate([np.asarray(q_box, float)[:, 0], np.asarray(qd_box, float)[:, 0]])
    hi = np.concatenate([np.asarray(q_box, float)[:, 1], np.asarray(qd_box, float)[:, 1]])
    scales = scale_box(plant, uncertainty)
    if split and scales is not None:
        names += tuple(f"s{b + 1}" for b in range(n))
        lo, hi = np.concatenate([lo, scales[0]]), np.concatenate([hi, scales[1]])
    box = RobotBox(n, names, lo, hi, None if u_box is None else np.asarray(u_box, float), n if split and scales is not None else 0)
    spec = spec if spec is not None else SimpleNamespace(coordinates=tuple(plant.names), path=None)
    enc = RobotEnclosures(spec, plant, estimate, box, None if split else scales)
    return enc if slices is None else over_slices(enc, slices)


def over_slices(enc, slices):
    """The same chains and scale factors as ``enc`` over the union of the slices' boxes (`robot_box.sliced`)."""
    n, box = enc.n, enc.box
    width = 2 * n + box.scales
    scales = (box.lo[2 * n:width], box.hi[2 * n:width]) if box.scales else None
    return RobotEnclosures(enc.spec, enc.plant, enc.estimate, sliced(n, box.names[:width], slices, scales), enc.scales)


def build(spec, horizon=None, slices=None):
    """(RobotEnclosures, None) of a URDF spec, over its operating range (or the union of ``slices``'
    boxes, `plants.slices.Slices`) and stated uncertainty."""
    robot = spec.dynamics
    u = spec.ranges.get("u")
    enc = from_models(robot.robot, robot.robot_model, spec.ranges["q"], spec.ranges["qd"], u,
                      stated_uncertainty(spec), spec, slices=slices)
    return enc, None


def reaching_bounds(enc, c2, D, budget, rtol=REACHING_RTOL, slices=None):
    """[intervals.Bound] of W_i = sup |((C2 + J2)·d)_i| over enc's box and u box (or, with ``slices``, the
    union of the slices' boxes, each at its own u box, for enc's chains and scale factors), one per i
    (``budget`` seconds shared), each a rigorous upper bound ``bound`` and a witnessed lower ``estimate``."""
    enc = enc if slices is None else over_slices(enc, slices)
    box = enc.box
    if box.u is None:
        raise PsmcError("proved_reaching: the operating range gives no u box to bound the input over")
    w = enc.reaching_terms(c2, D)[3]
    out, n = [], enc.n
    deadline = budget
    start = box.start()
    for i in range(n):
        share = deadline / (n - i)
        b = iv.maximize((lambda j: lambda lo, hi: w(lo, hi)[:, j])(i), *start, budget=share, rtol=rtol,
                        names=box.names, split=enc.split)
        deadline = max(deadline - b.seconds, 0.05 * (n - i - 1))
        out.append(b)
    return out


def proved_reaching(spec, c2, D, budget=60.0, uncertainty=None, slices=None):
    """The proved upper bounds of W_i on a URDF spec's operating range (its tube; or the union of ``slices``'
    boxes) for every plant of its stated uncertainty (or ``uncertainty``): an array (n,) with W_i ≤ it,
    rigorously. For the import's gain rule (k_i = factor × this); `reaching_bounds` gives the estimates
    and witnesses too."""
    robot = spec.dynamics
    unc = stated_uncertainty(spec) if uncertainty is None else uncertainty
    enc = from_models(robot.robot, robot.robot_model, spec.ranges["q"], spec.ranges["qd"], spec.ranges.get("u"), unc, spec,
                      slices=slices)
    return np.array([b.bound for b in reaching_bounds(enc, c2, D, budget)])


def proved_reaching_on(plant, estimate, q_box, qd_box, u_box, c2, D, uncertainty=NOMINAL, budget=60.0, slices=None,
                       switching=None):
    """`proved_reaching` from the chains and boxes themselves (what the import has before it writes a spec;
    with ``slices`` over the union of their boxes, the boxes not used; ``switching`` = h·k: u over the u box
    + M̂(q)·Z, `switching_set`)."""
    enc = from_models(plant, estimate, q_box, qd_box, u_box, uncertainty, slices=slices)
    enc.switching = None if switching is None else np.asarray(switching, float)
    return np.array([b.bound for b in reaching_bounds(enc, c2, D, budget)])
