"""Interval enclosures of a spec's model error and matrices over its operating box (the docs' Concepts: verdicts that are proofs).

From the same sympy forms A·q̈ = f + B·u + d the FMUs are generated from (`plants.dynamics.
Expressions`), over the box X of x = (q, q̇[, t]) (q, q̇ from operating_range, t in [0, horizon]
when an expression depends on it) and u in operating_range.u:

* the model error d = q̈ − f̂1 = a(x) + G(x)·u, a = (f − f̂) + d_true, G = B − B̂ in q̈ form;
  manipulator form (A = M, B = I): G = M⁻¹ − M̂⁻¹ = M⁻¹·(M̂ − M)·M̂⁻¹ and
  a = M⁻¹·(f + d − f̂) + G·f̂ (differences first: their partials are small, so the enclosures are tight);
* A = C2 + J2 with J2 = ∂F/∂q̇ − B̂·D, F = f̂ + B̂·u (manipulator: J2 = M̂⁻¹·(∂f̂/∂q̇ − D));
* w = A·d = p(x) + Q(x)·u with p = A·a, Q = A·G when B̂ does not depend on q̇ (`intervals.AffineInU`
  takes u's extremes exactly); else w over (x, u), u one more coordinate of the box;
* M, M̂ (manipulator) or B, B̂ (general), and B·B̂⁻¹.

General-form quantities are single sympy expressions (`intervals.IntervalFunction`: natural ∩
mean-value form); the manipulator form's inverses are adj(M)/det(M) (n <= 4) or interval inverses, and the products interval matrices.
Over the slices of a tube (`build(..., slices=)`), X is the union of the slices' boxes (q, q̇[, t]), each with
its own u box, and one more coordinate, the slice's index (`expression_box`, which also says what t range
each slice gets).
A robot spec (kind "urdf") has no sympy forms: `build` returns `robot_sets.build`'s enclosures
of its chains' recordings (the same interface, kind "manipulator").
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy

from .. import intervals as iv
from ..intervals.bnb import OVERSHOOT_WIDTH
from ..plants.spec import T
from ..plants.naming import elements
from ..plants.symbols import state_symbols
from . import robot_sets
from .expression_box import Box, SlicedAffine, over_state, sliced

ADJUGATE_LIMIT = 4   # n up to which M⁻¹ is enclosed as adj(M)/det(M) (see Enclosures.inverse)
TAYLOR_OVERSHOOT_WIDTH = 0.25   # Enclosures.overshoot_width with the Taylor form


def _u_symbols(n):
    return tuple(sympy.Symbol(name, real=True) for name in elements("u", n, "c"))


@dataclass
class Enclosures:
    """A spec's interval functions (see the module docstring); ``kind`` "general" or "manipulator".

    ``raw``: the IntervalFunctions over the state's boxes (q, q̇[, t]); ``fn``: the same over boxes of X, what
    the objectives take (over slices each a `expression_box.StateFunction`, which drops the slice coordinate;
    else the same objects)."""
    spec: object
    kind: str
    box: Box
    symbols: tuple
    constants: dict
    fn: dict = field(default_factory=dict)
    sym: dict = field(default_factory=dict)
    raw: dict = field(default_factory=dict)

    @property
    def n(self):
        return self.box.n

    def slice_for(self, *keys):
        """(lo, hi) of X with every axis the functions ``keys`` (of ``fn``) do not depend on collapsed
        to its centre: the same supremum (those axes change nothing), fewer axes to split and sample."""
        used = set()
        for key in keys:
            used |= set().union(*(sympy.sympify(e).free_symbols for e in self.fn[key].exprs))
        keep = np.array([s in used for s in self.symbols])
        if self.box.starts is not None:         # over slices: each slice's start boxes, (S, d) each
            return self.box.collapse(keep)
        centre = 0.5 * self.box.lo + 0.5 * self.box.hi
        return np.where(keep, self.box.lo, centre), np.where(keep, self.box.hi, centre)

    def compile(self, exprs, extra=()):
        """The IntervalFunction of ``exprs`` over the state's boxes (then ``extra``'s axes)."""
        return iv.IntervalFunction(exprs, self.symbols + tuple(extra), self.constants)

    def make(self, exprs, extra=()):
        """The IntervalFunction of ``exprs`` over boxes of X (`compile`, over slices without their coordinate)."""
        return over_state(self.compile(exprs, extra), self.box)

    # ------------------------------------------------------------ matrices
    def model_matrix(self):
        """M̂ (manipulator) or B̂ (general), an IntervalFunction (K, n, n)."""
        return self.fn["Mh"] if self.kind == "manipulator" else self.fn["Bh"]

    def plant_matrix(self):
        return self.fn["M"] if self.kind == "manipulator" else self.fn["B"]

    def ratio(self):
        """B·B̂⁻¹ over boxes of X (general form): an enclosure function (K, n, n)."""
        b, bh = self.raw["B"], self.raw["Bh"]

        def enclose(lo, hi):
            lo, hi = self.box.drop(lo, hi)
            inv = iv.inverse_mean_value(bh, bh.gradient(), lo, hi) if bh.gradient() is not None else iv.inverse(bh(lo, hi))
            return iv.matmul(b.enclose(lo, hi), inv)
        return enclose

    def inverse(self, key, lo, hi):
        """M⁻¹ (key "M") or M̂⁻¹ ("Mh") over boxes of the state: adj(M)/det(M), each enclosed in the mean-value form
        (n <= ADJUGATE_LIMIT: measured on a 3-link arm, 100x narrower than `intervals.inverse_mean_value`
        on boxes of 3 % of the range), else `intervals.inverse_mean_value`."""
        fn = self.raw
        if f"adj_{key}" not in fn:
            return iv.inverse_mean_value(fn[key], fn[key].gradient(), lo, hi)
        adj, det = fn[f"adj_{key}"].enclose(lo, hi), fn[f"det_{key}"].enclose(lo, hi)
        return adj / iv.Interval(det.lo[:, None, None], det.hi[:, None, None])

    # ------------------------------------------------------------ the model error and w
    def error_parts(self):
        """(a(lo, hi) (K, n), G(lo, hi) (K, n, n)) over boxes of X: d = a + G·u."""
        if self.kind == "general":
            a, g = self.fn["a"], self.fn["G"]
            return (lambda lo, hi: a.enclose(lo, hi)[..., 0]), g.enclose
        fn = self.raw

        def parts(lo, hi):
            lo, hi = self.box.drop(lo, hi)
            m_inv, mh_inv = self.inverse("M", lo, hi), self.inverse("Mh", lo, hi)
            g = iv.matmul(iv.matmul(m_inv, fn["dM"].enclose(lo, hi)), mh_inv)
            df, fh = (fn[k].enclose(lo, hi)[..., 0] for k in ("df", "fh"))
            return iv.matvec(m_inv, df) + iv.matvec(g, fh), g, mh_inv
        return (lambda lo, hi: parts(lo, hi)[0]), (lambda lo, hi: parts(lo, hi)[1])

    @property
    def taylor(self):
        """Whether reaching's p and Q take the second-order Taylor form (`reaching_terms`): the manipulator
        form with M⁻¹ and M̂⁻¹ as adj/det (n <= ADJUGATE_LIMIT), whose pieces are sympy expressions with
        Hessians. The general form keeps its first-order (natural ∩ mean-value) enclosures."""
        return self.kind == "manipulator" and "adj_M" in self.raw

    @property
    def split(self):
        """The reaching branch and bound's split rule (`intervals.splits`): "excess" (each box cut along its
        largest share of the Taylor remainder) with the Taylor form, else "sensitivity"."""
        return "excess" if self.taylor else "sensitivity"

    @property
    def overshoot_width(self):
        """``split="excess"``'s fallback (a box whose remainder is unbounded) is "overshoot" on thin boxes of
        this part of X (measured on arm3: the default 0.02 splits q̇ too early)."""
        return TAYLOR_OVERSHOOT_WIDTH if self.taylor else OVERSHOOT_WIDTH

    def reaching_terms(self, c2, D, centred=False, taylor=None):
        """("affine", p, Q) with w = p(x) + Q(x)·u, or ("joint", w) with w over (x, u) boxes. ``taylor``
        (default: `taylor`, where it applies): p and Q in `intervals.jets.taylor_centred` form (the first-order
        term exact at the centre, the excess in the Hessian's: measured on arm3, 3x narrower than ``centred`` on
        boxes of 3 %), returned as ("affine", p, Q, w) with w an `ExcessAffine` over operating_range.u (its
        ``shares`` for ``split="excess"``; without a u range, the 3-tuple). ``centred`` (manipulator form,
        n <= ADJUGATE_LIMIT, taylor False): p and Q in `intervals.jets.centred` form (excess second order).
        Over slices (with a u range) always the 4-tuple, w an `expression_box.SlicedAffine` (each box at its slice's
        u box); every function takes boxes of X."""
        c2, D = (np.broadcast_to(np.asarray(v, float), (self.n,)) for v in (c2, D))
        if self.kind == "general":
            return self._general_terms(c2, D)
        fn = self.raw
        taylor = self.taylor if taylor is None else bool(taylor and self.taylor)
        last = []           # AffineInU asks for Q, then p (then the shares), of the same boxes: compute them once

        def pq(lo, hi):
            if last and last[0] is lo and last[1] is hi:
                return last[2]
            last[:] = [lo, hi, products(*self.box.drop(lo, hi))]
            return last[2]

        def products(lo, hi):
            if taylor:
                out = iv.jets.taylor_centred(lambda get: _pq(get, c2, D), {k: fn[k] for k in PQ_PIECES}, lo, hi, shares=True)
                return out[0] + (out[1],)
            if centred and "adj_M" in fn:
                return iv.jets.centred(lambda get: _pq(get, c2, D), {k: fn[k] for k in PQ_PIECES}, lo, hi)
            m_inv, mh_inv = self.inverse("M", lo, hi), self.inverse("Mh", lo, hi)
            g = iv.matmul(iv.matmul(m_inv, fn["dM"].enclose(lo, hi)), mh_inv)
            a = iv.matvec(m_inv, fn["df"].enclose(lo, hi)[..., 0]) + iv.matvec(g, fn["fh"].enclose(lo, hi)[..., 0])
            inner = fn["dfh_dqd"].enclose(lo, hi) - iv.Interval(np.diag(D))
            amat = iv.matmul(mh_inv, inner) + iv.Interval(np.diag(c2))
            return iv.matvec(amat, a), iv.matmul(amat, g)
        p_fn, q_fn = (lambda lo, hi: pq(lo, hi)[0]), (lambda lo, hi: pq(lo, hi)[1])
        u = self.box.u
        if self.box.starts is not None and u is not None:      # over slices: each box at its slice's u box
            return "affine", p_fn, q_fn, SlicedAffine(p_fn, q_fn, self.box, (lambda lo, hi: pq(lo, hi)[2]) if taylor else None)
        if not taylor or u is None:
            return "affine", p_fn, q_fn
        w = ExcessAffine(p_fn, q_fn, u.mean(axis=1), 0.5 * (u[:, 1] - u[:, 0]), lambda lo, hi: pq(lo, hi)[2])
        return "affine", p_fn, q_fn, w

    def _general_terms(self, c2, D):
        s = self.sym
        us = _u_symbols(self.n)
        fh_qd = s["fh"].jacobian(s["qd"])
        bh_u = s["Bh"] * sympy.Matrix(us)
        j2 = fh_qd + bh_u.jacobian(s["qd"]) - s["Bh"] * sympy.diag(*[sympy.Float(x) for x in D])
        amat = sympy.diag(*[sympy.Float(x) for x in c2]) + j2
        if not any(e.has(*us) for e in amat):
            p, q = self.make(amat * s["a"]), self.make(amat * s["G"])
            def p_fn(lo, hi):
                return p.enclose(lo, hi)[..., 0]
            if self.box.starts is not None and self.box.u is not None:     # over slices: each box at its slice's u box
                return "affine", p_fn, q.enclose, SlicedAffine(p_fn, q.enclose, self.box)
            return "affine", p_fn, q.enclose
        w = self.make(amat * (s["a"] + s["G"] * sympy.Matrix(us)), us)      # over slices: (x, slice, u), the slice dropped
        return "joint", (lambda lo, hi: w.enclose(lo, hi)[..., 0])


class ExcessAffine(iv.AffineInU):
    """`intervals.AffineInU` of the Taylor form's p and Q, with each box's shares of its excess per axis
    (``split="excess"``): ``remainders(lo, hi)`` -> (p's, Q's `intervals.taylor.remainder_shares`)."""

    def __init__(self, offset, gain, centre, radius, remainders):
        super().__init__(offset, gain, centre, radius)
        self.remainders = remainders

    def shares(self, lo, hi):
        """(K, n, d) floats: component i's share along axis j, p's plus Q's weighted by max |u| over U."""
        sp, sq = self.remainders(lo, hi)
        return sp + np.sum(sq * (np.abs(self.centre) + self.radius)[:, None], axis=-2)


PQ_PIECES = ("adj_M", "det_M", "adj_Mh", "det_Mh", "dM", "df", "fh", "dfh_dqd")


def _pq(get, c2, D):
    """``products`` of `Enclosures.reaching_terms` from the pieces ``get(key)`` (Intervals or Jets)."""
    jets = iv.jets
    m_inv = get("adj_M") / jets.per_box(get("det_M"), 2)
    mh_inv = get("adj_Mh") / jets.per_box(get("det_Mh"), 2)
    g = jets.matmul(jets.matmul(m_inv, get("dM")), mh_inv)
    a = jets.matvec(m_inv, get("df")[..., 0]) + jets.matvec(g, get("fh")[..., 0])
    amat = jets.matmul(mh_inv, get("dfh_dqd") - iv.Interval(np.diag(D))) + iv.Interval(np.diag(c2))
    return jets.matvec(amat, a), jets.matmul(amat, g)


def _has_t(*matrices):
    return any(m is not None and any(sympy.sympify(e).has(T) for e in m) for m in matrices)


def build(spec, horizon, slices=None):
    """(Enclosures, None) for a spec with sympy forms, or (None, the reason) for one without; with ``slices``
    (`plants.slices.Slices`) over the union of the slices' boxes, each with its own u box (a robot spec's:
    `robot_sets.build`; the sympy forms': `expression_box.sliced`, t per slice as its docstring says)."""
    forms = getattr(spec, "forms", None)
    if forms is None:
        return None, "no interval enclosure: the spec gives its numeric functions only, no sympy forms"
    plant, model = forms["plant"], forms["model"]
    if plant.kind == "urdf" and hasattr(spec.dynamics, "robot"):
        return robot_sets.build(spec, horizon, slices=slices)
    if plant.kind not in ("general", "manipulator") or model.kind != plant.kind:
        return None, (f"no interval enclosure of a {plant.kind} spec's dynamics (a robot's chains are not sympy "
                      "expressions here)")
    n = spec.n
    qs, qds = state_symbols(n)
    has_t = _has_t(plant.A, plant.f, plant.B, plant.d)
    symbols = qs + qds + ((T,) if has_t else ())
    names = (*elements("q", n, "plain"), *elements("qd", n, "plain"))
    names += ("t",) if has_t else ()
    r = spec.ranges
    lo = np.concatenate([np.asarray(r["q"], float)[:, 0], np.asarray(r["qd"], float)[:, 0]] + ([[0.0]] if has_t else []))
    hi = np.concatenate([np.asarray(r["q"], float)[:, 1], np.asarray(r["qd"], float)[:, 1]]
                        + ([[float(horizon)]] if has_t else []))
    u = None if r.get("u") is None else np.asarray(r["u"], float)
    constants = dict(spec.values("plant")) | dict(spec.values("model"))
    box = Box(n, names, lo, hi, u, has_t) if slices is None else sliced(n, names, slices, has_t, horizon)
    enc = Enclosures(spec, plant.kind, box, symbols, constants)
    try:
        _functions(enc, plant, model, sympy.Matrix(qds))
    except iv.UnsupportedExpression as exc:
        return None, f"no interval enclosure: {exc}"
    return enc, None


def _functions(enc, plant, model, qd):
    """The IntervalFunctions each form needs (``enc.fn``) and its sympy pieces (``enc.sym``)."""
    d = plant.d if plant.d is not None else sympy.zeros(enc.n, 1)
    if enc.kind == "general":
        a = plant.f + d - model.f
        g = plant.B - model.B
        enc.sym = {"B": plant.B, "fh": model.f, "Bh": model.B, "a": a, "G": g, "qd": qd}
        enc.raw = {"B": enc.compile(plant.B), "Bh": enc.compile(model.B), "a": enc.compile(a), "G": enc.compile(g),
                   "fh": enc.compile(model.f)}
        enc.fn = {key: over_state(fn, enc.box) for key, fn in enc.raw.items()}
        return
    if plant.B != sympy.eye(enc.n) or model.B != sympy.eye(enc.n):
        raise iv.UnsupportedExpression("a manipulator form with B other than the identity")
    enc.sym = {}
    enc.raw = {"M": enc.compile(plant.A), "Mh": enc.compile(model.A), "dM": enc.compile(model.A - plant.A),
               "df": enc.compile(plant.f + d - model.f), "fh": enc.compile(model.f),
               "dfh_dqd": enc.compile(model.f.jacobian(qd))}
    if enc.n <= ADJUGATE_LIMIT:
        for key, m in (("M", plant.A), ("Mh", model.A)):
            enc.raw[f"adj_{key}"], enc.raw[f"det_{key}"] = enc.compile(m.adjugate()), enc.compile(m.det())
    enc.fn = {key: over_state(fn, enc.box) for key, fn in enc.raw.items()}
    if any(e.has(*qd) for e in model.A):
        raise iv.UnsupportedExpression("a model M̂ that depends on q̇")
