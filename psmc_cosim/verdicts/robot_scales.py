"""W_i over every plant of the stated set without branching on the scale factors (`robot_enclosures.SCALES`).

The plant with body b's mass and inertia times α_b has M(α) = Σ_b α_b·M_b and f(α) = −h(α) = Σ_b α_b·f_b
(`recordings.body_contributions`), every M_b ⪰ 0. Take the set's centre α_c and its radii r (α_b ∈
[α_c,b − r_b, α_c,b + r_b] ⊇ the stated range), δ = α − α_c, M_c = M(α_c), ΔM = Σ_b δ_b·M_b and
ρ = max_b r_b/α_c,b < 1. Then ρ·M_c ∓ ΔM = Σ_b (ρ·α_c,b ∓ δ_b)·M_b ⪰ 0 and M(α) ⪰ (1 − ρ)·M_c.

The plant's acceleration y(α) = M(α)⁻¹(u + f(α)), with y₀ = M_c⁻¹(u + f_c) and τ_b = M_b·y₀ − f_b (body b's
share of the inverse dynamics at y₀, T = [τ_1 … τ_n]), is exactly

    y = y₀ − M(α)⁻¹·T·δ = y₀ − M_c⁻¹·T·δ + R,   R = M(α)⁻¹·ΔM·M_c⁻¹·T·δ

(M(α)·(y − y₀) = −T·δ, and M(α)⁻¹ = M_c⁻¹ − M(α)⁻¹·ΔM·M_c⁻¹). In the norm ‖x‖ = √(xᵀM_c x), with
N = M_c^(−½)M(α)M_c^(−½) ⪰ (1 − ρ)I and −ρI ⪯ M_c^(−½)ΔM M_c^(−½) ⪯ ρI:
‖R‖ ≤ ρ/(1 − ρ)·‖M_c⁻¹Tδ‖ ≤ ρ/(1 − ρ)·Σ_b r_b·√(τ_bᵀM_c⁻¹τ_b), and |a_iᵀR| ≤ √(a_iᵀM_c⁻¹a_i)·‖R‖
(Cauchy–Schwarz in that inner product) for the rows a_i of A = C2 + J2 (the model's; no α in it).

So w = A·(y − ŷ) = w₀ − Σ_b δ_b·g_b + A·R with w₀ = A·(y₀ − ŷ) (the centre plant's w, `RobotEnclosures.products`:
its one-program error) and g_b = A·M_c⁻¹·τ_b. Both are affine in u: τ_b = t_b + M_b·M_c⁻¹·(u − u_c) with
t_b = M_b·M_c⁻¹(u_c + f_c) − f_b, so g_b = e_b + F_b·(u − u_c), e_b = A M_c⁻¹ t_b, F_b = A M_c⁻¹ M_b M_c⁻¹.
For fixed (x, u), sup over δ of |w₀,i − Σ_b δ_b g_b,i| = |w₀,i| + Σ_b r_b·|g_b,i| exactly; that is convex in
u, so its sup over the u box is at a corner v, where the forms of w₀ and g_b are combined before taking
magnitudes (`corners.corner_terms`; u is never branched on, nor α). The remainder's u-dependence:
T·δ = Σ_b δ_b·t_b + ΔM·M_c⁻¹·v (v = u − u_c), and ‖M_c⁻¹ΔM M_c⁻¹v‖ ≤ ρ·√(vᵀM_c⁻¹v) (the same bound on
M_c^(−½)ΔM M_c^(−½)), so ‖M_c⁻¹Tδ‖ ≤ Σ_b r_b·√(t_bᵀM_c⁻¹t_b) + ρ·√(vᵀM_c⁻¹v), vᵀM_c⁻¹v at its largest corner.
Hence, per box,

    W_i ≤ max_v [|w₀,i(v)| + Σ_b r_b·|g_b,i(v)|] + ρ/(1 − ρ)·√(a_iᵀM_c⁻¹a_i)·(Σ_b r_b·√(t_bᵀM_c⁻¹t_b) + ρ·√(max_v vᵀM_c⁻¹v)),

and W_i ≥ the same maximum from below minus the remainder (at a point: the sup over α of the affine part, at
its signs' corner, minus the remainder). The quadratic forms are the upper ends of affine forms of
a_iᵀ·(M_c⁻¹a_i), t_bᵀ·(M_c⁻¹t_b) (`affine.solve`, then the forms' products) and of the interval hull of
M_c⁻¹ at the corners; the floats combining them are rounded up.

Sharper (`SECOND`, the default): the same identity once more, R = M_c⁻¹ΔM z₁ − M(α)⁻¹ΔM M_c⁻¹ΔM z₁ with
z₁ = M_c⁻¹Tδ. The first term is bilinear in δ, a_iᵀM_c⁻¹ΔM z₁ = Σ_bc δ_b·δ_c·(F_b·τ_c)_i, bounded per pair of
bodies (`second_bound`); the second has ‖·‖ ≤ ρ²/(1 − ρ)·‖z₁‖, and its u part (z₁'s M_c⁻¹ΔM M_c⁻¹v) is expanded
once more: a cubic term in magnitudes and a remainder ρ⁴/(1 − ρ)·√(vᵀM_c⁻¹v). This matters on the UR5, where
Cauchy–Schwarz pairs √(a_iᵀM_c⁻¹a_i), large on the light wrist, with √(vᵀM_c⁻¹v) of the shoulder's torques: with
the first order alone, joint 5's bound/k on time slice 16/64 after 10 s was 1.21 (the remainder 0.70 of k at
the slice's centre, the affine part 0.12); with SECOND 0.28.

A payload range (the last body's α up to 1 + m + P/m_last) is handled by the same lemma about the set's centre:
sound, with ρ = r/α_c larger (0.33 for arm3 with 0.6 kg, about 0.75 for 1 kg on the UR5's 0.19 kg wrist), so the
remainder is large (on arm3 the point enclosures 2.1x the sampled W, against 1.03x without the payload).

Measured by `benchmarks/bench_scales.py` (its docstring holds the table): on two slices of the UR5's tube
(h = 1 ms, model masses 1.2x, ±10 %), after 30 s CPU the expansion's bound is 1.1-1.8x the best estimate, the
split scale factors' 1.5-3.0x; it costs 7.3 ms a box against 3.7 ms.

With the switching set (``[operating_range] switching``, ``enc.switching`` = h·k) u is over the u box + M̂(q)·Z, and
W_i gains Σ_l |S_il(α)|·h·k_l, S(α) = A·M(α)⁻¹·ΔM(α): `scales_switching` expands S about the same centre, as the u part
of w above at v = M̂·z (`Expansion.enclose`; lower ends at the centre plant and at one plant per row). Measured on
arm3's default import at h = 1 ms (link3's model mass 1.08 for 0.9, ±10 %; made by ``psmc plant import
tests/robots/arm3.urdf --out arm3_h0.001.toml --model-set link3.mass=1.08 --step 1e-3``), with
``python benchmarks/bench_scales.py --spec arm3_h0.001.toml --slices 16,40 --budgets 10 --whole 0 --modes split,expand
--switching``, bound/k per joint after 10 s CPU: slice 16/64 expand 0.661 0.652 0.460, split 0.665 0.655 0.459; slice 40/64
expand 0.744 0.704 0.598, split 0.749 0.709 0.595 (without ``--switching``, expand then split: 0.619 0.606
0.411, 0.623 0.610 0.409; 0.695 0.655 0.556, 0.700 0.660 0.553), so the two modes agree within 0.7 % with the term as without it. Over all
64 slices, ``psmc check --plant arm3_h0.001.toml --no-run --budget 20`` (SCALES set before ``cli.main``) proved reaching
over U + M̂(q)·Z with sup max_i W_i/k_i ≤ 0.871 expanded, 0.952 split. Where the term is most of W the expansion is
the looser: on the double pendulum of tests/test_robot_scales.py (h·k = (300, 200)) its bound was 1.32x and 1.61x
split's after 3 s each, its bound of Σ_l |S_il|·h·k_l at one state 28 % above the largest at the α box's corners.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from .. import intervals as iv
from ..errors import PsmcError
from ..robots import recordings
from ..robots.tape import replay
from . import affine, quadratic, scales_switching
from .corners import corner_bounds, vertices
from .robot_box import RobotBox, as_form, u_groups

U = affine.U
CHUNK = 512          # boxes per call of `Expansion.enclose` (its corner arrays: K·2^n·n·(1 + m)·d floats)
SECOND = True
"""Whether the term of second order in δ, a_iᵀM_c⁻¹ΔM M_c⁻¹Tδ, and the third order's part in u, a_iᵀ(M_c⁻¹ΔM)³M_c⁻¹v, are
bounded on their own (in magnitudes: `second_bound`), leaving a remainder of third order in the bias part (ρ times
the first-order remainder's) and of fourth in the u part (ρ³ times), or all in the remainder (False). On the UR5's
time slice 16/64 at 10 s, bound/k of joint 5: 1.21 without, 0.32 with the second order, 0.28 with the cubic too."""


def unsplit(box, scales):
    """(the box without scale coordinates, (lo, hi) of α or None): the set's α taken off the box's axes."""
    if not box.scales:
        return box, scales
    m = 2 * box.n
    return (RobotBox(box.n, box.names[:m], box.lo[:m], box.hi[:m], box.u, 0, box.has_t),
            (np.array(box.lo[m:m + box.scales]), np.array(box.hi[m:m + box.scales])))


def wide(scales):
    """Whether ``scales`` ((lo, hi) or None) is a set of more than one plant."""
    return scales is not None and bool(np.any(scales[1] > scales[0]))


def centre_radius(scales):
    """(α_c, r, ρ, κ) of the set (lo, hi): α_c the floats' centre, r ≥ the distance to either end (rounded up),
    ρ = max r_b/α_c,b over the bodies with r_b > 0 (rounded up) and κ = ρ/(1 − ρ) rounded up."""
    lo, hi = (np.asarray(v, float) for v in scales)
    centre = 0.5 * lo + 0.5 * hi
    radius = np.where(hi > lo, iv.arith.up(np.maximum(hi - centre, centre - lo)), 0.0)
    if np.any(centre[radius > 0] <= 0):
        raise PsmcError("robot_scales: a body's scale factors must stay > 0 (uncertainty mass < 1)")
    rho = float(np.max(iv.arith.up(radius / centre), initial=0.0))
    if not rho < 1.0:
        return centre, radius, rho, np.inf
    return centre, radius, rho, float(iv.arith.up(rho / iv.arith.down(1.0 - rho)))


def centre_scales(scales):
    """The scales of the set's centre plant as `RobotEnclosures` takes them: None (the nominal) or (α_c, α_c)."""
    centre = centre_radius(scales)[0]
    return None if np.all(centre == 1.0) else (centre, centre.copy())


def expansion(enc, enclosures):
    """The `Expansion` of ``enc`` (a `RobotEnclosures` with α off its box) for its set, with the centre plant's
    enclosures made by ``enclosures`` (its class); None for a single plant."""
    if not wide(enc.scales):
        return None
    return Expansion(enc, enclosures(enc.spec, enc.plant, enc.estimate, enc.box, centre_scales(enc.scales)))


class Expansion:
    """The reaching enclosure of the module docstring for ``enc`` (the whole set's `RobotEnclosures`, α not a box
    coordinate), with ``centre`` the same chains' enclosures at the centre plant (its w₀)."""

    def __init__(self, enc, centre):
        self.enc, self.centre = enc, centre
        self.alpha, self.radius, self.rho, self.kappa = centre_radius(enc.scales)
        self.bodies = [b for b in range(enc.n) if self.radius[b] > 0]
        lo, hi = (np.asarray(v, float) for v in enc.scales)         # the lower ends: δ within the stated set only
        self.inner = np.maximum(np.minimum(iv.arith.down(hi - self.alpha), iv.arith.down(self.alpha - lo)), 0.0)

    @property
    def forms(self):
        """The forms' module of the expansion: `quadratic` where the enclosures' ORDER is 2, else `affine`."""
        return quadratic if self.enc.order == 2 else affine

    def _replays(self, lo, hi, c2, D):
        """(A, M̂, M_b list, f_b list, symbols' count) as forms (`forms`) of the pinned boxes (K boxes)."""
        enc, n, fm = self.enc, self.enc.n, self.forms
        plo, phi = enc.pin(lo, hi)
        where = affine.symbols(plo, phi)
        x, k, d = fm.inputs(plo, phi, range(2 * n), where), plo.shape[0], len(where)
        names = [f"out->A[{a}]" for a in range(n * n)] + [f"out->df_dx2[{a}]" for a in range(n * n)]
        out = replay(recordings.plant_model(enc.estimate), recordings.inputs(x1=x[:n], x2=x[n:]), fm.AFFINE_OPS, names)
        mh = fm.stack([as_form(out[f"out->A[{a}]"], k, d, fm) for a in range(n * n)], (n, n))
        dfh = fm.stack([as_form(out[f"out->df_dx2[{a}]"], k, d, fm) for a in range(n * n)], (n, n))
        amat = fm.solve(mh, dfh - np.diag(D)) + np.diag(c2)
        names = [f"out->A{b}[{a}]" for b in range(n) for a in range(n * n)] + [f"out->f{b}[{i}]" for b in range(n) for i in range(n)]
        out = replay(recordings.body_contributions(enc.plant), recordings.inputs(q=x[:n], qd=x[n:]), fm.AFFINE_OPS, names)
        mb = [fm.stack([as_form(out[f"out->A{b}[{a}]"], k, d, fm) for a in range(n * n)], (n, n)) for b in range(n)]
        fb = [fm.stack([as_form(out[f"out->f{b}[{i}]"], k, d, fm) for i in range(n)], (n,)) for b in range(n)]
        return amat, mh, mb, fb, d

    def parts(self, lo, hi, c2, D, u_c):
        """{name: forms of the boxes}: "p" (K, n·(1 + m)) and "Q" (K, n·(1 + m), n) those of w₀ and of the m
        scaled bodies' g_b (w₀ = p[:, :n] + Q[:, :n]·(u − u_c), g_b the next n each: Q's blocks are the F_b),
        "aq" (K, n) of a_iᵀM_c⁻¹a_i, "tq" (K, m) of t_bᵀM_c⁻¹t_b, "Y" (K, n, n) of M_c⁻¹, "t" (K, m, n) of the
        t_b, "P" (K, m, n, n) of the P_b = M_b·M_c⁻¹; "d" the symbols' count; with the switching set (``enc.switching``)
        also "S" (K, n, n), the centre plant's S = A·M_c⁻¹ΔM_c, and `scales_switching.forms`' "PM", "G" and "H". The forms
        are `forms`' (second order where ORDER is 2)."""
        n, k, fm = self.enc.n, lo.shape[0], self.forms
        switching = self.enc.switching is not None
        p0, q0, *s0 = self.centre.products(lo, hi, c2, D, u_c, order=self.enc.order, switching=switching)
        amat, mh, mb, fb, d = self._replays(lo, hi, c2, D)
        mc = fc = None
        for b in range(n):
            s = self.alpha[b]
            m_b, f_b = (mb[b], fb[b]) if s == 1.0 else (mb[b].scale(s), fb[b].scale(s))
            mc, fc = (m_b, f_b) if mc is None else (mc + m_b, fc + f_b)
        eye = fm.constant(np.eye(n), k, d)
        rhs = fm.columns([(fc + np.broadcast_to(u_c, (k, n)))[:, :, None], fm.transpose(amat), eye] + [mh] * switching)
        sol = fm.solve(mc, rhs)
        y0, bt, inv = sol[:, :, 0], fm.transpose(sol[:, :, 1:n + 1]), sol[:, :, n + 1:2 * n + 1]    # bt = A·M_c⁻¹
        ps, qs, tq, ts, pm = [p0], [q0], [], [], []
        for b in self.bodies:
            t = fm.matvec(mb[b], y0) - fb[b]
            pm.append(fm.matmul(mb[b], inv))
            ps.append(fm.matvec(bt, t))
            qs.append(fm.matmul(bt, pm[-1]))
            tq.append(_dot(t, fm.matvec(inv, t)))
            ts.append(t)
        aq = _rowsum(amat * bt)                      # (A·M_c⁻¹·Aᵀ)_ii = Σ_j A_ij·(A M_c⁻¹)_ij
        out = {"p": _cat(ps), "Q": _cat(qs), "aq": aq, "tq": _cat([x[:, None] for x in tq]), "Y": inv, "d": d,
               "t": _cat([x[:, None] for x in ts]), "P": _cat([x[:, None] for x in pm])}
        if switching:                                # M_c⁻¹M̂: the solve's last n columns
            out.update(scales_switching.forms(fm, mh, sol[:, :, 2 * n + 1:], mb, self.bodies, bt), S=s0[0])
        return out

    def enclose(self, lo, hi, c2, D, u_c, u=None):
        """(Interval (K, n) holding g_i(x) = sup over the u box ``u`` ((n, 2); None: the box's) and every plant of
        |w_i| for the x of each box, the same at each box's centre: the same forms at ε = 0, without their spread
        over the box). With the switching set (``enc.switching`` = h·k) u is over that box + M̂(q)·Z: plus the term
        of `scales_switching.switched`."""
        u = self.enc.box.u if u is None else u
        got = self.parts(lo, hi, c2, D, u_c)
        v_box = u - u_c[:, None]
        with affine.quiet():
            bounds = corner_bounds(got["p"], got["Q"], v_box, got["d"])
            rests = [self.remainder(got, v_box, centred) for centred in (False, True)]
            out = tuple(self._combine(bounds[2 * j:2 * j + 2], rests[j]) for j in range(2))
            if self.enc.switching is None:
                return out
            return scales_switching.switched(self, out, bounds, got, v_box, rests, TOOLS, SECOND)

    def remainder(self, got, v_box, centred):
        """(K, n) ≥ |a_iᵀR| over the boxes (or at their centres) and every plant of the set: `remainder_bound` and, with
        SECOND, the second order's bound (`second`) (module docstring)."""
        r, rho = self.radius[self.bodies], self.rho
        rest = remainder_bound(_upper(got["aq"], centred), _upper(got["tq"], centred), _hull(got["Y"], centred), v_box,
                               r, rho * rho if SECOND else rho, self.kappa * (rho if SECOND else 1.0))
        return rest + self.second(got, v_box, centred) if SECOND else rest

    def _combine(self, bounds, rest):
        """Interval (K, n) of g_i over the boxes (or at their centres) from the corners' upper and lower bounds of
        |w₀,i| and |g_b,i| (`corners.corner_bounds`, (K, V, n·(1 + m)) each) and the bound ``rest`` (K, n) on the
        remainder (`remainder`), rounded outward."""
        upper, lower = bounds
        k, v = upper.shape[:2]
        n = self.enc.n
        upper, lower = upper.reshape(k, v, -1, n), lower.reshape(k, v, -1, n)
        r, inner = self.radius[self.bodies], self.inner[self.bodies]
        slack = 1 + (len(r) + 8) * 2 * U
        hi_aff = (upper[:, :, 0] + np.einsum("kvbi,b->kvi", upper[:, :, 1:], r)) * slack
        lo_aff = (lower[:, :, 0] + np.einsum("kvbi,b->kvi", lower[:, :, 1:], inner)) / slack
        top = iv.arith.up(hi_aff.max(axis=1) + rest)
        bottom = np.maximum(iv.arith.down(lo_aff.max(axis=1) - rest), 0.0)
        bad = ~np.isfinite(top)
        return iv.Interval(np.where(bad, 0.0, bottom), np.where(bad, np.inf, top))

    def second(self, got, v_box, centred):
        """(K, n) ≥ |a_iᵀM_c⁻¹ΔM M_c⁻¹Tδ| + |a_iᵀ(M_c⁻¹ΔM)³M_c⁻¹v| over the boxes (`second_bound` of the forms'
        centres and radii)."""
        n, m = self.enc.n, len(self.bodies)
        half = np.maximum(np.abs(v_box[:, 0]), np.abs(v_box[:, 1]))
        f = _pair(got["Q"], centred)
        f = tuple(x[:, n:].reshape(-1, m, n, n) for x in f)
        return second_bound(f, _pair(got["t"], centred), _pair(got["P"], centred), self.radius[self.bodies], half)

    def reaching_terms(self, c2, D):
        """`RobotEnclosures.reaching_terms` for every plant of the set: w from `enclose` (p and Q those of the
        centre plant: what `proved` picks a witness's u from)."""
        c2, D = (np.broadcast_to(np.asarray(v, float), (self.enc.n,)) for v in (c2, D))
        u = self.enc.box.u
        u_c = 0.5 * u[:, 0] + 0.5 * u[:, 1]
        _, p, q, _ = self.centre.reaching_terms(c2, D)
        last = {}

        def value(lo, hi):
            lo, hi = np.atleast_2d(np.asarray(lo, float)), np.atleast_2d(np.asarray(hi, float))
            seen = last.get("centres")
            if seen is not None and lo is hi and seen[0].shape == lo.shape and np.array_equal(seen[0], lo):
                return seen[1]                                # the centres of the boxes enclosed last
            out, at_centres = self.by_u_box(lo, hi, c2, D, u_c)
            last["centres"] = (0.5 * lo + 0.5 * hi, at_centres)
            return out
        return ("affine", p, q, value)

    def by_u_box(self, lo, hi, c2, D, u_c):
        """`enclose` of K boxes in chunks of CHUNK, each at its u box: the box's, or over slices its slice's
        (`RobotBox.rows`, the slice coordinate dropped), one group of boxes per distinct u box."""
        box = self.enc.box
        if box.starts is None:
            groups = [(np.arange(len(lo)), lo, hi, u_c, None)]
        else:
            a, b, rows = box.rows(lo, hi)
            groups = [(idx, a[idx], b[idx], 0.5 * u[:, 0] + 0.5 * u[:, 1], u) for idx, u in u_groups(rows)]
        out = [np.empty((len(lo), self.enc.n)) for _ in range(4)]
        for idx, a, b, centre, u in groups:
            for j in range(0, len(idx), CHUNK):
                got = self.enclose(a[j:j + CHUNK], b[j:j + CHUNK], c2, D, centre, u)
                for x, v in zip(out, (got[0].lo, got[0].hi, got[1].lo, got[1].hi)):
                    x[idx[j:j + CHUNK]] = v
        return iv.Interval(out[0], out[1]), iv.Interval(out[2], out[3])


def remainder_bound(aq, tq, inv, v_box, radius, rho, kappa):
    """(K, n) ≥ |a_iᵀR| = κ·√(a_iᵀM_c⁻¹a_i)·(Σ_b r_b·√(t_bᵀM_c⁻¹t_b) + ρ·√(max_v vᵀM_c⁻¹v)) (module docstring),
    rounded up, from upper ends aq (K, n) of a_iᵀM_c⁻¹a_i and tq (K, m) of t_bᵀM_c⁻¹t_b, the Interval ``inv``
    (K, n, n) holding M_c⁻¹, the box of v = u − u_c (n, 2) and the m scaled bodies' radii r."""
    n = aq.shape[1]
    v = vertices(np.asarray(v_box, float))                               # (V, n)
    mid = 0.5 * inv.lo + 0.5 * inv.hi
    rad = iv.arith.up(np.maximum(inv.hi - mid, mid - inv.lo))
    outer = v[:, :, None] * v[:, None, :]                                 # exact up to one rounding each
    terms = np.einsum("kjl,vjl->kvjl", mid, outer)
    vq = (terms.sum(axis=(-2, -1)) + np.einsum("kjl,vjl->kv", rad, np.abs(outer)) * (1 + (n * n + 4) * 2 * U)
          + np.abs(terms).sum(axis=(-2, -1)) * (n * n + 4) * 2 * U + affine.TINY)
    vq = np.maximum(vq.max(axis=1), 0.0)
    total = (np.sqrt(np.maximum(tq, 0.0)) * radius[None, :]).sum(axis=1) + rho * np.sqrt(vq)       # ≥ ‖M_c⁻¹Tδ‖
    out = kappa * np.sqrt(np.maximum(aq, 0.0)) * total[:, None]
    return iv.arith.up(out * (1 + (2 * len(radius) + 16) * 2 * U) + affine.TINY)


def second_bound(f, t, p, radius, half):
    """(K, n) ≥ |Σ_bc δ_b·δ_c·(F_b·τ_c)_i| + |Σ_b δ_b·(F_b·(ΔM M_c⁻¹)²·v)_i| (= |a_iᵀM_c⁻¹ΔM M_c⁻¹Tδ| +
    |a_iᵀ(M_c⁻¹ΔM)³M_c⁻¹v|) for |δ_b| ≤ r_b and |v_l| ≤ ``half``_l, τ_c = t_c + P_c·v, ΔM M_c⁻¹ = Σ_c δ_c·P_c:
    Σ_bc r_b·r_c·(|F_b·t_c| + |F_b·P_c|·|v|)_i + Σ_b r_b·(|F_b|·S²·|v|)_i with S = Σ_c r_c·|P_c|. Each of f = F_b
    (K, m, n, n), t = t_c (K, m, n), p = P_c (K, m, n, n) is a pair (centres, radii ≥ 0) holding it over the box;
    a product's magnitude is |centres' product| + |centre|·radius + radius·(|centre| + radius), rounded up."""
    (fc, fr), (tc, tr), (pc, pr) = f, t, p
    n, m = tc.shape[2], len(radius)
    fa, ta, pa = np.abs(fc), np.abs(tc), np.abs(pc)
    gamma = (n + 4) * 2 * U                                                   # the centres' products' sums
    ft = (np.abs(np.einsum("kbij,kcj->kbci", fc, tc)) + np.einsum("kbij,kcj->kbci", fa, ta) * gamma
          + np.einsum("kbij,kcj->kbci", fa, tr) + np.einsum("kbij,kcj->kbci", fr, ta + tr))
    fp = (np.abs(np.einsum("kbij,kcjl->kbcil", fc, pc)) + np.einsum("kbij,kcjl->kbcil", fa, pa) * gamma
          + np.einsum("kbij,kcjl->kbcil", fa, pr) + np.einsum("kbij,kcjl->kbcil", fr, pa + pr))
    pairs = np.einsum("kbci,b,c->ki", ft + np.einsum("kbcil,l->kbci", fp, half), radius, radius)
    sum_p = np.einsum("kcjl,c->kjl", pa + pr, radius)                          # ≥ |ΔM·M_c⁻¹| entrywise
    cubic = np.einsum("kjl,kl->kj", sum_p, np.einsum("kjl,kl->kj", sum_p, np.broadcast_to(half, tc[:, 0].shape)))
    out = pairs + np.einsum("kbij,kj,b->ki", fa + fr, cubic, radius)
    return iv.arith.up(out * (1 + (n * m + 4 * n + 4 * m + 32) * 2 * U) + affine.TINY)    # the nonnegative sums' roundings


def _cat(forms):
    """One form (affine or quadratic) from forms (K, l_j, …) side by side along axis 1."""
    x = forms[0]
    if isinstance(x, quadratic.Quadratic):
        return quadratic.Quadratic(*(np.concatenate([getattr(f, e) for f in forms], axis=1) for e in ("c", "a", "r", "q")))
    return affine.Affine(*(np.concatenate([getattr(f, e) for f in forms], axis=1) for e in ("c", "a", "r")))


def _centred_radius(x):
    """r rounded up as the form's module does (``d`` or d² roundings): the values at ε = 0 lie in c ± it."""
    d = x.d * x.d if isinstance(x, quadratic.Quadratic) else x.d
    return affine.TINY + x.r * (1 + (d + 24) * 2 * U)


def _centred(x):
    """The Interval of a form's values at its boxes' centres (ε = 0: c ± r), rounded outward."""
    t = _centred_radius(x)
    return iv.Interval(iv.arith.down(x.c - t), iv.arith.up(x.c + t))


def _upper(x, centred):
    """The upper end of a form's values over its boxes (or at their centres, ε = 0), rounded up."""
    return (_centred(x) if centred else x.hull()).hi


def _pair(x, centred):
    """(centres, radii) of a form over its boxes (or at their centres): x ∈ centre ± radius, the radius rounded up."""
    if centred or isinstance(x, affine.Affine):
        return x.c, iv.arith.up(_centred_radius(x) if centred else affine.TINY + (x.s + x.r) * (1 + (x.d + 24) * 2 * U))
    h = x.hull()
    mid = 0.5 * h.lo + 0.5 * h.hi
    return mid, iv.arith.up(np.maximum(h.hi - mid, mid - h.lo))


def _hull(x, centred):
    """The Interval of a form's values over its boxes (or at their centres)."""
    return _centred(x) if centred else x.hull()


def _dot(x, y):
    """Σ_j x_j·y_j of Affine vectors (K, n)."""
    return _rowsum((x * y)[:, None, :])[:, 0]


def _rowsum(x):
    """Σ_j x_ij of an Affine (K, n, m) -> (K, n)."""
    total = x[:, :, 0]
    for j in range(1, x.c.shape[-1]):
        total = total + x[:, :, j]
    return total


TOOLS = SimpleNamespace(hull=_hull, upper=_upper, pair=_pair, remainder=remainder_bound)
"""The forms' bounds `scales_switching` takes from this module (passed in: it is imported here)."""
