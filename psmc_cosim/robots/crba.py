"""The joint-space mass matrix M(q) by the composite rigid body algorithm (CRBA), and forward
dynamics q̈ = M(q)⁻¹(τ − h(q, q̇)) with h from `rnea`.

CRBA over a serial chain: composite inertias backward, Ic_i = I_i + X_{i+1}ᵀ Ic_{i+1} X_{i+1};
then M_ii = S_iᵀ Ic_i S_i and, walking up from i with F = Ic_i S_i, F ← X_jᵀ F (j = i, i-1, ...),
M_{j-1,i} = M_{i,j-1} = S_{j-1}ᵀ F.
"""
from __future__ import annotations

import numpy as np

from .rnea import kinematics, nonlinear_effects


def crba(model, data, q):
    """M(q) (n x n, symmetric), into data.M."""
    kinematics(model, data, np.asarray(q, dtype=float))
    n = model.n
    for i in reversed(range(n)):
        data.Ic[i] = data.inertia[i] + (data.X[i + 1].T @ data.Ic[i + 1] @ data.X[i + 1] if i + 1 < n else 0.0)
    for i in range(n):
        F = data.Ic[i] @ data.S[i]
        data.M[i, i] = data.S[i] @ F
        for j in range(i, 0, -1):
            F = data.X[j].T @ F
            data.M[i, j - 1] = data.M[j - 1, i] = data.S[j - 1] @ F
    return data.M


def forward_dynamics(model, data, q, qd, tau):
    """q̈ = M(q)⁻¹(τ − C(q, q̇)q̇ − g(q)), solved with a Cholesky factor of M; into data.qdd."""
    h = nonlinear_effects(model, data, q, qd)
    M = crba(model, data, q)
    L = np.linalg.cholesky(M)
    data.qdd[:] = np.linalg.solve(L.T, np.linalg.solve(L, np.asarray(tau, dtype=float) - h))
    return data.qdd
