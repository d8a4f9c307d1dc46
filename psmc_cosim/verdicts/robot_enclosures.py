"""Interval enclosures of a robot spec (kind "urdf") from its chains' recordings (issue 29).

The same straight-line programs the FMUs are generated from (`robots.recordings`), replayed on
first-order affine forms (`affine.Affine`: centre + linear part in the box's coordinates + a
rigorous remainder) over boxes of x = (q, q̇, α). The solves and products that follow are carried
out on the same forms, so the enclosures of the composite quantities keep the correlations
between their factors and overestimate by a second-order remainder only. (Measured on the UR5's
tube: a replay on plain intervals, or a mean-value form over its interval gradients, was
unbounded on boxes of 1/16 of the range; the affine forms bound W there within 20 % of its
sampled value.)

* The controller's model: `recordings.plant_model` of ``robot_model`` gives M̂, f̂ = −ĥ and
  ∂f̂/∂q̇ (its forward-mode partials, exact).
* The plant, with its stated uncertainty (`robot_uncertainty`): `recordings.body_contributions`
  gives each body's M_b, f_b, and the plant with body b's mass and inertia scaled by α_b is
  M = Σ_b α_b·M_b, f = Σ_b α_b·f_b (the dynamics are linear in the inertias). The α_b are coordinates
  ``s1`` … ``sn`` of the box, split like the state (SPLIT_SCALES; or affine symbols over their whole
  range), so a verdict holds for every plant of the set; M ≻ 0 for all of them follows from the nominal M
  (λ_min(M(α)) ≥ min α·λ_min(M): each M_b ⪰ 0). The replays depend on the state only, so they run once
  per distinct (q, q̇) box (`RobotEnclosures._replay`: boxes split along α share them).
* d = M⁻¹·[Δf + ΔM·M̂⁻¹(f̂ + u_c)] + G·(u − u_c), G = M⁻¹·ΔM·M̂⁻¹, Δf = f − f̂, ΔM = M̂ − M (the
  plant's response to the torque error at the model's acceleration; u_c the centre of the u box,
  where f̂ + u_c is the small unheld part of gravity), each M⁻¹ and M̂⁻¹ an `affine.solve`; where the two
  chains share their kinematics (ONE_PROGRAM), Δf + ΔM·M̂⁻¹(f̂ + u_c) and ΔM are one replay of the chain
  at the difference of their inertial parameters (`robot_mismatch`), not differences of enclosures;
  A = C2 + J2 = diag(c2) + M̂⁻¹(∂f̂/∂q̇ − diag(D)); w = A·d = p' + Q·(u − u_c).
* sup over u of |w_i|: |w_i| is convex in u, so at a corner of the u box, where the affine forms of
  p' and Q are combined before taking magnitudes (`sup_over_u`; u is never branched on).

Over the slices of a tube (``slices``, `plants.slices.Slices`): X is the union of the slices' boxes, each
with the scale factors' whole range and a slice coordinate j that the objectives read their u box from
(`robot_box.sliced`, `RobotBox.rows`); the corners of each box's own u box (`robot_box.per_u_box`).

`RobotEnclosures` answers what `proved` asks of an `Enclosures` (kind "manipulator": ``fn["M"]``,
``fn["Mh"]``, ``slice_for``, ``reaching_terms``, ``box``), with its own ``least_eigenvalue`` and
``condition`` objectives (`affine_definite`) and, as the fourth item of ``reaching_terms``, the
objective sup_U |w_i| over boxes. `robot_sets` builds them over a spec's box or its slices and gives the
proved upper bounds of W_i for the import's gain rule.
"""
from __future__ import annotations


import numpy as np

from .. import intervals as iv
from ..robots import recordings
from ..robots.tape import replay
from . import affine, affine_definite, quadratic, robot_mismatch, robot_scales, switching_set
from .corners import sup_over_u
from .robot_mismatch import first_joint_invariant
from .robot_box import MatrixFunction, as_form, per_u_box

SPLIT_SCALES = True
"""Whether the bodies' scale factors α are coordinates of the box, split by the branch and bound (True, the
default), or affine symbols over their whole range, never split (False). Unsplit, the second-order terms in α
(the same α_b in M(α)⁻¹ and in the bias terms) keep their full width on every box: on the double pendulum's
tube with ±10 % the enclosure of max_i W_i/k_i at a single state was [0.47, 0.69], so the bound stayed at 1.34
after 126 000 boxes; split, it is proved (0.998 < 1) in 16 s. On arm3's tube the proved bound after 30 s CPU
was 1.08 split, 1.20 unsplit."""
SCALES = "split"
"""The plants' scale factors α: "split" (box coordinates or symbols: `from_models`' ``split``) or "expand" (never box
coordinates; W_i by `robot_scales.Expansion`, whose docstring states the measurement; with the switching set its term by
`scales_switching`)."""
ONE_PROGRAM = True
"""Whether the model's torque error and ΔM are one replay of the difference of the chains' parameters
(`robot_mismatch`; needs the same kinematics) rather than the difference of the two chains' enclosures. On
the UR5's tube (1.2x model masses, ±10 %) the median of max_i W_i/k_i's upper end over its value at the centre,
on 64 random boxes of 1/16 of the range per axis, went from 2.61 to 1.40 (1/8: 9.0 -> 3.0), and with the
curvature-aware sin/cos of `affine` to 1.33 (1/8: 2.67), at about 35 % more time per box (3.3 ms); the excess
along q5 alone over its whole range from 203 to 22, then 5."""
ORDER = 2
"""The reaching products' forms: 1, `affine`, or 2, `quadratic` (the default; cross terms ε_e·ε_f kept: on the UR5's
tube 4x less excess per box of 1/4 of the range at 4.6x the time; bound 446 vs 281 after 60 s, 79 vs 204 after 300 s). With
the Cholesky solve (`solves.BASIS`), over the UR5's 64 slices at 1 ms: proved in 23 s of CPU (bound 0.63 on the start boxes)
against 26 s at order 1; on the Panda's (0.1 ms) bound 7.6 after 357 s where order 1 stays far above (`bench_panda.py`).
The Panda at 1 ms over 256 slices with the fitted margins (`design.premise_margins.fit`), the switching set included: at
order 2 proved, max_i W_i/k_i ≤ 0.80 in 82 s of CPU for the whole check (`psmc check --plant`, docs/measured/robots.md).
The Expansion (SCALES "expand") runs on the same order's forms. CPU per box at order 2 on the Panda's slices (d = 20), one
batch of 128 boxes of half a slice's width: 21 ms (20.6-22.0) with `quadratic.matmul`'s batched products, the pruned
corners of `corners.quadratic_corners` and the replays on `supports.Sparse` forms, 73-80 ms before (`bench_panda.py
--per-box 128` on the h = 1e-4 import, three pairs of runs, Dec 2026, load 2.5-3.2 on 2 cores)."""
CHUNK = 64            # boxes per batch of the quadratic forms (their arrays of d² per entry)


class RobotEnclosures:
    """A robot spec's enclosures (module docstring), over ``box`` (a `RobotBox`)."""
    kind = "manipulator"
    split = "overshoot"     # the branch and bound's axis rule (`intervals.maximize`): where the enclosure is loose

    def __init__(self, spec, plant, estimate, box, scales=None):
        if SCALES == "expand":           # α off the box's axes (`robot_scales`)
            box, scales = robot_scales.unsplit(box, scales)
        self.spec, self.plant, self.estimate, self.box = spec, plant, estimate, box
        self.scales = scales        # (lo, hi) of α (n,), or None: the nominal plant
        self.invariant = first_joint_invariant(plant) and first_joint_invariant(estimate)
        floor = 1.0 if scales is None else float(np.min(scales[0]))
        if box.scales:
            floor = float(np.min(box.lo[2 * box.n:2 * box.n + box.scales]))
        self.fn = {"M": MatrixFunction(self.nominal_plant_form, floor), "Mh": MatrixFunction(self.model_form)}
        self._last = None
        self.mismatch = ONE_PROGRAM and robot_mismatch.same_kinematics(plant, estimate)
        self.values = (recordings.parameter_values(plant), recordings.parameter_values(estimate))
        # the reaching products' forms (`products`); the rest affine. Order 2 needs every symbol a box coordinate
        # (`corners.corner_bounds`): with the scale factors affine symbols (``split=False``, not expanded) order 1
        symbols = scales is not None and not box.scales and SCALES != "expand"
        self.order = 1 if symbols else ORDER
        self.expansion = robot_scales.expansion(self, RobotEnclosures) if SCALES == "expand" else None
        self.switching = None       # h·k (n,): the input set is u's box + M̂(q)·Z (`switching_set`); None: the box

    @property
    def n(self):
        return self.box.n

    def slice_for(self, *keys):
        """(lo, hi) of X with the axes the quantities ``keys`` do not depend on collapsed to their centre
        (M̂ and the nominal M depend on q only); over slices, of each slice's box ((m, d) each)."""
        n, dim = self.n, len(self.box.lo)
        keep = np.zeros(dim, bool)
        keep[:n] = True
        lo, hi = self.box.start()
        centre = 0.5 * lo + 0.5 * hi
        return np.where(keep, lo, centre), np.where(keep, hi, centre)

    # ------------------------------------------------------------ replays
    def pin(self, lo, hi):
        """The boxes with q_1 at its centre where the dynamics do not depend on it (`first_joint_invariant`):
        the same enclosures, without the remainders of sin q_1 and cos q_1 over its width."""
        lo, hi = _boxes(lo, hi)
        if not self.invariant or not np.any(hi[:, 0] > lo[:, 0]):
            return lo, hi
        lo, hi = lo.copy(), hi.copy()
        lo[:, 0] = hi[:, 0] = 0.5 * lo[:, 0] + 0.5 * hi[:, 0]
        return lo, hi

    def _state(self, lo, hi, forms=affine):
        """(the state's inputs (2n) as ``forms``' forms, their symbols' count, every symbol's count) of the boxes: the
        state's symbols first, then one per uncertain scale factor α_b (over its whole range, never split)."""
        where = forms.symbols(lo, hi)
        state = {e: j for e, j in where.items() if e < 2 * self.n}
        extra = 0 if self.scales is None else int(np.sum(self.scales[1] > self.scales[0]))
        return forms.inputs(lo, hi, range(2 * self.n), state), len(state), len(where) + extra

    def _alphas(self, lo, hi, dx, dim, forms=affine):
        """The scale factors α_b as Affines of K boxes (symbols dx.. of dim), or None (the nominal plant):
        box coordinates (``box.scales``) or, unsplit, over their whole range (``scales``)."""
        n, k = self.n, lo.shape[0]
        if self.box.scales:
            where = forms.symbols(lo, hi)
            return forms.inputs(lo, hi, range(2 * n, 3 * n), {e: j for e, j in where.items() if e >= 2 * n}, dim)
        if self.scales is None:
            return [None] * n
        alo, ahi = (np.broadcast_to(v, (k, n)) for v in self.scales)
        wide = np.flatnonzero(self.scales[1] > self.scales[0])
        return forms.inputs(alo, ahi, range(n), {int(b): dx + j for j, b in enumerate(wide)}, dim)

    def _replay(self, recording, lo, hi, names, inputs, forms=affine):
        """({output: Affine (K, …)}, the state's symbols' count, every symbol's count) of the recording's
        ``names`` replayed on the boxes' (q, q̇) forms (inputs named ``inputs``), once per distinct (q, q̇)
        box: boxes split along α only have the same state, the same forms and the same outputs."""
        n, k = self.n, lo.shape[0]
        x, dx, dim = self._state(lo, hi, forms)
        first = inverse = None
        if k > 1:
            _, first, inverse = np.unique(np.hstack([lo[:, :2 * n], hi[:, :2 * n]]), axis=0, return_index=True,
                                          return_inverse=True)
            if len(first) < k:
                x, k = [v[first] for v in x], len(first)
            else:
                first = None
        out = replay(recording, recordings.inputs(**{inputs[0]: x[:n], inputs[1]: x[n:]}), forms.AFFINE_OPS, names)
        out = {key: as_form(v, k, dx, forms) for key, v in out.items()}
        if first is not None:
            rows = np.asarray(inverse).reshape(-1)
            out = {key: v[rows] for key, v in out.items()}
        return out, dx, dim

    def _model(self, lo, hi, derivatives=True, forms=affine):
        """M̂ (K, n, n), f̂ (K, n), ∂f̂/∂q̇ (K, n, n) as Affines (the last two None unless ``derivatives``)."""
        lo, hi = self.pin(lo, hi)
        n = self.n
        names = [f"out->A[{a}]" for a in range(n * n)]
        if derivatives:
            names += [f"out->f[{i}]" for i in range(n)] + [f"out->df_dx2[{a}]" for a in range(n * n)]
        out, dx, dim = self._replay(recordings.plant_model(self.estimate), lo, hi, names, ("x1", "x2"), forms)
        mh = forms.stack([out[f"out->A[{a}]"] for a in range(n * n)], (n, n)).pad(dim)
        if not derivatives:
            return mh, None, None
        fh = forms.stack([out[f"out->f[{i}]"] for i in range(n)], (n,)).pad(dim)
        dfh = forms.stack([out[f"out->df_dx2[{a}]"] for a in range(n * n)], (n, n)).pad(dim)
        return mh, fh, dfh

    def _plant(self, lo, hi, bias=True, forms=affine):
        """M (K, n, n) and f (K, n) of the plant at the boxes' scale factors α (f None unless ``bias``)."""
        lo, hi = self.pin(lo, hi)
        n = self.n
        names = [f"out->A{b}[{a}]" for b in range(n) for a in range(n * n)]
        names += [f"out->f{b}[{i}]" for b in range(n) for i in range(n)] if bias else []
        out, dx, dim = self._replay(recordings.body_contributions(self.plant), lo, hi, names, ("q", "qd"), forms)
        scales = self._alphas(lo, hi, dx, dim, forms)
        m = f = None
        for b in range(n):
            mb = forms.stack([out[f"out->A{b}[{a}]"] for a in range(n * n)], (n, n)).pad(dim)
            fb = forms.stack([out[f"out->f{b}[{i}]"] for i in range(n)], (n,)).pad(dim) if bias else None
            if scales[b] is not None:
                s = scales[b]
                mb = mb * forms.Affine(s.c[:, None, None], s.a[:, None, None, :], s.r[:, None, None])
                fb = fb * forms.Affine(s.c[:, None], s.a[:, None, :], s.r[:, None]) if bias else None
            m = mb if m is None else m + mb
            f = fb if f is None else (f + fb if bias else None)
        return m, f

    # ------------------------------------------------------------ what proved asks for
    def nominal_plant_form(self, lo, hi):
        """The nominal plant's M = Σ_b M_b over the boxes (K, n, n) (the α coordinates ignored): an Affine.
        Every plant of the set has M(α) = Σ_b α_b·M_b ⪰ min_b α_b·M (each M_b ⪰ 0: a body's inertia is
        positive semidefinite), so λ_min(M(α)) ≥ min α·λ_min(M): the ``floor`` of fn["M"]."""
        lo, hi = self.box.rows(lo, hi)[:2]
        with affine.quiet():
            if not self.box.scales and self.scales is None:
                return self._plant(lo, hi, bias=False)[0]
            saved = self.scales, self.box.scales
            self.scales, self.box.scales = None, 0
            try:
                return self._plant(lo, hi, bias=False)[0]
            finally:
                self.scales, self.box.scales = saved

    def model_form(self, lo, hi):
        """M̂ over the boxes (K, n, n): an Affine."""
        with affine.quiet():
            return self._model(*self.box.rows(lo, hi)[:2], derivatives=False)[0]

    @staticmethod
    def least_eigenvalue(fn):
        """λ_min over boxes for fn["M"] (times its floor: every plant of the set) or fn["Mh"] (`affine_definite`)."""
        objective = affine_definite.least_eigenvalue(fn)
        if fn.floor == 1.0:
            return objective

        def enclose(lo, hi):
            g = objective(lo, hi)
            return iv.Interval(iv.arith.down(g.lo * fn.floor), g.hi)
        return enclose

    condition = staticmethod(affine_definite.condition)

    def plant_terms(self, lo, hi):
        """(M, f = −h) of every plant of the set over the boxes: Intervals (K, n, n), (K, n)."""
        with affine.quiet():
            m, f = self._plant(*self.box.rows(lo, hi)[:2])
            return m.hull(), f.hull()

    def model_terms(self, lo, hi):
        """(M̂, f̂ = −ĥ, ∂f̂/∂q̇) over the boxes: Intervals (K, n, n), (K, n), (K, n, n)."""
        with affine.quiet():
            return tuple(x.hull() for x in self._model(*self.box.rows(lo, hi)[:2]))

    def products(self, lo, hi, c2, D, u_c, order=None, switching=False):
        """(p', Q) over the boxes as forms of ``order`` (None: ``self.order``): w = p' + Q·(u − u_c) (module
        docstring); the rest stays affine. With ``switching`` also S = Q·M̂ = A·M⁻¹·ΔM (`switching_set`)."""
        lo, hi = _boxes(lo, hi)
        forms = quadratic if (self.order if order is None else order) == 2 else affine
        with affine.quiet():
            return self._products(lo, hi, c2, D, u_c, forms, switching)

    def _products(self, lo, hi, c2, D, u_c, forms, switching=False):
        """d = M⁻¹·[Δf + ΔM·M̂⁻¹(f̂ + u_c)] + M⁻¹·ΔM·M̂⁻¹·(u − u_c), Δf = f − f̂, ΔM = M̂ − M: the
        model's error as the plant's response to the torque error at the model's acceleration, each
        M⁻¹ a solve (`affine.solve`); centred at u_c, where f̂ + u_c is small (the held gravity). Where the
        chains share their kinematics, the torque error and ΔM are one replay (`robot_mismatch`)."""
        if self.mismatch:
            return self._products_one_program(lo, hi, c2, D, u_c, forms, switching)
        mh, fh, dfh = self._model(lo, hi, forms=forms)
        m, f = self._plant(lo, hi, forms=forms)
        dm = mh - m
        k, n = lo.shape[0], self.n
        rhs = forms.columns([(fh + np.broadcast_to(u_c, (k, n)))[:, :, None], dm, dfh - np.diag(D)])
        model = forms.solve(mh, rhs)                      # M̂⁻¹ of [f̂ + u_c | ΔM | ∂f̂/∂q̇ − D], one residual
        accel, shift, amat = model[:, :, :1], forms.transpose(model[:, :, 1:n + 1]), model[:, :, n + 1:] + np.diag(c2)
        plant = forms.solve(m, forms.columns([(f - fh)[:, :, None] + forms.matmul(dm, accel), shift] + ([dm] if switching else [])))
        a, g = plant[:, :, 0], plant[:, :, 1:n + 1]          # ΔM·M̂⁻¹ = (M̂⁻¹ΔM)ᵀ (both symmetric)
        return forms.matvec(amat, a), forms.matmul(amat, g), *switched(forms, amat, plant, n, switching)

    def _products_one_program(self, lo, hi, c2, D, u_c, forms, switching=False):
        """`_products` with r = Δf + ΔM·â = (1 − κ)·u_c + τ_δ(â) and ΔM = (1 − κ)·M̂ + M_δ (`robot_mismatch`);
        M̂, f̂, M(α), τ_δ and M_δ from the one parametric program (∂f̂/∂q̇ from the model's recording)."""
        dfh = self._model(lo, hi, forms=forms)[2]
        k, n = lo.shape[0], self.n
        plo, phi = self.pin(lo, hi)
        x, dx, dim = self._state(plo, phi, forms)
        x = [v.pad(dim) for v in x]
        alphas = self._alphas(plo, phi, dx, dim, forms)
        own = (robot_mismatch.own_parameters(v, a, k, dim, forms) for v, a in zip(self.values[::-1], (None, alphas)))
        tau_h, mh = robot_mismatch.replay_parametric(self.plant, x, next(own), forms=forms)
        m = robot_mismatch.replay_parametric(self.plant, x, next(own), torque=False, forms=forms)[1]
        model = forms.solve(mh, forms.columns([(-tau_h + np.broadcast_to(u_c, (k, n)))[:, :, None], dfh - np.diag(D)]))
        accel, amat = model[:, :, 0], model[:, :, 1:] + np.diag(c2)          # â = M̂⁻¹(f̂ + u_c), f̂ = −τ̂(0)
        centre = np.ones((k, n)) if alphas[0] is None else np.stack([v.c for v in alphas], axis=1)
        kap = robot_mismatch.kappa(self.values[0], self.values[1], centre)
        params = robot_mismatch.parameters(self.values[0], self.values[1], alphas, kap, dim, forms)
        tau, md = robot_mismatch.replay_parametric(self.plant, x, params, accel, forms=forms)
        z = forms.solve(mh, md)                               # M̂⁻¹·M_δ
        rest = (1.0 - kap)[:, None]
        shift = forms.transpose(z) + rest[:, :, None] * np.eye(n)          # ΔM·M̂⁻¹ = (1 − κ)I + (M̂⁻¹M_δ)ᵀ
        held = forms.constant(u_c, k, dim) if np.ndim(u_c) == 1 else forms.constant(u_c, 1, dim)[0]   # per box: (K, n)
        rhs = tau + held.scale(rest)
        dm = [mh.scale(rest[:, :, None]) + md] if switching else []           # ΔM = (1 − κ)·M̂ + M_δ
        plant = forms.solve(m, forms.columns([rhs[:, :, None], shift] + dm))
        a, g = plant[:, :, 0], plant[:, :, 1:n + 1]
        return forms.matvec(amat, a), forms.matmul(amat, g), *switched(forms, amat, plant, n, switching)

    def _terms(self, lo, hi, c2, D, u_c, order, u=None):
        """(p, Q, sup_U |w_i| over each box, the same at each box's centre) as Intervals of the boxes, with forms
        of ``order`` (`reaching_terms`); ``u``: each box's u box (K, n, 2) and ``u_c`` their centres (K, n), or
        None: ``box.u`` for every box."""
        p, q, *s = self.products(lo, hi, c2, D, u_c, order, switching=self.switching is not None)
        with affine.quiet():
            forms = quadratic if order == 2 else affine
            offset = p - forms.matvec(q, np.broadcast_to(u_c, p.c.shape))         # p = p' − Q·u_c
            centred = self.box.u - u_c[:, None] if u is None else u - u_c[:, :, None]
            dx = len(affine.symbols(*self.pin(lo, hi)))
            box_w, centre_w = per_u_box(sup_over_u, p, q, centred, dx)
        if s:           # the switching set: + h·Σ_l |(Q·M̂)_il|·k_l (`switching_set`)
            box_w, centre_w = switching_set.widen(box_w, centre_w, s[0], self.switching, dx)
        return offset.hull(), q.hull(), box_w, centre_w

    def reaching_terms(self, c2, D):
        """("affine", p, Q, w): w = p(x) + Q(x)·u; p, Q over boxes as Intervals, and w(lo, hi) -> Interval
        (K, n) of sup_U |w_i| over each box, from the affine forms of p and Q together (`sup_over_u`).
        Asked for at the centres of the boxes it enclosed last (the branch and bound's lower estimates at
        its new boxes), w answers with the enclosures at their centres that the same forms give
        (`sup_over_u`'s ``at_centres``: rigorous, wider by the boxes' remainders) instead of a second pass."""
        if self.expansion is not None:          # every plant by expansion, the switching set's term too (`robot_scales`)
            return self.expansion.reaching_terms(c2, D)
        c2, D = (np.broadcast_to(np.asarray(v, float), (self.n,)) for v in (c2, D))
        self._last = None           # its enclosures are of these gains and this switching set
        u = self.box.u
        u_c = 0.5 * u[:, 0] + 0.5 * u[:, 1]
        centres = {}

        def found(lo, hi):
            last = self._last
            if last is not None and last[0] is lo and last[1] is hi:
                return last[2]
            step = CHUNK if self.order == 2 else max(len(lo), 1)  # the quadratic forms' arrays: d² per entry
            probes = np.all(np.sum(np.atleast_2d(hi) > np.atleast_2d(lo), axis=1) <= 1)
            order = 1 if probes else self.order      # the split rule's probes (one wide axis) at order 1 (bench_quadratic)
            if self.box.starts is not None:          # over slices: each box's own u box, from its slice coordinate
                a, b, rows = self.box.rows(lo, hi)
                mid = 0.5 * rows[:, :, 0] + 0.5 * rows[:, :, 1]
                parts = [self._terms(a[j:j + step], b[j:j + step], c2, D, mid[j:j + step], order, rows[j:j + step])
                         for j in range(0, len(a), step)]
            else:
                parts = [self._terms(lo[j:j + step], hi[j:j + step], c2, D, u_c, order) for j in range(0, len(lo), step)]
            *out, centre_w = (iv.Interval(*(np.concatenate([getattr(x[i], e) for x in parts]) for e in ("lo", "hi"))) for i in range(4))
            self._last = (lo, hi, out := tuple(out))
            centres["last"] = (0.5 * np.asarray(lo, float) + 0.5 * np.asarray(hi, float), centre_w)
            return out

        def value(lo, hi):
            last = centres.get("last")
            if lo is hi and last is not None and last[0].shape == np.shape(lo) and np.array_equal(last[0], lo):
                return last[1]
            return found(lo, hi)[2]
        return ("affine", (lambda lo, hi: found(lo, hi)[0]), (lambda lo, hi: found(lo, hi)[1]), value)


def switched(forms, amat, plant, n, switching):
    """(S,) = (A·M⁻¹ΔM,) from the plant's solve's last n columns (M⁻¹ΔM) with ``switching``; else ()."""
    return (forms.matmul(amat, plant[:, :, n + 1:]),) if switching else ()


def _boxes(lo, hi):
    return np.atleast_2d(np.asarray(lo, float)), np.atleast_2d(np.asarray(hi, float))
