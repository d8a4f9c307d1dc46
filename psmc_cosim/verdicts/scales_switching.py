r"""The switching set's term over every plant of the set without branching on the scale factors (`robot_scales`).

With ``[operating_range] switching`` the input set is $U_j + \hat M(q) Z$, $\lvert z_l \rvert \le h k_l$ (`switching_set`),
and at a point x and a plant α

$$\sup_u \lvert w_i \rvert = \sup_{v \in U_j} \lvert w_i(v) \rvert + \sum_l \lvert S_{il}(\alpha) \rvert h k_l,
\qquad S(\alpha) = A M(\alpha)^{-1} \Delta M(\alpha) = A M(\alpha)^{-1} \hat M - A,$$

so over the set, $W_i \le \sup_\alpha \sup_v \lvert w_i \rvert + \sup_\alpha \sum_l \lvert S_{il}(\alpha) \rvert h k_l$ (the first
`robot_scales.Expansion`'s) and $W_i \ge$ the first's lower end $+ \inf_\alpha \sum_l \lvert S_{il} \rvert h k_l$. S z is
the u-linear part of w at $v = \hat M z$, so it expands exactly as that part does (`robot_scales`' notation: α = α_c + δ,
$E = \Delta M_\delta = \sum_b \delta_b M_b$, $F_b = A M_c^{-1} M_b M_c^{-1}$, $P_b = M_b M_c^{-1}$, $\rho$, $\kappa = \rho/(1 - \rho)$):
$M(\alpha)^{-1} = M_c^{-1} - M_c^{-1} E M_c^{-1} + M(\alpha)^{-1} (E M_c^{-1})^2$ gives

$$S(\alpha) z = S_c z - \sum_b \delta_b F_b \hat M z + A M(\alpha)^{-1} (E M_c^{-1})^2 \hat M z,$$

$S_c = A M_c^{-1} \Delta M_c$ the centre plant's S (`RobotEnclosures.products`). Over $\lvert z_l \rvert \le h k_l$ and
$\lvert \delta_b \rvert \le r_b$, the first two give at most
$\sum_l h k_l (\lvert S_{c,il} \rvert + \sum_b r_b \lvert (F_b \hat M)_{il} \rvert)$ and at least
$\sum_l h k_l \max(\lvert S_{c,il} \rvert - \sum_b r_b \lvert (F_b \hat M)_{il} \rvert, 0)$ (`first_order`). The rest, with
$v = \hat M z$: to first order (`robot_scales.SECOND` False) $\lvert a_i^T M(\alpha)^{-1} (E M_c^{-1})^2 v \rvert \le
\kappa \rho \sqrt{a_i^T M_c^{-1} a_i} \sqrt{v^T M_c^{-1} v}$ (the Cauchy–Schwarz bound of `robot_scales`, with
$v^T M_c^{-1} v = z^T \hat M M_c^{-1} \hat M z$ at its largest corner z of Z); with SECOND, once more: the pairs
$\sum_{bc} \delta_b \delta_c (F_b P_c \hat M z)_i$, the cubic $\sum_b \delta_b (F_b (E M_c^{-1})^2 \hat M z)_i$ (`second_bound`)
and $\kappa \rho^3 \sqrt{a_i^T M_c^{-1} a_i} \sqrt{v^T M_c^{-1} v}$: the u part's terms of `robot_scales` at $v = \hat M z$,
with $\hat M$ kept inside the products (not its hull times hk). `robot_scales.Expansion.switching` combines them, and
the term is added to the Expansion's enclosure of the first supremum (`switching_set.plus`).
"""
from __future__ import annotations

import numpy as np

from .. import intervals as iv
from . import affine
from .corners import corner_terms, vertices
from .switching_set import plus, weighted_sums

U = affine.U


def forms(fm, mh, inv_mh, mb, bodies, bt):
    """{name: forms of the boxes} the term needs, from M̂ (K, n, n), M_c⁻¹M̂ (K, n, n, a column block of the centre
    plant's solve), the bodies' M_b, the scaled ``bodies`` and bt = A·M_c⁻¹ (K, n, n): "PM" (K, m, n, n) of P_b·M̂ =
    M_b·M_c⁻¹M̂, "G" (K, m, n, n) of F_b·M̂ = A·M_c⁻¹·P_b·M̂, "H" (K, n, n) of M̂·M_c⁻¹·M̂."""
    pm = [fm.matmul(mb[b], inv_mh) for b in bodies]
    g = [fm.matmul(bt, x) for x in pm]
    return {"PM": _stack(pm), "G": _stack(g), "H": fm.matmul(fm.transpose(mh), inv_mh)}


def switched(ex, out, bounds, got, v_box, rests, tools, second):
    """The Expansion ``ex``'s enclosures ``out`` (over the boxes, at their centres: Intervals (K, n) of sup over the u box)
    plus the term Σ_l |S_il(α)|·h·k_l (`term`), h·k = ``ex.enc.switching``; ``bounds`` (`corners.corner_bounds`), ``got``
    (`robot_scales.Expansion.parts`), the u box v_box (n, 2) about u_c and ``rests`` (the remainders of w, `remainder`)
    as the Expansion has them. Each lower end is at least the centre plant's (α_c is in the set, and at one plant the
    sup over U + M̂Z is the sum exactly): the corners' largest lower bound of |w₀,i| + Σ_l min|S_c,il|·h·k_l; with affine
    forms also `joint_lower`'s."""
    hk = np.asarray(ex.enc.switching, float)
    n = ex.enc.n
    res = []
    for j, centred in enumerate((False, True)):
        first, rest = term(ex, got, hk, centred, tools, second)
        w = plus(out[j], widened(first, rest))
        low = iv.arith.down(bounds[2 * j + 1][..., :n].max(axis=1) + weighted_sums(tools.hull(got["S"], centred), hk).lo)
        if isinstance(got["p"], affine.Affine):
            joint = joint_lower(got["p"], got["Q"], v_box, got["S"], got["G"], ex.inner[ex.bodies], hk, rests[j] + rest, centred)
            low = np.maximum(low, joint)
        res.append(iv.Interval(np.minimum(np.maximum(w.lo, low), w.hi), w.hi))
    return tuple(res)


def term(ex, got, hk, centred, tools, second):
    """(Interval (K, n) of the first order, (K, n) ≥ the rest's sup over z) of Σ_l |S_il(α)|·h·k_l for every plant of
    the set over the boxes (or at their centres), ``hk`` = h·k (n,) (module docstring): `first_order`, and the remainder
    bounded as the u part's of w is (``tools.remainder`` at v = M̂·z over the corners z of Z; with ``second`` the pairs
    and cubic term, `second_bound`)."""
    n, m, rho, r = ex.enc.n, len(ex.bodies), ex.rho, ex.radius[ex.bodies]
    first = first_order(got["S"], got["G"], r, hk, centred)
    powers = (rho * rho, ex.kappa * rho) if second else (rho, ex.kappa)          # κρ³ or κρ in all
    rest = tools.remainder(tools.upper(got["aq"], centred), np.zeros((len(first.lo), 0)), tools.hull(got["H"], centred),
                           np.stack([-hk, hk], axis=1), np.zeros(0), *powers)
    if second:
        f = tuple(x[:, n:].reshape(-1, m, n, n) for x in tools.pair(got["Q"], centred))
        rest = rest + second_bound(f, tools.pair(got["P"], centred), tools.pair(got["PM"], centred), r, hk)
    return first, rest


def joint_lower(p, q, v_box, s_c, g, inner, hk, rest, centred):
    """(K, n) ≤ sup over U + M̂Z and the set of |w_i| at every x of each box (at its centre, ``centred``), from the
    Affine forms p (K, n·(1 + m)) and Q (K, n·(1 + m), n) of w₀ and the g_b (`robot_scales.Expansion.parts`), S_c (K, n, n)
    and G = F_b·M̂ (K, m, n, n), the m scaled bodies' radii within the stated set ``inner``, hk = h·k and ``rest`` (K, n)
    ≥ both remainders over the boxes (or at their centres): at each corner v of the u box and row i, the plant
    α* = α_c + δ* with δ*_b = −inner_b·sign(w₀,i·g_b,i) (the centres' signs: the worst corner of w's affine part),
    |w_i(v, α*)| + Σ_l h·k_l·|S_il(α*)| from below (the two parts at one plant, the largest over v); over the boxes the
    forms' linear parts' spread joins their remainders."""
    n, m = s_c.c.shape[1], len(inner)
    vs = vertices(np.asarray(v_box, float))
    _, spread, _, rem, _ = corner_terms(p, q, v_box, p.d)          # (K, V, n·(1 + m)): values in c ± (spread +) rem
    rem = rem if centred else rem + spread
    centre = p.c[:, None, :] + np.einsum("kij,vj->kvi", q.c, vs)
    k, nv = centre.shape[:2]
    centre, rem = centre.reshape(k, nv, 1 + m, n), rem.reshape(k, nv, 1 + m, n)
    delta = -inner[None, None, :, None] * np.sign(centre[:, :, :1] * centre[:, :, 1:])          # (K, V, m, n)
    gamma = (m + 4) * 2 * U
    x = centre[:, :, 0] - np.einsum("kvbi,kvbi->kvi", delta, centre[:, :, 1:])
    rad = rem[:, :, 0] + np.einsum("kvbi,b->kvi", rem[:, :, 1:] + gamma * np.abs(centre[:, :, 1:]), inner)
    rad = iv.arith.up((rad + gamma * np.abs(centre[:, :, 0])) * (1 + (m + 4) * 2 * U))
    w_low = np.maximum(iv.arith.down(np.abs(x) - rad), 0.0)
    y = s_c.c[:, None] - np.einsum("kvbi,kbil->kvil", delta, g.c)                                  # S(α*)'s first order
    r_s, r_g = (affine.TINY + f.r * (1 + (f.d + 24) * 2 * U) for f in (s_c, g))
    if not centred:
        r_s, r_g = r_s + s_c.s, r_g + g.s
    ry = r_s + gamma * np.abs(s_c.c) + np.einsum("kbil,b->kil", r_g + gamma * np.abs(g.c), inner)
    ry = iv.arith.up(ry * (1 + (m + 4) * 2 * U))
    t_low = np.maximum(iv.arith.down(np.abs(y) - ry[:, None]), 0.0) @ hk * (1 - (n + 4) * 2 * U)
    return np.maximum(iv.arith.down((w_low + t_low).max(axis=1) - rest), 0.0)


def first_order(s_c, g, radius, hk, centred):
    """Interval (K, n) holding $\\sum_l h k_l \\lvert (S_c - \\sum_b \\delta_b F_b \\hat M)_{il} \\rvert$ for every
    $\\lvert \\delta_b \\rvert \\le r_b$ and x of each box (at its centre, ``centred``), from the forms ``s_c`` (K, n, n)
    of the centre plant's S and ``g`` (K, m, n, n) of the F_b·M̂, the m scaled bodies' radii and hk = h·k (n,); rounded
    outward. Its lower end is the entries' Σ_l h·k_l·max(min|S_c,il| − Σ_b r_b·max|(F_b M̂)_il|, 0); its upper end, for
    affine forms, the largest over the 2^m corners of δ (the sum is convex in δ) of Σ_l h·k_l·max|(S_c − Σ_b δ_b F_b M̂)_il|,
    the forms combined at each corner before taking magnitudes (`corner_upper`), else Σ_l h·k_l·(max|S_c,il| +
    Σ_b r_b·max|(F_b M̂)_il|)."""
    gamma = (len(radius) + 4) * 2 * U
    spread = iv.arith.up(np.einsum("kbil,b->kil", _hull(g, centred).mag(), radius) * (1 + gamma))
    s = _hull(s_c, centred)
    entries = iv.Interval(np.maximum(iv.arith.down(s.mig() - spread), 0.0), iv.arith.up(s.mag() + spread))
    out = weighted_sums(entries, hk)
    if isinstance(s_c, affine.Affine) and isinstance(g, affine.Affine) and len(radius):
        top = np.minimum(out.hi, corner_upper(s_c, g, radius, hk, centred))
        out = iv.Interval(np.minimum(out.lo, top), top)
    return out


def corner_upper(s_c, g, radius, hk, centred):
    """(K, n) ≥ max over the corners δ ∈ {±r_b} of Σ_l h·k_l·max over the box (or at its centre) of |X_il|, X = S_c −
    Σ_b δ_b·G_b for `affine.Affine` S_c (K, n, n) and G (K, m, n, n): X's centre and linear part per corner, its
    remainder r_S + Σ_b r_b·r_G,b plus the roundings γ·(|c_S| + Σ_b r_b|c_G,b| + Σ|a_S| + Σ_b r_b Σ|a_G,b|), γ = (m + 4)·2u
    (the same at every corner: |δ_b| = r_b), rounded up as `affine` does."""
    m, d, n = len(radius), s_c.d, s_c.c.shape[1]
    corners = vertices(np.stack([-radius, radius], axis=1))                        # (V, m)
    gamma = (m + 4) * 2 * U
    rem = s_c.r + gamma * (np.abs(s_c.c) + s_c.s) + np.einsum("kbil,b->kil", g.r + gamma * (np.abs(g.c) + g.s), radius)
    rem = rem * (1 + (d + 24) * 2 * U) + affine.TINY
    best = np.zeros(s_c.c.shape[:2])
    step = max(1, int(4e6 // max(s_c.a.size, 1)))                                  # corners per batch
    for j in range(0, len(corners), step):
        v = corners[j:j + step]
        mag = np.abs(s_c.c[None] - np.einsum("vb,kbil->vkil", v, g.c))
        if not centred:
            mag = mag + np.add.reduce(np.abs(s_c.a[None] - np.einsum("vb,kbile->vkile", v, g.a)), axis=-1)
        total = np.einsum("vkil,l->vki", (mag + rem[None]) * (1 + (d + 4) * 2 * U), hk)
        best = np.maximum(best, total.max(axis=0))
    return iv.arith.up(best * (1 + (n + 4) * 2 * U) + affine.TINY)


def _hull(x, centred):
    """The Interval of a form's values over its boxes, or at their centres (ε = 0: c ± r, r rounded up as its module
    does)."""
    if not centred:
        return x.hull()
    d = x.d * x.d if hasattr(x, "q") else x.d
    t = affine.TINY + x.r * (1 + (d + 24) * 2 * U)
    return iv.Interval(iv.arith.down(x.c - t), iv.arith.up(x.c + t))


def widened(first, rest):
    """[first.lo − rest, first.hi + rest] ∩ [0, ∞) (K, n), rounded outward; unbounded where the upper end is not
    finite: the term from its first order and the bound ``rest`` on the remainder's sup over z."""
    top = iv.arith.up(first.hi + rest)
    bottom = np.maximum(iv.arith.down(first.lo - rest), 0.0)
    bad = ~np.isfinite(top)
    return iv.Interval(np.where(bad, 0.0, bottom), np.where(bad, np.inf, top))


def second_bound(f, p, pm, radius, hk):
    """(K, n) ≥ sup over |δ_b| ≤ r_b, |z_l| ≤ hk_l of |Σ_bc δ_b·δ_c·(F_b·P_c·M̂·z)_i| + |Σ_b δ_b·(F_b·(E M_c⁻¹)²·M̂·z)_i|:
    Σ_bc r_b·r_c·(|F_b·(P_c M̂)|·hk)_i + Σ_b r_b·(|F_b|·S·(S'·hk))_i with S = Σ_c r_c·|P_c|, S' = Σ_c r_c·|P_c M̂|. Each of
    f = F_b, p = P_c, pm = P_c·M̂ (K, m, n, n) is a pair (centres, radii ≥ 0) holding it over the box; a product's
    magnitude is |centres' product| + |centre|·radius + radius·(|centre| + radius), rounded up (as
    `robot_scales.second_bound`)."""
    (fc, fr), (pc, pr), (qc, qr) = f, p, pm
    n, m = fc.shape[2], len(radius)
    fa, qa = np.abs(fc), np.abs(qc)
    gamma = (n + 4) * 2 * U
    fq = (np.abs(np.einsum("kbij,kcjl->kbcil", fc, qc)) + np.einsum("kbij,kcjl->kbcil", fa, qa) * gamma
          + np.einsum("kbij,kcjl->kbcil", fa, qr) + np.einsum("kbij,kcjl->kbcil", fr, qa + qr))
    pairs = np.einsum("kbcil,l,b,c->ki", fq, hk, radius, radius)
    sum_p = np.einsum("kcjl,c->kjl", np.abs(pc) + pr, radius)                 # ≥ |E·M_c⁻¹| entrywise
    sum_q = np.einsum("kcjl,c->kjl", qa + qr, radius)                         # ≥ |E·M_c⁻¹·M̂| entrywise
    cubic = np.einsum("kjl,kl->kj", sum_p, np.einsum("kjl,l->kj", sum_q, hk))
    out = pairs + np.einsum("kbij,kj,b->ki", fa + fr, cubic, radius)
    return iv.arith.up(out * (1 + (n * n * m * m + 8 * (n + m) + 64) * 2 * U) + affine.TINY)    # the nonnegative sums


def _stack(items):
    """One form (K, m, …) from m forms (K, …) (affine or quadratic)."""
    x = items[0]
    fields = ("c", "a", "r", "q") if hasattr(x, "q") else ("c", "a", "r")
    return type(x)(*(np.stack([getattr(f, e) for f in items], axis=1) for e in fields))
