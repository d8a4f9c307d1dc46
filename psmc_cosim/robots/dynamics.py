r"""A chain's dynamics as numbers: its recordings (`recordings`) replayed with floats
(`tape.replay`, `tape.FLOAT_OPS`), so that Python computes exactly the operations of the
generated C, in pinocchio's call style (``crba(model, data, q)`` with ``data = Data(model)``):

$$\tau = M(q)\,\ddot q + C(q, \dot q)\,\dot q + g(q)$$

- `rnea`: $\tau$ at $(q, \dot q, \ddot q)$; `nonlinear_effects`: $h = C(q, \dot q)\dot q + g(q) = \tau(q, \dot q, 0)$;
  `gravity`: $g(q) = h(q, 0)$; `crba`: $M(q)$; `mass_and_bias`: $(M, h)$ from one replay;
- `forward_dynamics`: $\ddot q = M(q)^{-1}(\tau - h(q, \dot q))$, with a Cholesky factor of $M$;
- `partials`: $\hat h$, $\hat M$ and the exact $\partial h/\partial q$, $\partial h/\partial \dot q$,
  $\partial M/\partial q_j$ (the forward-mode passes of `recordings.plant_model`: the numbers the
  controllers' C computes).

Another scalar type (intervals, numpy arrays of many states, `tape.Dual`s) replays the same
recordings: ``tape.replay(recordings.plant_dynamics(model), recordings.inputs(q=Q, qd=QD), ops)``.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import recordings
from .tape import replay

if TYPE_CHECKING:
    from collections.abc import Callable, Mapping, Sequence

    from numpy.typing import ArrayLike

    from .model import Model


class Data:
    """The workspace of one Model's algorithms (like pinocchio's Data). Its recordings are made
    on first use and kept per Model (`recordings`), so a Data costs nothing to create.

    Args:
        model: The chain it serves.
    """

    def __init__(self, model: Model):
        self.model = model

    def replay(self, model: Model, record: Callable, inputs: Mapping, names: Sequence[str] | None = None) -> dict:
        """``record(model)``'s outputs replayed with floats on ``inputs``.

        Args:
            model: The chain (this Data's own).
            record: A recording of `recordings` (e.g. ``recordings.plant_dynamics``).
            inputs: The recording's inputs, from `recordings.inputs`.
            names: The outputs wanted (None: all).

        Returns:
            {output name: float}.

        Raises:
            ValueError: ``model`` is not this Data's chain.
        """
        if model is not self.model:
            raise ValueError(f"this Data belongs to the chain {self.model.name!r}, not to {model.name!r}")
        return replay(record(model), inputs, names=names)


def _inputs(**arrays):
    """`recordings.inputs` of the named vectors, as floats."""
    return recordings.inputs(**{name: [float(x) for x in np.ravel(vector)] for name, vector in arrays.items()})


def _mass(out, n):
    return np.array([[out[f"out->A[{i * n + k}]"] for k in range(n)] for i in range(n)], dtype=float)


def rnea(model: Model, data: Data, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> np.ndarray:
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


def mass_and_bias(model: Model, data: Data, q: ArrayLike, qd: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    r"""$(M(q), h(q, \dot q))$ from one replay of the plant's recording.

    Args:
        model: the chain (`model.Model`).
        data: its workspace, ``Data(model)``.
        q: the joint positions, n numbers.
        qd: the joint velocities $\dot q$, n numbers.

    Returns:
        (M, shape (n, n); h, shape (n,)).
    """
    out = data.replay(model, recordings.plant_dynamics, _inputs(q=q, qd=qd))
    return _mass(out, model.n), -np.array([out[f"out->f[{i}]"] for i in range(model.n)], dtype=float)


def nonlinear_effects(model: Model, data: Data, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
    r"""$h(q, \dot q) = C(q, \dot q)\,\dot q + g(q)$.

    Args:
        model: the chain (`model.Model`).
        data: its workspace, ``Data(model)``.
        q: the joint positions, n numbers.
        qd: the joint velocities $\dot q$, n numbers.

    Returns:
        $h$, an array of shape (n,).
    """
    n = model.n
    out = data.replay(model, recordings.plant_dynamics, _inputs(q=q, qd=qd), [f"out->f[{i}]" for i in range(n)])
    return -np.array([out[f"out->f[{i}]"] for i in range(n)], dtype=float)


def gravity(model: Model, data: Data, q: ArrayLike) -> np.ndarray:
    """$g(q) = h(q, 0)$.

    Args:
        model: the chain (`model.Model`).
        data: its workspace, ``Data(model)``.
        q: the joint positions, n numbers.

    Returns:
        $g(q)$, an array of shape (n,).
    """
    return nonlinear_effects(model, data, q, np.zeros(model.n))


def crba(model: Model, data: Data, q: ArrayLike) -> np.ndarray:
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


def forward_dynamics(model: Model, data: Data, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> np.ndarray:
    r"""$\ddot q = M(q)^{-1}(\tau - C(q, \dot q)\dot q - g(q))$, solved with a Cholesky factor of $M$.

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


def partials(model: Model, data: Data, q: ArrayLike, qd: ArrayLike) -> tuple[np.ndarray, ...]:
    r"""The dynamics and their exact derivatives: one replay of the controller's recording (`recordings.plant_model`).

    Args:
        model: the chain (`model.Model`).
        data: its workspace, ``Data(model)``.
        q: the joint positions, n numbers.
        qd: the joint velocities $\dot q$, n numbers.

    Returns:
        $h$ (n,), $M$ (n, n), $\partial h/\partial q$ (n, n), $\partial h/\partial \dot q$ (n, n) with
        [i, j] $= \partial h_i/\partial x_j$, and $\partial M/\partial q$ (n, n, n) with [j] $= \partial M/\partial q_j$.
    """
    n = model.n
    out = data.replay(model, recordings.plant_model, _inputs(x1=q, x2=qd))
    h = -np.array([out[f"out->f[{i}]"] for i in range(n)], dtype=float)
    dh_dq, dh_dqd = (-np.array([[out[f"out->{key}[{i * n + j}]"] for j in range(n)] for i in range(n)], dtype=float)
                     for key in ("df_dx1", "df_dx2"))
    dM_dq = np.array([[[out[f"out->dA_dx1[{j}][{i * n + k}]"] for k in range(n)] for i in range(n)] for j in range(n)],
                     dtype=float)
    return h, _mass(out, n), dh_dq, dh_dqd, dM_dq
