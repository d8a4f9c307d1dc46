"""The default gains of a robot's plant spec (``psmc plant import``, `spec_writer`): the rule.

Per joint, for the sample time h (every analytic condition holds by construction,
and the premise run of `psmc check` verifies the rest). A bandwidth scale σ (1, 1/2, 1/4, …):
- error dynamics ë + c2·ė + c1·e = 0 critically damped at ωn = σ·min(50 rad/s, 0.05/h):
  c1 = ωn², c2 = 2ωn (both > 0, so M of (11) is Hurwitz; ωn·h ≤ 0.05);
- PD coupling: a critically damped spring-damper at ωc = σ·min(100 rad/s, 0.1/h) on the joint's
  smallest effective inertia m_i = min over the q range of 1/(M̂(q)⁻¹)_ii (sampled):
  D = 2·m_i·ωc, P = m_i·ωc², so D/P = 2/ωc ≥ 20h (the sampling condition h ≤ D/P);
- the proxy starts holding the arm against the model's gravity: p0 = q0 + ĝ(q0)/P (`holding_proxy`);
- λ = 0.5/h (|s| halves per sample), m_p = 1;
- k from the reaching need on the operating set, the reference's tube (`plants.tube`):
  k_i = K_MARGIN·W_i with W_i = sup|((C2 + J2)·d)_i| (`switching_gains`, `tube_bounds.reaching_need`),
  d the model's error for every plant of the stated uncertainty set (each body's mass and inertia
  ±10 % by default, a payload; `tube_bounds.Uncertainty`), so k > 0 even for an exact model. The
  supremum over the tube's states is sampled (STATE_SAMPLES random states, the reference's own and
  the centre) and exact over the u box (d is affine in u); K_MARGIN covers the sampling;
- the price of k is the sampled band: after reaching u chatters by about h·M̂·k (DESIGN.md
  section 4), so σ is the largest scale whose predicted chatter h·max_q Σ_j |M̂_ij(q)|·k_j
  (`chatter`) stays within CHATTER of each joint's effort limit: the torque stays off the limits
  the Plant applies, where the sampled bound the premise run checks no longer holds.
`spec_writer.choose_gains` applies the rule to a spec's data. The bandwidths (50 and 100 rad/s)
are the reference's needs (sines of period 2 s), not the step's: a finer step keeps them and buys a smaller chatter.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import PsmcError
from ..robots.dynamics import Data, crba, gravity
from .tube_bounds import reaching_need

# the rule's constants (module docstring): ωn = σ·min(WN_MAX, WN_H/h), ωc = σ·min(WC_MAX, WC_H/h),
# λ = LAMBDA_H/h, k = K_MARGIN·(the reaching bound) or K, chatter <= CHATTER·effort
WN_MAX, WN_H, WC_MAX, WC_H, LAMBDA_H, K, K_MARGIN = 50.0, 0.05, 100.0, 0.1, 0.5, 1.0, 1.25
CHATTER = 0.75   # the predicted chatter at most this fraction of the effort limit
SCALES = tuple(2.0 ** -i for i in range(9))    # the bandwidth scales σ tried, widest first
r"""The bandwidth scales $\sigma = 1, 1/2, \dots, 2^{-8}$ the rule tries, widest first."""


class GainRuleError(PsmcError):
    """A sample time the rule cannot design gains for."""


def mass_samples(model, q_ranges, samples=64, seed=0):
    """M(q) at the points the rule takes its extrema over: the range's centre and ``samples``
    uniform random points (``seed``), as an array (points, n, n)."""
    data, rng = Data(model), np.random.default_rng(seed)
    lo, hi = np.array(q_ranges).T
    points = [0.5 * (lo + hi)] + list(rng.uniform(lo, hi, (samples, model.n)))
    return np.array([crba(model, data, q) for q in points])


def effective_inertias(model, q_ranges):
    """m_i = min over the sampled q (`mass_samples`) of 1/(M(q)⁻¹)_ii: the inertia joint i sees
    when the others move freely."""
    return np.min([1.0 / np.diag(np.linalg.inv(M)) for M in mass_samples(model, q_ranges)], axis=0)


def gains(model, q_ranges, step, scale=1.0):
    """The default controller gains per joint for the sample time ``step`` and the bandwidth scale
    σ = ``scale``, with k = K (module docstring; `switching_gains` gives k)."""
    if not (isinstance(step, int | float) and math.isfinite(step) and step > 0):
        raise GainRuleError(f"the sample time h must be a finite number > 0, got {step!r}")
    wn, wc = scale * min(WN_MAX, WN_H / step), scale * min(WC_MAX, WC_H / step)
    m = effective_inertias(model, q_ranges)
    n = model.n
    return {"P": list(m * wc ** 2), "D": list(2.0 * m * wc), "c1": [wn ** 2] * n, "c2": [2.0 * wn] * n,
            "lambda": [LAMBDA_H / step] * n, "k": [K] * n, "m_p": [1.0] * n}


def switching_gains(estimate, plants, states, u_box, c2, D):
    """k_i = K_MARGIN·W_i, W_i = sup|((C2 + J2)·d)_i| sampled on the tube's ``states`` (q, q̇),
    over the ``plants`` (the uncertainty set) and the u box ``u_box`` (`tube_bounds.reaching_need`);
    K where W_i = 0 (an exact model and no uncertainty)."""
    need = reaching_need(estimate, plants, *states, u_box, c2, D)
    return [K_MARGIN * w if w > 0 else K for w in need]


def chatter(model, q_ranges, k, step):
    """h·max_q Σ_j |M̂_ij(q)|·k_j per joint (q as in `mass_samples`): the torque's predicted
    chatter after reaching, as u = P(p − q) + D(ṗ − q̇) moves by D·h·(B̂D)⁻¹·k = h·M̂·k per sample."""
    return step * np.max(np.abs(mass_samples(model, q_ranges)) @ np.asarray(k, float), axis=0)


def holding_proxy(model, q0, P):
    """p0 = q0 + ĝ(q0)/P per joint: the proxy starts where the PD coupling u = P(p − q) holds the
    arm against the model's gravity, so that at t = 0 f̂1 = M̂⁻¹(u − ĝ) = 0 (without it the first
    samples see f̂1 = −M̂⁻¹ĝ, s of order |ĝ|/M̂, and the actuators saturate)."""
    q0 = np.asarray(q0, dtype=float)
    return list(q0 + gravity(model, Data(model), q0) / np.asarray(P, dtype=float))
