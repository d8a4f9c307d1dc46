"""A plant spec's conditions as proofs over its operating set (issue 29 items 2-4).

Each condition of `plant_conditions` is decided by branch and bound on the interval enclosures
of `enclosures` (a rigorous bound, and a lower estimate at a witness point inside the set):

* ``proved``: it holds with the rigorous bound;
* ``fails at POINT``: it fails with the estimate at a point of the set (``psmc check --plant SPEC
  --at POINT`` evaluates the quantities there in floats);
* ``not proved (gap …)``: neither within the budget.

The conditions:

* sign (key "sign"): general form, inf min Re λ(B·B̂⁻¹) > 0 by a Lyapunov P per box
  (`intervals.positive_stable`); for one coordinate that is inf b/b̂ > 0, the quotient enclosed as one
  expression (narrower than b·(1/b̂)). Manipulator form: inf λ_min(M) > 0 and
  inf λ_min(M̂) > 0: then B·B̂⁻¹ = M⁻¹M̂ is similar to an SPD matrix (real positive eigenvalues);
* b̂ away from 0 (key "b_hat", general form only; the manipulator's det B̂ = 1/det M̂ check is
  vacuous and dropped): inf λ_min(B̂ᵀB̂) > 0 (B̂ nonsingular); for one coordinate inf s·b̂ > 0 with
  s the sign at the centre;
* J4 = B̂·D invertible (key "dfhat1_dx4"): follows from the b̂ (general) or M̂ ≻ 0 (manipulator) proof and D > 0;
* conditioning (several coordinates): sup cond₂(M̂) <= COND_LIMIT (cond(B̂) = cond(M̂)); general form
  sup cond₂(B̂ᵀB̂) <= COND_LIMIT²;
* reaching, per coordinate i: k_i > W_i = sup |((C2 + J2)·d)_i| over X × U, one supremum with u
  taken exactly (`intervals.AffineInU`) or, where J2 depends on u, u one more axis of the box (a
  robot's chains: `robot_enclosures`, u at the corners of its box). The sympy manipulator form (n <= 4,
  `Enclosures.taylor`) takes p and Q in the second-order Taylor form and cuts each box along its largest
  share of the Taylor remainder (``split="excess"``; measured on arm3's tube: proved in 7 s where the
  first-order form is not in 20 s); the general form keeps its first-order enclosures. The fallback, where W cannot be
  formed (a spec with no enclosure), is the sampled sum Σ_j sup|(C2 + J2)_ij|·sup|d_j| of
  `plant_conditions.reaching`, never "proved";
* sampling: h <= D_i/P_i (exact arithmetic on the gains).

Over slices (``prove_all(..., slices=)``, `plants.slices.Slices`): the conditions are proved over the union of
the slices' boxes, each at its own u box (a robot's: `robot_sets.build`; sympy forms': `expression_box`, t per
slice the times of the horizon in its phase; the branch and bound starts from the slices' boxes), every
witness in one slice, and each detail ends "[over m slices of the tube]".

``budget`` seconds (DEFAULT_BUDGET; CPU seconds of this thread, `intervals.clock`) are shared by
the bounds: each takes the time left over the bounds left, so a quick proof leaves more to the next.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from .. import intervals as iv
from . import plant_conditions as sampled
from ..intervals.bnb import OVERSHOOT_WIDTH
from ..plants.symbols import label
from .enclosures import build
from ..plants.symbols import element
from .plant_conditions import COND_LIMIT, HORIZON, PlantCheck, keys, name, quantity

DEFAULT_BUDGET = 20.0   # [s] for every bound of one spec
ROBOT_BUDGET = 300.0
"""[s] the default for a robot's spec (kind "urdf"): its reaching proof runs over hundreds of slices with second-order
forms of 2n + n symbols, and a proof stops as soon as every box is decided, so the budget is spent in full only where
a condition stays open (the issue's limit for a 6-joint arm: 5 minutes)."""


def default_budget(spec):
    """The default ``--budget`` [s] of ``spec``: ROBOT_BUDGET for a robot's (kind "urdf"), else DEFAULT_BUDGET."""
    return ROBOT_BUDGET if getattr(spec, "kind", None) == "urdf" else DEFAULT_BUDGET
RTOL = 1e-3


class Budget:
    """``seconds`` shared over ``parts`` bounds: `take` gives the next one its share of what is left."""

    def __init__(self, seconds, parts):
        self.deadline = iv.clock() + float(seconds)
        self.parts = max(int(parts), 1)

    def take(self):
        share = max(self.deadline - iv.clock(), 0.05) / self.parts
        self.parts = max(self.parts - 1, 1)
        return share


def format_point(point):
    """{"q": [...], ...} as ``q = (0.1, 0.2), qd = (…), u = (…), t = 3``."""
    def one(v):
        return f"{v:.6g}" if np.ndim(v) == 0 else ("(" + ", ".join(f"{x:.6g}" for x in v) + ")" if len(v) > 1 else f"{v[0]:.6g}")
    return ", ".join(f"{k} = {one(v)}" for k, v in point.items())


def at_argument(point):
    """The ``--at`` text of a point: ``q=0.1,0.2,qd=…,u=…,t=…`` (repr digits: it reproduces the point)."""
    return ",".join(f"{k}=" + ",".join(repr(float(x)) for x in np.atleast_1d(v)) for k, v in point.items())


def _check(name, key, bound, threshold, what, box, u_at=None, coordinates=()):
    """A PlantCheck from one Bound's verdict of ``what`` against ``threshold``."""
    v = bound.verdict(threshold, what)
    point = None
    text = v.text
    where = box.where(bound.witness) if hasattr(box, "where") else ""      # over slices: " in slice j"
    if v.status == "fails":
        point = box.split(bound.witness[:len(box.lo)])
        if u_at is not None:
            point["u"] = [float(x) for x in u_at(bound.witness)]
        text = f"fails at {format_point(point)}{where}: {what} = {bound.estimate:.8g}, threshold {threshold:.6g}"
        text += ": the loop feeds back positively" if key == "sign" and "λ_min" not in what else ""
    elif v.status == "proved":
        text += f" (estimate {bound.estimate:.6g} at {format_point(box.split(bound.witness[:len(box.lo)]))}{where})"
    holds = {"proved": True, "fails": False}.get(v.status)
    return PlantCheck(name, holds, float(bound.bound), text, key, status=v.status, point=point, coordinates=coordinates)


def _worst(name, key, checks, value):
    """One condition of several bounds: fails if one fails, proved if all are, else not proved."""
    order = {"fails": 0, "not proved": 1, "proved": 2}
    first = min(checks, key=lambda c: order[c.status])
    detail = "; ".join(c.detail for c in checks)
    return PlantCheck(name, first.holds, value, detail, key, status=first.status, point=first.point)


def _opts(budget, box, threshold, names=None):
    return dict(budget=budget.take(), rtol=RTOL, threshold=threshold, names=names or box.names)


def sign(enc, budget):
    """(the sign condition, the M̂ ≻ 0 part of it for the manipulator form or None); see the module docstring."""
    box, n = enc.box, enc.n
    if enc.kind == "manipulator":
        least = getattr(enc, "least_eigenvalue", iv.least_eigenvalue)      # a robot's own, on its affine forms
        found = [_check("", "sign", iv.minimize(least(enc.fn[k]), *enc.slice_for(k), **_opts(budget, box, 0.0)),
                        0.0, f"λ_min({label})", box) for k, label in (("M", "M"), ("Mh", "M̂"))]
        return _worst("M and M̂ positive definite: B·B̂⁻¹ = M⁻¹M̂ has real positive eigenvalues", "sign", found,
                      min(c.value for c in found)), found[1]
    b = iv.minimize(_least_real_part(enc), *enc.slice_for("B", "Bh"), **_opts(budget, box, 0.0))
    return _check(name("sign", n), "sign", b, 0.0, quantity("sign proved", n), box), None


def _least_real_part(enc):
    """min Re λ(B·B̂⁻¹) over boxes: `intervals.positive_stable` of B·B̂⁻¹; for one coordinate the quotient
    b/b̂ enclosed as one expression (positive_stable of a 1 x 1 matrix is its lower end, the same test, but
    b·(1/b̂) enclosed apart is wider and its upper end, the estimate, another number)."""
    if enc.n == 1:
        ratio = enc.make(enc.sym["B"][0, 0] / enc.sym["Bh"][0, 0])
        return lambda lo, hi: ratio.enclose(lo, hi)
    return iv.positive_stable(enc.ratio())


def b_hat(enc, budget):
    """General form: B̂ nonsingular, inf λ_min(B̂ᵀB̂) > 0; for one coordinate b̂ of one sign away from 0."""
    box = enc.box
    objective, what = _nonsingular(enc)
    b = iv.minimize(objective, *enc.slice_for("Bh"), **_opts(budget, box, 0.0))
    return _check(name("b_hat proved", enc.n), "b_hat", b, 0.0, what, box)


def _nonsingular(enc):
    """(the objective whose inf > 0 shows B̂ nonsingular, its name): λ_min(B̂ᵀB̂); for one coordinate s·b̂,
    s the sign of b̂ at the centre (b̂ itself, not its square: the bound reads in b̂'s units)."""
    box, bh = enc.box, enc.fn["Bh"]
    if enc.n == 1:
        s = 1.0 if bh.at((0.5 * box.lo + 0.5 * box.hi)[None]).mid().reshape(-1)[0] >= 0 else -1.0
        return (lambda lo, hi: bh.enclose(lo, hi)[:, 0, 0] * s), f"{'' if s > 0 else '−'}b̂"
    return iv.least_eigenvalue(_gram(bh)), "λ_min(B̂ᵀB̂)"


def _gram(fn):
    def enclose(lo, hi):
        m = fn.enclose(lo, hi)
        return iv.matmul(iv.transpose(m), m)
    return enclose


def invertible(model_check, D, kind):
    """J4 = B̂·D invertible: from the proof that B̂ (or M̂) is nonsingular, and D > 0."""
    D = np.atleast_1d(np.asarray(D, float))
    what = "M̂ ≻ 0" if kind == "manipulator" else "B̂ nonsingular"
    title = name("dfhat1_dx4 proved", len(D))
    if not np.all(D > 0):
        return PlantCheck(title, False, float(D.min()), f"D = {D.min():g} is not > 0", "dfhat1_dx4", status="fails")
    return PlantCheck(title, model_check.holds, model_check.value, f"{what} ({model_check.status}) and D > 0",
                      "dfhat1_dx4", status=model_check.status, point=model_check.point)


def conditioning(enc, budget, limit=COND_LIMIT):
    """Several coordinates (`plant_conditions.keys`): sup cond₂(B̂) <= limit (via M̂, or B̂ᵀB̂ with limit²)."""
    box = enc.box
    title = name("conditioning", enc.n, limit=limit)
    if enc.kind == "manipulator":
        b = iv.maximize(getattr(enc, "condition", iv.condition)(enc.fn["Mh"]), *enc.slice_for("Mh"), **_opts(budget, box, limit))
        return _check(title, "conditioning", b, limit, "cond₂(M̂) = cond₂(B̂)", box)
    b = iv.maximize(iv.condition(_gram(enc.fn["Bh"])), *enc.slice_for("Bh"), **_opts(budget, box, limit * limit))
    return _check(title, "conditioning", b, limit * limit, "cond₂(B̂ᵀB̂) = cond₂(B̂)²", box)


def reaching(enc, budget, c2, k, D, step=None):
    """k_i > W_i = sup |((C2 + J2)·d)_i| for every i, as one branch and bound of max_i W_i/k_i < 1
    (the enclosures of w are shared by the coordinates; see the module docstring). A robot spec with
    ``[operating_range] switching`` takes u over U + M̂(q)·Z, |z_j| <= h·k_j, h = ``step`` (`switching_set`)."""
    box, n = enc.box, enc.n
    k = np.broadcast_to(np.asarray(k, float), (n,))
    title = name("reaching proved", n)
    if box.u is None:
        return PlantCheck(title, None, None, "not proved: the spec gives no operating_range.u to bound the input over",
                          "reaching", status="not proved")
    if not np.all(k > 0):
        return PlantCheck(title, False, 0.0, f"k = {k.min():g} is not > 0 (W >= 0)", "reaching", status="fails")
    switching = bool(getattr(enc.spec, "switching", False)) and step is not None and hasattr(enc, "switching")
    if hasattr(enc, "switching"):           # a robot's enclosures: the set of this check
        enc.switching = float(step) * k if switching else None
    terms = enc.reaching_terms(c2, D)
    centre, radius = box.u.mean(axis=1), 0.5 * (box.u[:, 1] - box.u[:, 0])
    if terms[0] == "affine":
        w = terms[3] if len(terms) > 3 else iv.AffineInU(terms[1], terms[2], centre, radius)
        lo, hi, names, u_at = box.lo, box.hi, box.names, _u_worst(terms, centre, radius, k)
        if getattr(box, "starts", None) is not None:           # a robot over slices: each slice's boxes, its own u box
            (lo, hi), u_at = box.start(), _u_worst_of_slice(terms, box, k)
    else:
        w = (lambda fn: lambda a, z: iv.absolute(fn(a, z)))(terms[1])
        lo, hi = box.with_u()           # the box, or over slices each start box, with its u box as more axes
        names = box.names + tuple(element("u", j, n, "plain") for j in range(n))

        def u_at(x):
            return x[len(box.lo):]

    if switching:           # the worst u of U + M̂(q)·Z at the point, not U's corner alone
        u_at = _u_switched(u_at, terms, enc, float(step) * k, k)
    split = getattr(enc, "split", "sensitivity")      # a robot's: where its enclosure is loose; excess: the Taylor form's
    b = iv.maximize(_ratio(w, k, split == "excess"), lo, hi, budget=budget.take(), rtol=RTOL, threshold=1.0, names=names,
                    split=split, overshoot_width=getattr(enc, "overshoot_width", OVERSHOOT_WIDTH))
    check = _check(title, "reaching", b, 1.0, quantity("reaching proved", n), box, u_at)
    method = ("one supremum, u taken exactly (affine in u)" if terms[0] == "affine" else
              "one supremum, u branched on (J2 depends on u)") + (", p and Q in the Taylor form" if split == "excess" else "")
    if switching:
        method += f", u over U + M̂(q)·Z, |z_j| <= h·k_j (h = {float(step):g} s)"
    at = np.atleast_1d(w(b.witness[None], b.witness[None]).lo[0])
    values = ", ".join(f"{x:.6g}" for x in at)
    bound = ", ".join(f"{b.bound * x:.6g}" for x in k)
    detail = (f"{check.detail}; so W {'<' if check.status == 'proved' else '<='} [{bound}] (the bound times k), "
              f"W at the estimate's point = [{values}], k = [{', '.join(f'{x:g}' for x in k)}] [{method}]")
    if check.status == "fails":
        failed = "; ".join(f"{label(i, enc.spec.coordinates)}: {element('W', i, n, 'c')} >= {at[i]:.6g} "
                           f"vs k = {k[i]:g} FAILS" for i in range(n) if at[i] >= k[i])
        detail = f"{failed}; {detail}"
    return PlantCheck(title, check.holds, float(b.bound), detail, "reaching", status=check.status, point=check.point)


def _ratio(w, k, excess):
    """max_i W_i/k_i over boxes, each W_i/k_i divided in interval arithmetic (rounded outward); with ``excess``
    (``split="excess"``) also each box's shares of its excess per axis, those of its worst i (``w.shares``)."""
    def ratio(a, z):
        v = w(a, z) / iv.Interval(k)
        out = iv.Interval(v.lo.max(axis=-1), v.hi.max(axis=-1))
        if not excess:
            return out
        per = w.shares(a, z) / k[:, None]                   # (K, n, d)
        return out, per[np.arange(len(a)), np.argmax(v.hi, axis=-1)]
    return ratio


def _u_worst(terms, centre, radius, k):
    """The u of U where max_i |w_i(x, u)| is largest at a point x: c_j + r_j·sgn(Q_ij·(p + Q·c)_i), i the worst |w_i|/k_i."""
    def at(x):
        p = np.asarray(terms[1](x[None], x[None]).mid(), float)[0]
        q = np.asarray(terms[2](x[None], x[None]).mid(), float)[0]
        best, u = -1.0, centre
        for i in range(len(p)):
            s = np.sign(q[i] * (p + q @ centre)[i])
            cand = centre + radius * np.where(s == 0, 1.0, s)
            value = abs((p + q @ cand)[i]) / k[i]
            if value > best:
                best, u = value, cand
        return u
    return at


def _u_switched(u_at, terms, enc, hk, k):
    """``u_at`` (U's corner where max_i |w_i|/k_i peaks at a point x) plus M̂(q)·z, z_l = h·k_l·sgn(S_il·w_i) with
    S = Q·M̂ at x and i the worst (|w_i| + Σ_l |S_il|·h·k_l)/k_i: the point of U + M̂(q)·Z where w_i is largest."""
    def at(x):
        u = u_at(x)
        p = np.asarray(terms[1](x[None], x[None]).mid(), float)[0]
        q = np.asarray(terms[2](x[None], x[None]).mid(), float)[0]
        mh = np.asarray(enc.fn["Mh"](x[None], x[None]).mid(), float)[0]
        s, w = q @ mh, p + q @ u
        i = int(np.argmax((np.abs(w) + np.abs(s) @ hk) / k))
        z = hk * np.where(s[i] * w[i] >= 0, 1.0, -1.0)
        return u + mh @ z
    return at


def _u_worst_of_slice(terms, box, k):
    """`_u_worst` at a point x over slices, with the u box of x's slice (`robot_box.RobotBox.u_of`)."""
    def at(x):
        u = box.u_of(x)
        return _u_worst(terms, u.mean(axis=1), 0.5 * (u[:, 1] - u[:, 0]), k)(x)
    return at


def sampling(step, P, D):
    c = sampled.sampling(step, P, D)
    return PlantCheck(c.name, c.holds, c.value, c.detail, c.key, status="proved" if c.holds else "fails")


def unproved(check, reason):
    """A sampled check where no enclosure can be formed: "not proved" (or "fails" where its sample fails a
    pointwise condition), with the sampled value as the estimate."""
    status = "fails" if check.holds is False and check.key in ("sign", "b_hat", "dfhat1_dx4", "conditioning") else "not proved"
    detail = f"{'fails at a sample' if status == 'fails' else 'not proved'} ({reason}); sampled: {check.detail}"
    return PlantCheck(check.name, False if status == "fails" else None, check.value, detail, check.key,
                      coordinates=check.coordinates, status=status)


def _encode(spec, horizon, slices):
    """`enclosures.build`, over the union of ``slices``' boxes when given, and the text to add to its conditions."""
    enc, reason = build(spec, horizon, slices)
    if slices is None:
        return enc, reason, ""
    if enc is not None and getattr(enc.box, "starts", None) is not None:      # the box over the slices
        return enc, reason, f" [over {slices.count} slices of the tube]"
    return enc, reason, " [over the operating range, not its slices]"


def prove_all(spec, *, c2, k, D, P, step, horizon=HORIZON, budget=DEFAULT_BUDGET, slices=None):
    """Every condition of `plant_conditions.evaluate_all`, proved (PlantChecks with ``status`` and ``point``).

    A spec the prover cannot encode gets the sampled checks, each marked not proved, but for the sampling
    condition, checked as for any spec.

    Args:
        spec: the plant spec.
        c2: the surface's $c_2$ (a number, or n of them).
        k: the switching gain (a number, or n of them).
        D: the PD coupling's damping (a number, or n of them).
        P: the PD coupling's stiffness (a number, or n of them).
        step: the controller's sample time $h$ [s].
        horizon: t ranges over $[0, T]$, T = ``horizon`` [s], where the plant depends on time.
        budget: the seconds shared by the conditions' branch and bound.
        slices: the conditions over the union of these slices' boxes (`plants.slices.Slices`), each with its own
            u box, and their details say "over N slices of the tube"; None: over the operating range.

    Returns:
        One PlantCheck per condition, in the order of `plant_conditions.evaluate_all`.
    """
    enc, reason, over = _encode(spec, horizon, slices)
    if enc is None:
        return [unproved(c, reason) if c.key != "sampling" else sampling(step, P, D)
                for c in sampled.evaluate_all(spec, c2=c2, k=k, D=D, P=P, step=step, horizon=horizon)]
    listed = keys(spec.n, drop=("b_hat",) if enc.kind == "manipulator" else ())
    bounds = {"sign": 2 if enc.kind == "manipulator" else 1, "b_hat": 1, "conditioning": 1, "reaching": 1}
    share = Budget(budget, sum(bounds.get(key, 0) for key in listed))
    first, model = sign(enc, share)
    model = model if enc.kind == "manipulator" else b_hat(enc, share)
    checks = {"sign": lambda: first, "b_hat": lambda: model, "dfhat1_dx4": lambda: invertible(model, D, enc.kind),
              "conditioning": lambda: conditioning(enc, share), "reaching": lambda: reaching(enc, share, c2, k, D, step),
              "sampling": lambda: sampling(step, P, D)}
    return [replace(c, detail=c.detail + over) if over and key != "sampling" else c
            for key, c in ((key, checks[key]()) for key in listed)]
