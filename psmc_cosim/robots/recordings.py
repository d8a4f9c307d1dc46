"""A chain's dynamics recorded once: `algorithms`' RNEA and CRBA run on `tape.Var`s, the chain's
constants folded in and shared values computed once. Each `tape.Recording` is both the
straight-line C of a generated function (``emit``, `codegen_c`) and what Python evaluates
(``tape.replay`` with floats, `dynamics`; or with another scalar type, such as intervals):

- `plant_dynamics`: inputs ``q[i]``, ``qd[i]``; outputs ``out->A[i*n+k]`` = M(q)_ik and
  ``out->f[i]`` = −h_i(q, q̇), h = C(q, q̇)q̇ + g(q);
- `plant_model`: inputs ``x1[i]`` = q_i, ``x2[i]`` = q̇_i; the outputs of `plant_dynamics` and the
  exact partials by forward-mode `tape.Dual`s: n passes seeded in q_j (``out->df_dx1[i*n+j]`` =
  −∂h_i/∂q_j and ``out->dA_dx1[j][i*n+k]`` = ∂M_ik/∂q_j) and n seeded in q̇_j
  (``out->df_dx2[i*n+j]`` = −∂h_i/∂q̇_j); the value parts of every pass are the same statements
  (hash-consed);
- `inverse_dynamics`: inputs ``q[i]``, ``qd[i]``, ``qdd[i]``; outputs ``tau[i]``, the RNEA's τ;
- `body_contributions`: inputs ``q[i]``, ``qd[i]``; per moving body b the outputs ``out->A{b}[i*n+k]``
  and ``out->f{b}[i]`` of `plant_dynamics` for the chain with only body b's inertia (the others
  massless). RNEA and CRBA are linear in the bodies' inertias (gravity included), so M = Σ_b M_b,
  h = Σ_b h_b, and the chain with body b's mass and inertia scaled by α_b has M = Σ_b α_b·M_b,
  h = Σ_b α_b·h_b: the scale factors enter as numbers of any type (intervals: an uncertain plant);
- `parametric`: inputs ``q[i]``, ``qd[i]``, ``qdd[i]`` and each body's inertial parameters ``p{b}[k]``
  (k = 0: m, 1-3: h = m·c, 4-12: Ibar about the frame origin row by row, `PARAMETERS`); outputs
  ``tau[i]`` (the RNEA's τ) and ``out->A[i*n+k]`` (the CRBA's M) of the chain with those parameters.
  Both are linear in the parameters, so at the difference π̂ − π of two chains' parameters (same
  kinematics) they give τ̂ − τ and M̂ − M as one program, without the difference of two results.

A Model is immutable, so each recording is made once per Model (the last 32 are kept). To replay
one on another scalar type: ``tape.replay(plant_dynamics(model), inputs(q=Q, qd=QD), ops)`` with
Q, QD sequences of n values of that type.
"""
from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

from . import algorithms
from .model import Body
from .tape import Dual, Recording, Tape

CACHED = 32


@lru_cache(maxsize=CACHED)
def plant_dynamics(model):
    """The Recording of M(q) and f = −h(q, q̇) (module docstring)."""
    tape, n = Tape(), model.n
    q = [tape.input(f"q[{i}]") for i in range(n)]
    qd = [tape.input(f"qd[{i}]") for i in range(n)]
    kin = algorithms.kinematics(model, q)
    h, M = algorithms.rnea(model, kin, qd), algorithms.crba(model, kin)
    outputs = {f"out->A[{i * n + j}]": M[i][j] for i in range(n) for j in range(n)}
    outputs.update({f"out->f[{i}]": -h[i] for i in range(n)})
    return Recording(tape, outputs)


@lru_cache(maxsize=CACHED)
def plant_model(model):
    """The Recording of M̂, f̂ = −ĥ and their partials in x1 = q and x2 = q̇ (module docstring)."""
    tape, n = Tape(), model.n
    x1 = [tape.input(f"x1[{i}]") for i in range(n)]
    x2 = [tape.input(f"x2[{i}]") for i in range(n)]
    outputs = {}
    for j in range(n):
        kin = algorithms.kinematics(model, [Dual(x, 1.0 if i == j else 0.0) for i, x in enumerate(x1)])
        h, M = algorithms.rnea(model, kin, x2), algorithms.crba(model, kin)
        for i in range(n):
            outputs[f"out->df_dx1[{i * n + j}]"] = -_tangent(h[i])
            for k in range(n):
                outputs[f"out->dA_dx1[{j}][{i * n + k}]"] = _tangent(M[i][k])
        if j == 0:
            outputs.update({f"out->f[{i}]": -_value(h[i]) for i in range(n)})
            outputs.update({f"out->A[{i * n + k}]": _value(M[i][k]) for i in range(n) for k in range(n)})
    kin = algorithms.kinematics(model, x1)
    for j in range(n):
        h = algorithms.rnea(model, kin, [Dual(x, 1.0 if i == j else 0.0) for i, x in enumerate(x2)])
        outputs.update({f"out->df_dx2[{i * n + j}]": -_tangent(h[i]) for i in range(n)})
    return Recording(tape, outputs)


@lru_cache(maxsize=CACHED)
def inverse_dynamics(model):
    """The Recording of τ(q, q̇, q̈) = M(q)q̈ + C(q, q̇)q̇ + g(q)."""
    tape, n = Tape(), model.n
    q, qd, qdd = ([tape.input(f"{name}[{i}]") for i in range(n)] for name in ("q", "qd", "qdd"))
    tau = algorithms.rnea(model, algorithms.kinematics(model, q), qd, qdd)
    return Recording(tape, {f"tau[{i}]": tau[i] for i in range(n)})


@lru_cache(maxsize=CACHED)
def body_contributions(model):
    """The Recording of each moving body's M_b(q) and f_b = −h_b(q, q̇) (module docstring)."""
    tape, n = Tape(), model.n
    q = [tape.input(f"q[{i}]") for i in range(n)]
    qd = [tape.input(f"qd[{i}]") for i in range(n)]
    kin = algorithms.kinematics(model, q)
    outputs = {}
    for b in range(n):
        alone = replace(model, joints=tuple(j if i == b else replace(j, body=Body.empty()) for i, j in enumerate(model.joints)))
        h, M = algorithms.rnea(alone, kin, qd), algorithms.crba(alone, kin)
        outputs.update({f"out->A{b}[{i * n + k}]": M[i][k] for i in range(n) for k in range(n)})
        outputs.update({f"out->f{b}[{i}]": -h[i] for i in range(n)})
    return Recording(tape, outputs)


PARAMETERS = 13
"""The inputs ``p{b}[0..12]`` of `parametric` per body: m, h (3), Ibar (9, row by row)."""


def parameter_values(model):
    """[[m, h0, h1, h2, Ibar00, …, Ibar22] per body] (floats): the chain's own inputs of `parametric`."""
    out = []
    for joint in model.joints:
        m, h, Ibar = algorithms.parameters(joint)
        out.append([m, *h, *(x for row in Ibar for x in row)])
    return out


@lru_cache(maxsize=CACHED)
def parametric(model):
    """The Recording of τ(q, q̇, q̈) and M(q) with the bodies' parameters as inputs (module docstring)."""
    tape, n = Tape(), model.n
    q, qd, qdd = ([tape.input(f"{name}[{i}]") for i in range(n)] for name in ("q", "qd", "qdd"))
    params = []
    for b in range(n):
        p = [tape.input(f"p{b}[{k}]") for k in range(PARAMETERS)]
        params.append((p[0], p[1:4], [p[4:7], p[7:10], p[10:13]]))
    kin = algorithms.kinematics(model, q)
    tau = algorithms.rnea(model, kin, qd, qdd, params=params)
    M = algorithms.crba(model, kin, params=params)
    outputs = {f"tau[{i}]": tau[i] for i in range(n)}
    outputs.update({f"out->A[{i * n + k}]": M[i][k] for i in range(n) for k in range(n)})
    return Recording(tape, outputs)


def inputs(**vectors):
    """{"q[0]": q_0, "q[1]": q_1, ...} of the named vectors of values (any scalar type)."""
    return {f"{name}[{i}]": x for name, vector in vectors.items() for i, x in enumerate(vector)}


def _value(x):
    return x.v if isinstance(x, Dual) else x


def _tangent(x):
    return x.d if isinstance(x, Dual) else 0.0
