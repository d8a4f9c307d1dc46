"""Straight-line C of a chain's dynamics: `generic`'s RNEA and CRBA run on `tape.Var`s (the
chain's constants folded in, shared values computed once), with forward-mode `tape.Dual`s for
the partials: n passes seeded in q_j (column j of ∂h/∂q and ∂M/∂q_j) and n seeded in q̇_j
(column j of ∂h/∂q̇); the value parts of every pass are the same statements (hash-consed).
"""
from __future__ import annotations

from . import generic
from .tape import Dual, Tape


def dynamics_body(model):
    """C statements of plant_dynamics' A = M(q), f = −h(q, q̇); and the statement count."""
    tape, n = Tape(), model.n
    q = [tape.input(f"q[{i}]") for i in range(n)]
    qd = [tape.input(f"qd[{i}]") for i in range(n)]
    kin = generic.kinematics(model, q)
    h, M = generic.rnea(model, kin, qd), generic.crba(model, kin)
    outputs = {f"out->A[{i * n + j}]": M[i][j] for i in range(n) for j in range(n)}
    outputs.update({f"out->f[{i}]": -h[i] for i in range(n)})
    return tape.emit(outputs)


def model_body(model):
    """C statements of plant_model_eval's Â, f̂ and partials; and the statement count."""
    tape, n = Tape(), model.n
    x1 = [tape.input(f"x1[{i}]") for i in range(n)]
    x2 = [tape.input(f"x2[{i}]") for i in range(n)]
    outputs = {}
    for j in range(n):
        kin = generic.kinematics(model, [Dual(x, 1.0 if i == j else 0.0) for i, x in enumerate(x1)])
        h, M = generic.rnea(model, kin, x2), generic.crba(model, kin)
        for i in range(n):
            outputs[f"out->df_dx1[{i * n + j}]"] = -_tangent(h[i])
            for k in range(n):
                outputs[f"out->dA_dx1[{j}][{i * n + k}]"] = _tangent(M[i][k])
        if j == 0:
            outputs.update({f"out->f[{i}]": -_value(h[i]) for i in range(n)})
            outputs.update({f"out->A[{i * n + k}]": _value(M[i][k]) for i in range(n) for k in range(n)})
    kin = generic.kinematics(model, x1)
    for j in range(n):
        h = generic.rnea(model, kin, [Dual(x, 1.0 if i == j else 0.0) for i, x in enumerate(x2)])
        outputs.update({f"out->df_dx2[{i * n + j}]": -_tangent(h[i]) for i in range(n)})
    return tape.emit(outputs)


def _value(x):
    return x.v if isinstance(x, Dual) else x


def _tangent(x):
    return x.d if isinstance(x, Dual) else 0.0
