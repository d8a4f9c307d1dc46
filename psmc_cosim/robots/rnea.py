"""Inverse dynamics by the recursive Newton–Euler algorithm (RNEA) over a serial `Model`:

    τ = M(q)·q̈ + C(q, q̇)·q̇ + g(q)

Forward pass, i = 0..n-1 (body -1 is the base, v = 0, a = -[0; g_vec], so that gravity
enters as an acceleration of the base):
    X_i = X_J(q_i)·X_T,i                      (parent frame -> body i)
    v_i = X_i v_{i-1} + S_i q̇_i
    a_i = X_i a_{i-1} + S_i q̈_i + v_i ×ₘ S_i q̇_i
    f_i = I_i a_i + v_i ×f (I_i v_i)
Backward pass, i = n-1..0:  τ_i = S_iᵀ f_i,  f_{i-1} += X_iᵀ f_i.
With ×ₘ the motion cross product [[ω×, 0], [v×, ω×]] and ×f = −(×ₘ)ᵀ.
"""
from __future__ import annotations

import numpy as np

from .model import Data, axis_rotation, motion_transform


def cross_motion(m):
    """The 6x6 matrix of m ×ₘ · for a motion vector m = [ω; v]."""
    w, v = m[:3], m[3:]
    out = np.zeros((6, 6))
    wx = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    out[:3, :3] = wx
    out[3:, 3:] = wx
    out[3:, :3] = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return out


def joint_transform(joint, q):
    """X_J(q): the motion transform from the joint frame to the body frame moved by q."""
    if joint.prismatic:
        return motion_transform(np.eye(3), q * joint.axis)
    return motion_transform(axis_rotation(joint.axis, q), np.zeros(3))


def kinematics(model, data, q):
    """Fill data.X[i] = X_J(q_i)·X_T,i for every joint."""
    for i, joint in enumerate(model.joints):
        data.X[i] = joint_transform(joint, q[i]) @ data.placement[i]
    return data.X


def rnea(model, data, q, qd, qdd):
    """τ of the chain at (q, q̇, q̈), into data.tau (see the module docstring)."""
    q, qd, qdd = (np.asarray(x, dtype=float) for x in (q, qd, qdd))
    kinematics(model, data, q)
    v_parent = np.zeros(6)
    a_parent = np.concatenate([np.zeros(3), -model.gravity])
    for i in range(model.n):
        S = data.S[i]
        data.v[i] = data.X[i] @ v_parent + S * qd[i]
        data.a[i] = data.X[i] @ a_parent + S * qdd[i] + cross_motion(data.v[i]) @ (S * qd[i])
        Iv = data.inertia[i] @ data.v[i]
        data.f[i] = data.inertia[i] @ data.a[i] - cross_motion(data.v[i]).T @ Iv
        v_parent, a_parent = data.v[i], data.a[i]
    force = np.zeros(6)
    for i in reversed(range(model.n)):
        force = data.f[i] + force
        data.tau[i] = data.S[i] @ force
        force = data.X[i].T @ force
    return data.tau


def nonlinear_effects(model, data, q, qd):
    """h(q, q̇) = C(q, q̇)·q̇ + g(q) = rnea(q, q̇, 0)."""
    return rnea(model, data, q, qd, np.zeros(model.n)).copy()


def gravity(model, data, q):
    """g(q) = rnea(q, 0, 0), into data.g."""
    zero = np.zeros(model.n)
    data.g[:] = rnea(model, data, q, zero, zero)
    return data.g


def new_data(model):
    """A Data for ``model`` (convenience for one-off calls)."""
    return Data(model)
