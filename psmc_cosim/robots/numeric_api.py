"""The numeric API of a URDF plant spec (contract section 5): the chain's dynamics (`dynamics`) solved for q̈.

Both sides are manipulators, M(q)·q̈ + h(q, q̇) = τ with h = C(q, q̇)q̇ + g(q):

    plant_numeric:   f = −M⁻¹h,  B = M⁻¹,  d = 0          (`dynamics.mass_and_bias`)
    model_numeric:   f̂ = −M̂⁻¹ĥ,  B̂ = M̂⁻¹                (the controller's Model: its own constants)
    model_jacobians: F = f̂ + B̂·u = M̂⁻¹(u − ĥ), so M̂·F = u − ĥ and, column j,
                     ∂F/∂q_j = −M̂⁻¹(∂ĥ/∂q_j + ∂M̂/∂q_j·F),   ∂F/∂q̇_j = −M̂⁻¹·∂ĥ/∂q̇_j.

The dynamics are `dynamics`' replays of the chain's recordings: the same operations as the
generated C. The partials ∂ĥ/∂q, ∂ĥ/∂q̇ and ∂M̂/∂q_j are exact forward-mode derivatives, not
finite differences (`dynamics.partials`). A check samples every input u at each state (q, q̇),
so each evaluator keeps its last state's result (`_last`): the dynamics and partials are
computed once per state, and only the solve with u once per point.
"""
from __future__ import annotations

import numpy as np

from . import dynamics


def _vector(x, n):
    return np.asarray(x, dtype=float).reshape(n)


class RobotNumeric:
    """Evaluators of one spec: ``plant`` the true robot's Model, ``model`` the controller's."""

    def __init__(self, plant, model):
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

    def plant(self, t, q, qd):
        """(f, B, d) of q̈ = f + B·u + d; t is unused (the robot is time-invariant)."""
        n = self.n
        f, B = self._last("plant", lambda q, qd: self._solved(self.plant_model, self._plant_data, q, qd),
                          _vector(q, n), _vector(qd, n))
        return f.copy(), B.copy(), np.zeros(n)

    def model(self, q, qd):
        """(f̂, B̂) of q̈ = f̂ + B̂·u."""
        n = self.n
        f, B = self._last("model", lambda q, qd: self._solved(self.model_model, self._model_data, q, qd),
                          _vector(q, n), _vector(qd, n))
        return f.copy(), B.copy()

    def partials(self, q, qd):
        """ĥ (n,), M̂ (n, n), ∂ĥ/∂q (n, n), ∂ĥ/∂q̇ (n, n), ∂M̂/∂q (n, n, n) with [j] = ∂M̂/∂q_j."""
        return dynamics.partials(self.model_model, self._model_data, q, qd)

    def jacobians(self, q, qd, u):
        """(∂F/∂q, ∂F/∂q̇) of F = f̂ + B̂·u; [i, j] = ∂F_i/∂x_j (module docstring)."""
        n = self.n
        q, qd, u = _vector(q, n), _vector(qd, n), _vector(u, n)
        h, M, dh_dq, dh_dqd, dM_dq = self._last("partials", self.partials, q, qd)
        F = np.linalg.solve(M, u - h)
        dq = -(dh_dq + np.einsum("jik,k->ij", dM_dq, F))
        return np.linalg.solve(M, dq), np.linalg.solve(M, -dh_dqd)

