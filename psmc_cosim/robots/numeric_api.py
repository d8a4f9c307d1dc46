r"""The numeric API of a URDF plant spec (contract section 5): the chain's dynamics (`dynamics`) solved for $\ddot q$.

Both sides are manipulators, $M(q)\ddot q + h(q, \dot q) = \tau$ with $h = C(q, \dot q)\dot q + g(q)$:

- plant_numeric: $f = -M^{-1} h$, $B = M^{-1}$, $d = 0$ (`dynamics.mass_and_bias`);
- model_numeric: $\hat f = -\hat M^{-1} \hat h$, $\hat B = \hat M^{-1}$ (the controller's Model: its own constants);
- model_jacobians: $F = \hat f + \hat B u = \hat M^{-1}(u - \hat h)$, so $\hat M F = u - \hat h$ and, column $j$,

$$\frac{\partial F}{\partial q_j} = -\hat M^{-1}\left(\frac{\partial \hat h}{\partial q_j}
+ \frac{\partial \hat M}{\partial q_j} F\right), \qquad
\frac{\partial F}{\partial \dot q_j} = -\hat M^{-1} \frac{\partial \hat h}{\partial \dot q_j}.$$

The dynamics are `dynamics`' replays of the chain's recordings: the same operations as the
generated C. The partials $\partial \hat h/\partial q$, $\partial \hat h/\partial \dot q$ and
$\partial \hat M/\partial q_j$ are exact forward-mode derivatives, not finite differences
(`dynamics.partials`). A check samples every input $u$ at each state $(q, \dot q)$,
so each evaluator keeps its last state's result (`_last`): the dynamics and partials are
computed once per state, and only the solve with u once per point.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import dynamics

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from .model import Model


def _vector(x, n):
    return np.asarray(x, dtype=float).reshape(n)


class RobotNumeric:
    """Evaluators of one spec: ``plant`` the true robot's Model, ``model`` the controller's.

    Args:
        plant: The true robot's chain.
        model: The controller's chain (its own constants; the same joints).
    """

    def __init__(self, plant: Model, model: Model):
        self.n = plant.n
        self.plant_model, self.model_model = plant, model
        self._plant_data, self._model_data = dynamics.Data(plant), dynamics.Data(model)
        self._memo = {}

    def _last(self, what, compute, q, qd):
        """``compute(q, qd)``, or its result for the same state as the previous call of ``what``."""
        key = (q.tobytes(), qd.tobytes())
        found = self._memo.get(what)
        if found is None or found[0] != key:
            found = self._memo[what] = (key, compute(q, qd))
        return found[1]

    @staticmethod
    def _solved(model, data, q, qd):
        M, h = dynamics.mass_and_bias(model, data, q, qd)
        Minv = np.linalg.solve(M, np.eye(len(q)))
        return -Minv @ h, Minv

    def plant(self, t: float, q: ArrayLike, qd: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r"""$(f, B, d)$ of $\ddot q = f + B u + d$ for the true robot.

        Args:
            t: The time (unused: the robot is time-invariant).
            q: The joint positions, n numbers.
            qd: The joint velocities, n numbers.

        Returns:
            f (n,), B (n, n) and d (n,), zero.
        """
        n = self.n
        f, B = self._last("plant", lambda q, qd: self._solved(self.plant_model, self._plant_data, q, qd),
                          _vector(q, n), _vector(qd, n))
        return f.copy(), B.copy(), np.zeros(n)

    def model(self, q: ArrayLike, qd: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        r"""$(\hat f, \hat B)$ of $\ddot q = \hat f + \hat B u$ for the controller's model.

        Args:
            q: The joint positions, n numbers.
            qd: The joint velocities, n numbers.

        Returns:
            $\hat f$ (n,) and $\hat B$ (n, n).
        """
        n = self.n
        f, B = self._last("model", lambda q, qd: self._solved(self.model_model, self._model_data, q, qd),
                          _vector(q, n), _vector(qd, n))
        return f.copy(), B.copy()

    def partials(self, q: ArrayLike, qd: ArrayLike) -> tuple[np.ndarray, ...]:
        r"""The controller's model and its exact derivatives (`dynamics.partials`).

        Args:
            q: The joint positions, n numbers.
            qd: The joint velocities, n numbers.

        Returns:
            $\hat h$ (n,), $\hat M$ (n, n), $\partial \hat h/\partial q$ (n, n), $\partial \hat h/\partial \dot q$ (n, n),
            $\partial \hat M/\partial q$ (n, n, n) with [j] $= \partial \hat M/\partial q_j$.
        """
        return dynamics.partials(self.model_model, self._model_data, q, qd)

    def jacobians(self, q: ArrayLike, qd: ArrayLike, u: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        r"""$(\partial F/\partial q, \partial F/\partial \dot q)$ of $F = \hat f + \hat B u$ (module docstring).

        Args:
            q: The joint positions, n numbers.
            qd: The joint velocities, n numbers.
            u: The input, n numbers.

        Returns:
            The two (n, n) matrices, [i, j] $= \partial F_i/\partial x_j$.
        """
        n = self.n
        q, qd, u = _vector(q, n), _vector(qd, n), _vector(u, n)
        h, M, dh_dq, dh_dqd, dM_dq = self._last("partials", self.partials, q, qd)
        F = np.linalg.solve(M, u - h)
        dq = -(dh_dq + np.einsum("jik,k->ij", dM_dq, F))
        return np.linalg.solve(M, dq), np.linalg.solve(M, -dh_dqd)

