r"""The reaching supremum over a robot spec's switching set (``[operating_range] switching = true``, issue 29).

With the entry, the input set of slice j is $U_j + \hat M(q) Z$, $Z = \{\lvert z_l \rvert \le h k_l\}$: the
slice's smooth torque box plus the switching's step, which moves u by $\hat M(q) z$. Over it,
$w = A d = p' + Q (u - u_c)$ with $u = v + \hat M z$, $v \in U_j$, so

$$\sup_{u} \lvert w_i \rvert = \sup_{v \in U_j} \lvert (p' + Q (v - u_c))_i \rvert + h \sum_l \lvert S_{il} \rvert k_l,
\qquad S = Q \hat M = (C_2 + J_2) M^{-1} \Delta M$$

at a point x (both parts' suprema are reached together: v and z are independent and Z is centred at 0).
`robot_enclosures.RobotEnclosures` encloses S on the same forms as Q (one more block of columns in the
plant's solve, ``M^{-1} \Delta M``), and `widen` adds its term to the enclosures of the first part: the upper
end from $\max \lvert S_{il} \rvert$ over the box, the lower from $\min \lvert S_{il} \rvert$ (valid at every
point of the box and every plant of the set, so the sum of the two lower ends stays a lower bound).

The sampled check (`plant_conditions.reaching`, the summed form) takes the same set at each sample:
$\sup_z \lvert d_j \rvert$ is `sampled_reach` above $\lvert d_j(v) \rvert$, h and k those of the check (`sampled_step`).
"""
from __future__ import annotations

import numpy as np

from .. import intervals as iv
from . import affine


def weighted_sums(s, hk):
    """Interval (K, n) holding $\\sum_l \\lvert S_{il} \\rvert h k_l$ for every S in the Interval ``s`` (K, n, n),
    ``hk`` (n,) = h·k >= 0; the float sums rounded outward (n + 4 roundings of nonnegative terms)."""
    mig, mag = s.mig(), s.mag()          # min and max of |S| over each entry's interval
    gamma = (len(hk) + 4) * 2.0 * affine.U
    hk = np.asarray(hk, float)
    upper = iv.arith.up((mag @ hk) * (1.0 + gamma) + affine.TINY)
    lower = np.maximum(iv.arith.down((mig @ hk) * (1.0 - gamma)), 0.0)
    bad = ~np.isfinite(upper)
    return iv.Interval(np.where(bad, 0.0, lower), np.where(bad, np.inf, upper))


def at_centres(s, dx):
    """The Interval (K, n, n) of an `affine.Affine` S at each box's centre: the box's symbols 0..dx−1 at 0,
    the rest (the plants' scale factors over their range) kept; other forms: their hull."""
    if not isinstance(s, affine.Affine):
        return s.hull()
    spread = np.add.reduce(np.abs(s.a[..., dx:]), axis=-1) if s.d > dx else 0.0
    t = (spread + s.r) * (1.0 + (s.d + 24) * 2.0 * affine.U) + affine.TINY     # the rounding of r (as `affine`)
    lo, hi = iv.arith.down(s.c - t), iv.arith.up(s.c + t)
    bad = ~(np.isfinite(lo) & np.isfinite(hi))
    return iv.Interval(np.where(bad, -np.inf, lo), np.where(bad, np.inf, hi))


def widen(box_w, centre_w, s, hk, dx):
    """sup_U |w_i| over each box and at its centre (Intervals (K, n), `corners.sup_over_u`) plus the switching's
    term h·Σ_l |S_il|·k_l (module docstring), S the form of Q·M̂ over the boxes, ``hk`` = h·k (n,)."""
    with affine.quiet():
        over_box = weighted_sums(s.hull(), hk)
        at_centre = weighted_sums(at_centres(s, dx), hk)
    return plus(box_w, over_box), plus(centre_w, at_centre)


def plus(a, b):
    """a + b of nonnegative bounds (Intervals), rounded outward and kept >= 0; NaN upper ends unbounded."""
    lo = np.maximum(iv.arith.down(a.lo + b.lo), 0.0)
    hi = iv.arith.up(a.hi + b.hi)
    return iv.Interval(lo, np.where(np.isnan(hi), np.inf, hi))


def sampled_step(k, step):
    """h·k (n,) of the switching set Z for the gains ``k`` checked (a k below 0 taken as 0: Z = {0}).

    Raises:
        ValueError: ``step`` is not a number h > 0.
    """
    if step is None or not float(step) > 0:
        raise ValueError(f"step: a spec with [operating_range] switching needs the step h > 0 of its set "
                         f"U + M̂(q)·Z, |z_j| <= h·k_j; got {step!r}")
    return float(step) * np.maximum(np.asarray(k, float), 0.0)


def sampled_reach(B, B_hat, hk):
    r"""How far the switching's step moves each $d_j$ at each point: $\sum_l \lvert S_{jl} \rvert h k_l$, (n, *shape).

    $d = a + (B - \hat B) u$ with $u = v + \hat M z$, $\hat M = \hat B^{-1}$ (a robot's), so $d = d(v) + S z$ with
    $S = (B - \hat B) \hat B^{-1} = B \hat B^{-1} - I$, and over $\lvert z_l \rvert \le h k_l$ (each $z_l$ at $\pm h k_l$
    by the sign of $S_{jl} d_j(v)$) $\sup_z \lvert d_j \rvert = \lvert d_j(v) \rvert + \sum_l \lvert S_{jl} \rvert h k_l$.

    Args:
        B: The plant's B at the points, (n, n, *shape).
        B_hat: The model's $\hat B$ there, (n, n, *shape).
        hk: $h k$, (n,), >= 0.

    Returns:
        The sums, (n, *shape).
    """
    n = B.shape[0]
    Bs, Hs = np.moveaxis(B, (0, 1), (-2, -1)), np.moveaxis(B_hat, (0, 1), (-2, -1))
    S = np.swapaxes(np.linalg.solve(np.swapaxes(Hs, -1, -2), np.swapaxes(Bs, -1, -2)), -1, -2) - np.eye(n)   # B·B̂⁻¹ − I
    return np.moveaxis(np.abs(S) @ np.asarray(hk, float), -1, 0)
