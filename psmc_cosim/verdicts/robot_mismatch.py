"""The model's torque error as one program over boxes (`robot_enclosures`' d; issue 29 "Speed").

d needs r = Δf + ΔM·â (Δf = f − f̂, ΔM = M̂ − M, â = M̂⁻¹(f̂ + u_c) the model's acceleration) and ΔM.
Formed as differences of the plant's and the model's enclosures, their remainders add while the
values cancel: on the UR5's tube the enclosure of r was 2.7e5 times its true variation (r is nearly
constant: the model's masses are the plant's times 1.2), and d's 130 times. Here instead, by the
linearity of RNEA and CRBA in the bodies' inertial parameters π_b (`robots.recordings.parametric`),

    M̂â − f̂ = u_c (the definition of â), so r = τ_{π̂}(â) − τ_{π(α)}(â) = (1 − κ)·u_c + τ_δ(â),
    ΔM = (1 − κ)·M̂ + M_δ,   δ_b = κ·π̂_b − α_b·π_b,

for any number κ (exact identities), where τ_δ and M_δ are the RNEA (at q̈ = â) and CRBA of the chain
with the parameters δ: one replay, whose remainders scale with δ. κ is the least-squares ratio of the
plant's masses (at the box's centre of α) to the model's, so δ holds only the part of the mismatch
that no common factor explains (for a model whose bodies are the plant's scaled alike, the spread of
α over the box). κ is rounded to 20 bits, so that 1 − κ is exact.
"""
from __future__ import annotations

import numpy as np

from ..robots import recordings
from ..robots.tape import replay
from . import affine
from .robot_box import as_form


def kappa(plant_values, model_values, alpha_centre):
    """κ (K,) of the boxes: Σ_b α_b·m_b·m̂_b / Σ_b m̂_b², rounded to 20 bits (1 − κ exact); 1 where the model
    has no mass."""
    m = np.array([p[0] for p in plant_values])
    mh = np.array([p[0] for p in model_values])
    den = float(np.sum(mh * mh))
    if not den > 0:
        return np.ones(alpha_centre.shape[0])
    raw = (alpha_centre * (m * mh)[None, :]).sum(axis=1) / den
    return np.round(raw * 2.0 ** 20) / 2.0 ** 20


def parameters(plant_values, model_values, alphas, kap, d, forms=affine):
    """δ_b = κ·π̂_b − α_b·π_b as Affines (K,) with d symbols: per body the 13 inputs of `recordings.parametric`
    (``alphas[b]`` an Affine of α_b, or None: α_b = 1)."""
    k = kap.shape[0]
    kap_form, one = forms.Affine(*_exact(kap, k, d)), forms.constant(1.0, k, d)
    out = []
    for b, (pi, pih) in enumerate(zip(plant_values, model_values)):
        alpha = one if alphas[b] is None else alphas[b]
        out.append([kap_form.scale(np.full(k, float(xh))) - alpha.scale(np.full(k, float(x))) for x, xh in zip(pi, pih)])
    return out


def own_parameters(values, alphas, k, d, forms=affine):
    """Per body the 13 inputs of `recordings.parametric` as Affines (K,) with d symbols: the floats ``values``
    exact (``alphas`` None), or times α_b (``alphas[b]`` an Affine, or None: α_b = 1)."""
    one = forms.constant(1.0, k, d)
    return [[(one if alphas is None or alphas[b] is None else alphas[b]).scale(np.full(k, float(x))) for x in row]
            for b, row in enumerate(values)]


def replay_parametric(chain, x, params, accel=None, torque=True, forms=affine):
    """(τ(q̈) (K, n) or None, M (K, n, n)) as Affines: `recordings.parametric` of ``chain`` (the plant's; the model's
    kinematics are the same) on the state's forms ``x`` (2n), the parameters ``params`` and q̈ = ``accel``
    (K, n; None: 0), τ only with ``torque``. The model's M̂ and f̂ = −τ(0), the plant's M(α) and the error's
    τ_δ(â), M_δ all come from this one program, so the identities of the module docstring hold for the
    functions enclosed (a recording with the chain's constants folded in would round them otherwise)."""
    n = chain.n
    k, d = x[0].c.shape[0], x[0].d
    qdd = [forms.constant(0.0, k, d) for _ in range(n)] if accel is None else [accel[:, i] for i in range(n)]
    inputs = recordings.inputs(q=x[:n], qd=x[n:], qdd=qdd)
    inputs.update({f"p{b}[{j}]": v for b, row in enumerate(params) for j, v in enumerate(row)})
    names = ([f"tau[{i}]" for i in range(n)] if torque else []) + [f"out->A[{a}]" for a in range(n * n)]
    out = replay(recordings.parametric(chain), inputs, forms.AFFINE_OPS, names)
    tau = forms.stack([as_form(out[f"tau[{i}]"], k, d, forms) for i in range(n)], (n,)) if torque else None
    m = forms.stack([as_form(out[f"out->A[{a}]"], k, d, forms) for a in range(n * n)], (n, n))
    return tau, m


def _exact(value, k, d):
    """(c, a, r) of the exact form of the floats (K,), one per box, over K boxes with d symbols (a float
    alone: `affine.constant`)."""
    c = np.array(np.broadcast_to(np.asarray(value, float), (k,)))
    return c, np.zeros((k, d)), np.zeros(k)


def same_kinematics(plant, estimate):
    """Whether the two chains differ in their bodies' inertias only (the identities need one kinematics)."""
    if plant.n != estimate.n or not np.array_equal(np.asarray(plant.gravity, float), np.asarray(estimate.gravity, float)):
        return False
    for a, b in zip(plant.joints, estimate.joints):
        if a.prismatic != b.prismatic or not all(np.array_equal(np.asarray(getattr(a, f)), np.asarray(getattr(b, f)))
                                                 for f in ("axis", "rotation", "translation")):
            return False
    return True


def first_joint_invariant(model):
    """Whether M(q) and h(q, q̇) do not depend on q_1: the first joint is revolute about an axis (in
    the base frame) parallel to gravity (or gravity is 0). Turning the whole chain about the gravity
    line through a point of the fixed base changes neither its kinetic nor its potential energy, so
    the dynamics in joint coordinates are the same at every q_1 (the enclosures then evaluate q_1 at
    its centre: the interval forms of sin q_1, cos q_1 would only add remainders)."""
    joint = model.joints[0]
    if joint.prismatic:
        return False
    axis = joint.rotation @ joint.axis
    g = np.asarray(model.gravity, float)
    return bool(np.linalg.norm(np.cross(axis, g)) <= 1e-12 * np.linalg.norm(g))
