"""Definiteness and conditioning of symmetric matrices given as `affine.Affine` forms over boxes.

As `intervals.definite` (congruence + Gershgorin, read it first), but the congruence
T = X·(S − μI)·Xᵀ is taken of the affine form before its hull: T = X(S_c − μI)Xᵀ + Σ_e X·S_e·Xᵀ·ε_e
+ X·R·Xᵀ, so the linear parts are rotated into the centre's eigenbasis with their signs (a chain's
mass matrix has eigenvalues from 0.01 to 5 kg·m², and the hull of S loses which directions its
entries move together in: on a 6-joint arm the interval congruence of the hull proved nothing on
24575 boxes where this one proves λ_min > 0). X = diag(λ_k − μ)^(−1/2)·Vᵀ from the centre
S_c = V·diag(λ)·Vᵀ; γ = min_i (lo T_ii − Σ_{j≠i} mag T_ij) > 0 proves S − μI ≻ 0 for every member.

A function here is ``fn(lo, hi)`` returning an Interval (K, n, n) with an attribute ``affine(lo, hi)``
returning the Affine form (`robot_enclosures.RobotEnclosures`' ``fn["M"]``, ``fn["Mh"]``).
"""
from __future__ import annotations

import numpy as np

from ..intervals import definite
from ..intervals.arith import INF, Interval, down, up
from . import affine

FACTORS = (1.05, 2.0, 8.0)     # μ = λ_min(centre) − factor·ρ tried, largest μ proved kept
CHOLESKY = (0.5, 0.0)          # μ = factor·λ_min(centre) tried by the Cholesky elimination


def _proves(s, lam, vec, mu):
    """Boolean (K,): X·(S − μI)·Xᵀ ≻ 0 proved for every member of the Affine S."""
    n = lam.shape[-1]
    gap = lam - mu[:, None]
    usable = np.all(gap > 0, axis=-1)
    x = (1.0 / np.sqrt(np.where(gap > 0, gap, 1.0)))[:, :, None] * np.swapaxes(vec, -1, -2)
    shifted = s - mu[:, None, None] * np.eye(n)
    t = affine.matmul(affine.matmul(x, shifted), np.swapaxes(x, -1, -2))
    return usable & (definite.gershgorin_lower(t.hull()) > 0)


def cholesky_proves(s, mu):
    """Boolean (K,): S − μI ≻ 0 for every member, by a Cholesky (LDLᵀ) elimination of the Affine form:
    every pivot's hull > 0 (then each Schur complement, computed with the correlations of the forms,
    is the next). Second order in the couplings where Gershgorin is first order: a small eigenvalue
    weakly coupled to large ones (a wrist's inertia on a shoulder's) is proved on wide boxes."""
    n = s.c.shape[-1]
    a = {(i, j): s[:, i, j] - (mu if i == j else 0.0) for i in range(n) for j in range(i, n)}
    ok = np.ones(s.c.shape[0], bool)
    for k in range(n):
        pivot = a[k, k]
        ok &= pivot.hull().lo > 0
        inv = affine.reciprocal(pivot)
        row = {j: a[k, j] * inv for j in range(k + 1, n)}          # L_jk = A_kj / A_kk
        for i in range(k + 1, n):
            for j in range(i, n):
                a[i, j] = a[i, j] - row[i] * a[k, j]
    return ok


def least_eigenvalue_lower(s):
    """A rigorous lower bound (K,) of λ_min over every symmetric member of the Affine S (−∞ if none):
    the best μ proved by the congruence (`_proves`) or by a Cholesky elimination (`cholesky_proves`)."""
    with affine.quiet():
        mid = 0.5 * (s.c + np.swapaxes(s.c, -1, -2))
        finite = np.all(np.isfinite(mid), axis=(-2, -1))
        lam, vec = np.linalg.eigh(np.where(finite[:, None, None], mid, 0.0))
        rho = np.max(np.sum(s.s + s.r, axis=-1), axis=-1)
        best = np.full(len(lam), -INF)
        for f in FACTORS:
            mu = down(lam[:, 0] - f * rho - 1e-12 * np.abs(lam).max(axis=-1))
            ok = finite & np.isfinite(mu) & _proves(s, lam, vec, mu)
            best = np.where(ok, np.maximum(best, mu), best)
        for f in CHOLESKY:
            mu = np.where(np.isfinite(lam[:, 0]), down(f * lam[:, 0]), 0.0)
            mu = np.where(mu > best, mu, 0.0)
            ok = finite & cholesky_proves(s, mu)
            best = np.where(ok & (mu > best), mu, best)
    return best


def least_eigenvalue(fn):
    """g(x) = λ_min(S(x)): [`least_eigenvalue_lower` of the form, the Rayleigh upper bound of its hull]."""
    def enclose(lo, hi):
        s = fn.affine(lo, hi)
        with affine.quiet():
            upper = definite.least_eigenvalue_upper(s.hull())
        return Interval(np.minimum(least_eigenvalue_lower(s), upper), upper)
    return enclose


def condition(fn):
    """g(x) = cond₂(S(x)) for S ≻ 0: [Rayleigh λ_max lower / λ_min upper, λ_max upper / λ_min lower]."""
    def enclose(lo, hi):
        s = fn.affine(lo, hi)
        low = least_eigenvalue_lower(s)
        high = -least_eigenvalue_lower(-s)
        with affine.quiet():
            hull = s.hull()
            low_min = definite.least_eigenvalue_upper(hull)
            high_max = definite.rayleigh(hull, largest=True).lo
            lower = np.where((low_min > 0) & (high_max > 0), down(high_max / low_min), 1.0)
            upper = np.where(low > 0, up(high / low), INF)
        return Interval(np.minimum(np.maximum(lower, 1.0), upper), upper)
    return enclose
