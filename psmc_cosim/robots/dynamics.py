"""A chain's dynamics as numbers: its recordings (`recordings`) replayed with floats
(`tape.replay`, `tape.FLOAT_OPS`), so that Python computes exactly the operations of the
generated C, in pinocchio's call style (``crba(model, data, q)`` with ``data = Data(model)``):

    τ = M(q)·q̈ + C(q, q̇)·q̇ + g(q)

- `rnea`: τ at (q, q̇, q̈); `nonlinear_effects`: h = C(q, q̇)q̇ + g(q) = τ(q, q̇, 0); `gravity`:
  g(q) = h(q, 0); `crba`: M(q); `mass_and_bias`: (M, h) from one replay;
- `forward_dynamics`: q̈ = M(q)⁻¹(τ − h(q, q̇)), with a Cholesky factor of M;
- `partials`: ĥ, M̂ and the exact ∂h/∂q, ∂h/∂q̇, ∂M/∂q_j (the forward-mode passes of
  `recordings.plant_model`: the numbers the controllers' C computes).

Another scalar type (intervals, numpy arrays of many states, `tape.Dual`s) replays the same
recordings: ``tape.replay(recordings.plant_dynamics(model), recordings.inputs(q=Q, qd=QD), ops)``.
"""
from __future__ import annotations

import numpy as np

from . import recordings
from .tape import replay


class Data:
    """The workspace of one Model's algorithms (like pinocchio's Data). Its recordings are made
    on first use and kept per Model (`recordings`), so a Data costs nothing to create."""

    def __init__(self, model):
        self.model = model

    def replay(self, model, record, inputs, names=None):
        """``record(model)``'s outputs ``names`` (default: all) replayed with floats on ``inputs``."""
        if model is not self.model:
            raise ValueError(f"this Data belongs to the chain {self.model.name!r}, not to {model.name!r}")
        return replay(record(model), inputs, names=names)


def _inputs(**arrays):
    """`recordings.inputs` of the named vectors, as floats."""
    return recordings.inputs(**{name: [float(x) for x in np.ravel(vector)] for name, vector in arrays.items()})


def _mass(out, n):
    return np.array([[out[f"out->A[{i * n + k}]"] for k in range(n)] for i in range(n)], dtype=float)


def rnea(model, data, q, qd, qdd):
    r"""The inverse dynamics $\tau = M(q)\ddot q + C(q, \dot q)\dot q + g(q)$, as the generated C computes it.

    Args:
        model: the chain (`model.Model`).
        data: its workspace, ``Data(model)``.
        q: the joint positions, n numbers.
        qd: the joint velocities $\dot q$, n numbers.
        qdd: the joint accelerations $\ddot q$, n numbers.

    Returns:
        $\tau$, an array of shape (n,).
    """
    out = data.replay(model, recordings.inverse_dynamics, _inputs(q=q, qd=qd, qdd=qdd))
    return np.array([out[f"tau[{i}]"] for i in range(model.n)], dtype=float)


def mass_and_bias(model, data, q, qd):
    """(M(q), h(q, q̇)) from one replay of the plant's recording."""
    out = data.replay(model, recordings.plant_dynamics, _inputs(q=q, qd=qd))
    return _mass(out, model.n), -np.array([out[f"out->f[{i}]"] for i in range(model.n)], dtype=float)


def nonlinear_effects(model, data, q, qd):
    """h(q, q̇) = C(q, q̇)·q̇ + g(q)."""
    n = model.n
    out = data.replay(model, recordings.plant_dynamics, _inputs(q=q, qd=qd), [f"out->f[{i}]" for i in range(n)])
    return -np.array([out[f"out->f[{i}]"] for i in range(n)], dtype=float)


def gravity(model, data, q):
    """g(q) = h(q, 0)."""
    return nonlinear_effects(model, data, q, np.zeros(model.n))


def crba(model, data, q):
    """The joint-space mass matrix $M(q)$, symmetric.

    Args:
        model: the chain (`model.Model`).
        data: its workspace, ``Data(model)``.
        q: the joint positions, n numbers.

    Returns:
        $M(q)$, an array of shape (n, n).
    """
    n = model.n
    names = [f"out->A[{a}]" for a in range(n * n)]
    return _mass(data.replay(model, recordings.plant_dynamics, _inputs(q=q, qd=np.zeros(n)), names), n)


def forward_dynamics(model, data, q, qd, tau):
    r"""q̈ = M(q)⁻¹(τ − C(q, q̇)q̇ − g(q)), solved with a Cholesky factor of M.

    Args:
        model: the chain (`model.Model`).
        data: its workspace, ``Data(model)``.
        q: the joint positions, n numbers.
        qd: the joint velocities $\dot q$, n numbers.
        tau: the joint torques (forces for a prismatic joint) $\tau$, n numbers.

    Returns:
        $\ddot q$, an array of shape (n,).
    """
    M, h = mass_and_bias(model, data, q, qd)
    L = np.linalg.cholesky(M)
    return np.linalg.solve(L.T, np.linalg.solve(L, np.asarray(tau, dtype=float) - h))


def partials(model, data, q, qd):
    """h (n,), M (n, n), ∂h/∂q (n, n), ∂h/∂q̇ (n, n) with [i, j] = ∂h_i/∂x_j, and ∂M/∂q (n, n, n)
    with [j] = ∂M/∂q_j: one replay of the controller's recording (`recordings.plant_model`)."""
    n = model.n
    out = data.replay(model, recordings.plant_model, _inputs(x1=q, x2=qd))
    h = -np.array([out[f"out->f[{i}]"] for i in range(n)], dtype=float)
    dh_dq, dh_dqd = (-np.array([[out[f"out->{key}[{i * n + j}]"] for j in range(n)] for i in range(n)], dtype=float)
                     for key in ("df_dx1", "df_dx2"))
    dM_dq = np.array([[[out[f"out->dA_dx1[{j}][{i * n + k}]"] for k in range(n)] for i in range(n)] for j in range(n)],
                     dtype=float)
    return h, _mass(out, n), dh_dq, dh_dqd, dM_dq
