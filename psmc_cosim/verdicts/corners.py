"""sup over the u box of |w_i| for w = p + Q·u with p, Q `affine.Affine` (or `quadratic.Quadratic`) forms over boxes
(`robot_enclosures`).

|w_i| is convex in u, so its supremum over the box is at one of its 2^m corners; at each corner the
affine forms of p and Q are combined before taking magnitudes (their correlations kept), so u is
never branched on (d is affine in u).
"""
from __future__ import annotations

import numpy as np

from .. import intervals as iv
from . import affine, quadratic


def vertices(u_box):
    """The 2^m corners of the u box (m, 2), (2^m, m)."""
    m = len(u_box)
    bits = (np.arange(2 ** m)[:, None] >> np.arange(m)[None, :]) & 1
    return np.where(bits == 1, u_box[:, 1], u_box[:, 0])


def corner_terms(p, q, u_box, dx):
    """The parts of w = p + Q·v at each corner v of the u box (K, V, n): |centre|, the spread of the
    linear part over the box's symbols (0..dx−1) and over the α's (the rest), the remainder with the float
    sums' rounding, and γ (`sup_over_u`)."""
    v = vertices(np.asarray(u_box, float))                          # (V, m)
    d, m = p.d, len(u_box)
    gamma = (m + d + 32) * 2.0 * affine.U
    centre = p.c[:, None, :] + np.einsum("kij,vj->kvi", q.c, v)     # (K, V, n)
    linear = p.a[:, None] + np.einsum("kije,vj->kvie", q.a, v)      # (K, V, n, d)
    rem = p.r[:, None, :] + np.einsum("kij,vj->kvi", q.r, np.abs(v))
    scale = (np.abs(p.c)[:, None] + np.einsum("kij,vj->kvi", np.abs(q.c), np.abs(v))
             + p.s[:, None] + np.einsum("kij,vj->kvi", q.s, np.abs(v)))
    rem = rem + gamma * scale + affine.TINY
    spread_x = np.add.reduce(np.abs(linear[..., :dx]), axis=-1)
    spread_a = np.add.reduce(np.abs(linear[..., dx:]), axis=-1)
    return np.abs(centre), spread_x, spread_a, rem, gamma


def sup_over_u(p, q, u_box, dx, at_centres=False):
    """Interval (K, n) holding g_i(x) = sup over u in the u box (and the plants α) of |(p + Q·u)_i| for
    the x of each box, the forms' symbols 0..dx−1 the box's coordinates and the rest the α's; with
    ``at_centres`` also the Interval (K, n) holding g_i at each box's centre.

    |w_i| is convex in u, so its sup over the box is at a corner v: for each corner the affine form
    w = (p_c + Q_c·v) + (p_a + Q_a·v)·ε + [−(p_r + Q_r·|v|), +…] gives sup_ε |w_i| ≤ |centre| + Σ|linear|
    + remainder (the linear parts of p and Q combined before taking magnitudes: their correlations
    kept). From below, g_i(x) ≥ |w_i| at the corner α = α_c ± r_α whose signs agree with the centre:
    |centre| + Σ_α|linear| − Σ_x|linear| − remainder, for every x of the box (at a point: the point's value).
    At the box's centre the box's symbols are 0 (ε = 0: the centre is the forms' expansion point m, the
    same floats), so g_i there lies within |centre| + Σ_α|linear| ± remainder, without the spread over the
    box (the point enclosure of the centre, for free). The float sums' rounding is bounded by
    γ·(the magnitudes summed), γ = (m + d + 32)·2u.
    """
    if isinstance(p, quadratic.Quadratic):
        upper, lower, upper_c, lower_c = (x.max(axis=1) for x in corner_bounds(p, q, u_box, dx, prune=True))
        out = _nonnegative(lower, upper)
        return (out, _nonnegative(lower_c, upper_c)) if at_centres else out
    centre, spread_x, spread_a, rem, gamma = corner_terms(p, q, u_box, dx)
    upper = ((centre + spread_x + spread_a + rem) * (1 + gamma)).max(axis=1)
    lower = ((centre + spread_a * (1 - gamma) - spread_x - rem) * (1 - gamma)).max(axis=1)
    out = _nonnegative(lower, upper)
    if not at_centres:
        return out
    upper_c = ((centre + spread_a + rem) * (1 + gamma)).max(axis=1)
    lower_c = ((centre + spread_a * (1 - gamma) - rem) * (1 - gamma)).max(axis=1)
    return out, _nonnegative(lower_c, upper_c)


def corner_bounds(p, q, u_box, dx, prune=False):
    """(upper, lower, upper at the centres, lower at the centres), each (K, V, n): at each corner v of the u box,
    bounds of |w_i| for w = p + Q·v over each box (the upper end of sup |w_i|, the lower end of inf |w_i|) and at its
    centre (ε = 0), rounded outward, for affine forms (`corner_terms`, the box's symbols 0..dx−1 and no α symbols
    counted in the spread) or `quadratic` ones (each corner's form bounded by its own hull)."""
    if isinstance(p, affine.Affine):
        centre, spread, _, rem, gamma = corner_terms(p, q, u_box, dx)
        out = []
        for s in (spread, 0.0 * spread):
            out += [(centre + s + rem) * (1 + gamma), np.maximum((centre - s - rem) * (1 - gamma), 0.0)]
        return tuple(out)
    if dx != p.d:
        raise ValueError("corners: quadratic forms need every symbol a box coordinate (split scale factors)")
    return quadratic_corners(p, q, vertices(np.asarray(u_box, float)), prune)


def quadratic_corners(p, q, v, prune=False):
    """`corner_bounds` of `quadratic` forms at the corners v (V, m): each corner's form (`at_corners`)
    bounded by its own hull (`Quadratic.hull`), ENTRIES of them at a time. With ``prune`` only where it can be the
    largest: with B = |c| + S + (a bound of A) + r ≥ sup |w_i| rounded up (cheap: no quadratic parts), the corners of
    each i whose B is below the lower bound L of the corner with the largest |c| − S − r are not the supremum, and
    get the upper bound B and the lower bound 0; so the largest upper end over the corners is at most the one over
    all hulls (smaller where a pruned hull's end was above B) and the largest lower end is the same (each pruned
    corner's lower end is below its B < L)."""
    parts = at_corners(p, q, v)
    c, a, r, big = parts
    k, corners, n = c.shape
    d = q.d
    rc = quadratic.centre_radius(c, r, d)
    centre = (iv.arith.up(np.abs(c) + rc), np.maximum(iv.arith.down(np.abs(c) - rc), 0.0))
    spread = np.add.reduce(np.abs(a), axis=-1)
    top = iv.arith.up(quadratic.inflate(np.abs(c) + spread + big + r, d))
    top = np.where(np.isfinite(top), top, np.inf)
    upper, lower = top.copy(), np.zeros_like(top)
    if prune:
        box, i = np.repeat(np.arange(k), n), np.tile(np.arange(n), k)
        first = np.argmax(np.abs(c) - spread - r, axis=1).reshape(-1)
        _fill(upper, lower, p, q, v, parts, (box, first, i))
        keep = top >= lower[box, first, i].reshape(k, 1, n)
        keep[box, first, i] = False
    else:
        keep = np.ones(top.shape, bool)
    _fill(upper, lower, p, q, v, parts, np.nonzero(keep))
    return upper, lower, *centre


def at_corners(p, q, v):
    """The forms w = p + Q·v of a Quadratic vector p (K, n) and matrix Q (K, n, m) at the rows of the floats v (V, m),
    all but their quadratic parts (`corner_forms`): (c, a, r, B), c, r and B (K, V, n), a (K, V, n, d), B ≥ Σ|q_w|.
    Each float of c, a and q_w is a sum of m products and p's term, each rounded at most m + 1 times, so
    r = p.r + Σ_j |v_j|·Q.r_j + γ_{m+1}·(T_p + Σ_j |v_j|·T_Qj) (T = |c| + S + A; `quadratic.gamma`), and
    Σ|q_w| ≤ (A_p + Σ_j |v_j|·A_Qj)·(1 + γ_{m+1})."""
    m, d = q.c.shape[-1], q.d
    vt, mag = v.T, np.abs(v.T)
    c = np.swapaxes(q.c @ vt, 1, 2) + p.c[:, None]
    a = np.moveaxis(np.swapaxes(q.a, 2, 3) @ vt, 3, 1) + p.a[:, None]
    spread = np.abs(p.c) + p.s + p.qs
    r = p.r[:, None] + np.swapaxes(q.r @ mag, 1, 2)
    r = r + quadratic.gamma(m + 1) * (spread[:, None] + np.swapaxes((np.abs(q.c) + q.s + q.qs) @ mag, 1, 2))
    big = (p.qs[:, None] + np.swapaxes(q.qs @ mag, 1, 2)) * (1 + quadratic.gamma(m + 1))
    return c, a, quadratic.inflate(r, d, m), quadratic.inflate(big, d, m)


def corner_forms(p, q, v, parts, rows):
    """The forms w = p + Q·v of `at_corners` (``parts`` its c, a, r) at the entries ``rows`` = (box, corner, i) index
    arrays (N,), with their quadratic parts q_w = p.q + Σ_j v_j·Q.q_j: one Quadratic (N,)."""
    box, corner, i = rows
    k, n, m = q.c.shape
    d = q.d
    stacked = q.q.reshape(k * n, m, d * d)[box * n + i]
    w = (v[corner][:, None, :] @ stacked)[:, 0].reshape(len(box), d, d) + p.q[box, i]
    c, a, r = parts[:3]
    return quadratic.Quadratic(c[box, corner, i], a[box, corner, i], r[box, corner, i], w)


ENTRIES = 512
"""Corner forms per hull in `quadratic_corners` (their quadratic parts (ENTRIES, d, d) formed at once)."""


def _fill(upper, lower, p, q, v, parts, rows):
    """upper, lower (K, V, n) at ``rows`` (index arrays) from the hulls of those corners' forms."""
    for j in range(0, len(rows[0]), ENTRIES):
        part = tuple(x[j:j + ENTRIES] for x in rows)
        h = corner_forms(p, q, v, parts, part).hull()
        upper[part] = np.maximum(np.abs(h.lo), np.abs(h.hi))
        lower[part] = np.maximum(np.maximum(h.lo, -h.hi), 0.0)


def _nonnegative(lower, upper):
    """Interval [max(lower, 0), upper] of |w| bounds, unbounded where the upper end is not finite."""
    bad = ~np.isfinite(upper)
    return iv.Interval(np.where(bad, 0.0, np.maximum(lower, 0.0)), np.where(bad, np.inf, upper))
