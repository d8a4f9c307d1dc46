r"""Definiteness of interval symmetric matrices: least-eigenvalue bounds, $\lambda_{\max}$, cond, Lyapunov.

For an interval matrix s (…, n, n) whose members S are symmetric:

- **Congruence + Gershgorin.** For any nonsingular float X, $S \succ 0 \iff X S X^T \succ 0$. With
  $T \supseteq \{X S X^T\}$ computed in interval arithmetic, every eigenvalue of every member is at least
  $\gamma = \min_i (\operatorname{lo} T_{ii} - \sum_{j \ne i} \operatorname{mag} T_{ij})$ (Gershgorin's discs of a
  symmetric matrix are real intervals). $\gamma > 0$ proves $S \succ 0$ (and then X is nonsingular, since
  $X S X^T$ is). X is taken from the centre: $X = \operatorname{diag}(\lambda_k - \mu)^{-1/2} V^T$ with
  $\operatorname{mid}(s) = V \operatorname{diag}(\lambda) V^T$, so $X (\operatorname{mid} s - \mu I) X^T \approx I$
  and the discs are as small as the box's radius allows.
- **Least eigenvalue.** $\lambda_{\min}(S) \ge \mu \iff S - \mu I \succeq 0$. Weyl gives
  $\lambda_{\min}(S) \ge \lambda_{\min}(\operatorname{mid}) - \rho$ with
  $\rho = \max_i \sum_j \operatorname{rad}(s)_{ij} \ge \lVert S - \operatorname{mid} \rVert_2$; the test above is run on
  $s - \mu I$ for a few $\mu = \lambda_{\min}(\operatorname{mid}) - f \rho$ ($f = 1.05 \ldots 16$; $\mu$ a double, the
  shift rounded outward) and the largest $\mu$ it proves is returned; plain Gershgorin on s is the fallback.
  $-\infty$ when nothing is proved.
- **Upper bounds.** $\lambda_{\max}(S) = -\lambda_{\min}(-S)$. The Rayleigh quotient $v^T S v / v^T v$ (any v, here the
  centre's least eigenvector) bounds $\lambda_{\min}(S)$ above for every member, so it makes a point's
  "fails" rigorous. $\operatorname{cond}(S) = \lambda_{\max}/\lambda_{\min} \le
  \operatorname{upper}(\lambda_{\max})/\operatorname{lower}(\lambda_{\min})$ when the latter is $> 0$.
- **General form.** $\operatorname{Re} \lambda(A) > 0$ for every A in a box follows from one $P \succ 0$ with
  $P A + A^T P \succ 0$ for all members (Lyapunov). P solves $A_c^T P + P A_c = I$ at the centre $A_c$; P is a
  float matrix, proved $\succ 0$ by the same test; $S = P A + (P A)^T$ is symmetric by construction.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .arith import INF, Interval, down, lift, total, up
from .linalg import matmul, matvec, transpose

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

_FACTORS = (1.05, 1.5, 2.5, 5.0, 16.0)


def symmetric_mid(s):
    """The symmetric part of the midpoint matrix of the interval matrices ``s`` (..., n, n)."""
    m = s.mid()
    return 0.5 * (m + np.swapaxes(m, -1, -2))


def gershgorin_lower(t):
    r"""$\min_i (\operatorname{lo} T_{ii} - \sum_{j \ne i} \operatorname{mag} T_{ij})$, rounded down: every member's
    $\lambda_{\min}$ is at least this."""
    n = t.shape[-1]
    off = Interval(np.where(np.eye(n, dtype=bool), 0.0, t.mag()))
    radius = total(off, axis=-1).hi
    diag = np.diagonal(np.broadcast_to(t.lo, t.shape), axis1=-2, axis2=-1)
    return down(diag - radius).min(axis=-1)


def shift(s, mu):
    r"""$s - \mu I$ with $\mu$ (…,) doubles, the diagonal rounded outward."""
    n = s.shape[-1]
    e = np.eye(n)
    mu = np.asarray(mu, dtype=float)[..., None, None]
    return Interval(np.where(e > 0, down(s.lo - mu * e), s.lo), np.where(e > 0, up(s.hi - mu * e), s.hi))


def congruence_proves(s, lam, vec, mu):
    r"""Boolean (…,): whether $X (s - \mu I) X^T \succ 0$ is proved, $X = \operatorname{diag}(\lambda - \mu)^{-1/2} V^T$."""
    gap = lam - mu[..., None]
    usable = np.all(gap > 0, axis=-1)
    scale = 1.0 / np.sqrt(np.where(gap > 0, gap, 1.0))
    x = scale[..., :, None] * np.swapaxes(vec, -1, -2)
    t = matmul(matmul(x, shift(s, mu)), np.swapaxes(x, -1, -2))
    return usable & (gershgorin_lower(t) > 0)


def least_eigenvalue_lower(s: Interval | ArrayLike) -> np.ndarray:
    r"""A rigorous lower bound of $\lambda_{\min}(S)$ over every symmetric member S of s ($-\infty$ if none).

    Args:
        s: Interval matrices (…, n, n), or float ones.

    Returns:
        The bounds, (…,).
    """
    s = lift(s)
    mid = symmetric_mid(s)
    with np.errstate(all="ignore"):
        lam, vec = np.linalg.eigh(np.where(np.isfinite(mid), mid, 0.0))
        rho = np.max(np.sum(0.5 * (s.hi - s.lo), axis=-1), axis=-1)
        best = gershgorin_lower(s)
        finite = np.all(np.isfinite(s.lo) & np.isfinite(s.hi), axis=(-2, -1))
        for f in _FACTORS:
            mu = lam[..., 0] - f * rho - 1e-12 * np.abs(lam).max(axis=-1)
            ok = finite & congruence_proves(s, lam, vec, mu) & np.isfinite(mu)
            best = np.where(ok, np.maximum(best, mu), best)
    return np.where(finite, best, -INF)


def largest_eigenvalue_upper(s):
    r"""A rigorous upper bound (…,) of $\lambda_{\max}(S)$ over every symmetric member: $-\lambda_{\min}(-S)$'s bound."""
    return -least_eigenvalue_lower(-lift(s))


def rayleigh(s, largest=False):
    r"""$v^T S v / v^T v$ as an Interval (…,) over the members, v the centre's least (or largest) eigenvector.
    $\lambda_{\min}(S) \le$ its upper end and $\lambda_{\max}(S) \ge$ its lower end, for every member S."""
    s = lift(s)
    mid = symmetric_mid(s)
    with np.errstate(all="ignore"):
        _, vec = np.linalg.eigh(np.where(np.isfinite(mid), mid, 0.0))
        v = vec[..., :, -1 if largest else 0]
        num = total(Interval(v) * matvec(s, v), axis=-1)
        den = total(Interval(v) * Interval(v), axis=-1)
        return num / den


def least_eigenvalue_upper(s):
    r"""A rigorous upper bound (…,) of $\lambda_{\min}(S)$ for every member (the Rayleigh quotient's upper end)."""
    return rayleigh(s).hi


def condition_upper(s):
    r"""A rigorous upper bound (…,) of $\operatorname{cond}_2(S) = \lambda_{\max}/\lambda_{\min}$
    over the members ($\infty$ unless $\succ 0$ is proved)."""
    lo = least_eigenvalue_lower(s)
    hi = largest_eigenvalue_upper(s)
    with np.errstate(all="ignore"):
        return np.where(lo > 0, up(hi / lo), INF)


def lyapunov_matrix(a_mid):
    r"""P (…, n, n) solving $A_c^T P + P A_c = I$ for each centre matrix $A_c$, symmetrized (NaN where singular).

    Vectorized over the boxes: with row-major vec, $\operatorname{vec}(A^T P + P A) = (A^T \otimes I + I \otimes A^T)
    \operatorname{vec}(P)$, one
    $n^2 \times n^2$ solve per box (batched numpy). P needs no accuracy: only $P \succ 0$ and the product are proved.
    """
    a_mid = np.asarray(a_mid, dtype=float)
    n = a_mid.shape[-1]
    eye = np.eye(n)
    at = np.swapaxes(a_mid, -1, -2)
    lhs = np.einsum("...ij,kl->...ikjl", at, eye).reshape(*a_mid.shape[:-2], n * n, n * n)
    lhs = lhs + np.einsum("ij,...kl->...ikjl", eye, at).reshape(lhs.shape)
    ok = np.all(np.isfinite(lhs), axis=(-2, -1))
    with np.errstate(all="ignore"):
        cond_ok = ok & (np.abs(np.linalg.det(np.where(ok[..., None, None], lhs, np.eye(n * n)))) > 1e-300)
        safe = np.where(cond_ok[..., None, None], lhs, np.eye(n * n))
        rhs = np.broadcast_to(eye.reshape(n * n), safe.shape[:-1])
        p = np.linalg.solve(safe, rhs[..., None])[..., 0].reshape(a_mid.shape)
    p = 0.5 * (p + np.swapaxes(p, -1, -2))
    return np.where(cond_ok[..., None, None], p, np.nan)


def positive_stable_lower(a: Interval | ArrayLike) -> np.ndarray:
    r"""A rigorous lower bound of $\min \operatorname{Re} \lambda(A)$ over the members A of the interval matrices a.

    With $P \succ 0$ (the centre's Lyapunov matrix, proved $\succ 0$) and $P A + A^T P \succeq \beta I$ for every member
    ($\beta$ from `least_eigenvalue_lower`), an eigenpair $A v = \lambda v$ gives
    $2 \operatorname{Re} \lambda \, v^* P v = v^* (P A + A^T P) v \ge \beta \lVert v \rVert^2$,
    so $\operatorname{Re} \lambda \ge \beta / (2 \lambda_{\max}(P))$ when $\beta > 0$. When that proves nothing, Gershgorin's
    discs of A give $\operatorname{Re} \lambda \ge \min_i (\operatorname{lo} A_{ii} - \sum_{j \ne i} \operatorname{mag} A_{ij})$.
    $n = 1$: the bound is lo(a), the sign check.

    Args:
        a: Interval matrices (…, n, n), or float ones.

    Returns:
        The bounds, (…,).
    """
    a = lift(a)
    n = a.shape[-1]
    if n == 1:
        return np.asarray(a.lo[..., 0, 0], dtype=float)
    discs = gershgorin_lower(Interval(a.lo, a.hi))
    p = lyapunov_matrix(a.mid())
    with np.errstate(all="ignore"):
        p = np.where(np.isfinite(p), p, 0.0)
        p_ok = least_eigenvalue_lower(Interval(p)) > 0
        pa = matmul(p, a)
        beta = least_eigenvalue_lower(pa + transpose(pa))
        pmax = largest_eigenvalue_upper(Interval(p))
        lyap = down(beta / up(2.0 * pmax))
    return np.where(p_ok & (beta > 0) & (pmax > 0), np.maximum(lyap, discs), discs)
