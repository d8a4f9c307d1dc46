"""Interval matrices: products, transpose, an enclosure of the inverse.

Matrices are `Interval`s whose last two axes are (rows, columns); leading axes are boxes, so
``A`` of shape (K, n, m) is one n×m interval matrix per box. Float arrays are point matrices.
Every sum is accumulated left to right with outward rounding (`arith.total`), so each entry of
a product contains every exact product of member matrices.
"""
from __future__ import annotations

import numpy as np

from .arith import INF, Interval, down, lift, total, up


def transpose(a):
    """The transpose of the interval matrices ``a`` (..., m, n) -> (..., n, m)."""
    a = lift(a)
    return Interval(np.swapaxes(a.lo, -1, -2), np.swapaxes(a.hi, -1, -2))


def matmul(a, b):
    """A·B for A (…, n, m), B (…, m, k): entry (i, l) is Σ_j A_ij·B_jl, rounded outward."""
    a, b = lift(a), lift(b)
    prod = Interval(a.lo[..., :, :, None], a.hi[..., :, :, None]) * Interval(b.lo[..., None, :, :], b.hi[..., None, :, :])
    return total(prod, axis=-2)


def matvec(a, v):
    """A·v for A (…, n, m), v (…, m): Σ_j A_ij·v_j, rounded outward."""
    a, v = lift(a), lift(v)
    return total(a * Interval(v.lo[..., None, :], v.hi[..., None, :]), axis=-1)


def eye(n):
    """The n x n identity as a (degenerate) interval matrix."""
    return Interval(np.eye(n))


def norm_inf_upper(a):
    """An upper bound of ‖A‖∞ = max_i Σ_j |A_ij| over every member (rounded up)."""
    return total(Interval(a.mag()), axis=-1).hi.max(axis=-1)


def inverse(s):
    """An enclosure of {S⁻¹ : S ∈ s} for square interval matrices s (…, n, n).

    With X₀ ≈ mid(s)⁻¹ (floats) and E = I − X₀·S (an interval matrix holding every member's
    residual), S⁻¹ = (I − E)⁻¹·X₀ = X₀ + E·X₀ + E²(I − E)⁻¹X₀. When e = ‖E‖∞ < 1 the last term's
    entries are at most β = e²·‖X₀‖∞/(1 − e) in magnitude (a Neumann series), so
    S⁻¹ ∈ X₀ + E·X₀ + [−β, β]. Where e ≥ 1 (s near singular, or too wide) the entries are
    [−∞, +∞]: never a silent wrong inverse.
    """
    s = lift(s)
    n = s.shape[-1]
    mid = s.mid()
    with np.errstate(all="ignore"):
        try:
            x0 = np.linalg.inv(mid)
        except np.linalg.LinAlgError:
            x0 = np.linalg.pinv(mid)
        x0 = np.where(np.isfinite(x0), x0, 0.0)
        e = eye(n) - matmul(x0, s)
        enorm = norm_inf_upper(e)
        x0norm = up(np.abs(x0).sum(axis=-1).max(axis=-1) * (1 + 4 * n * np.finfo(float).eps))
        beta = up(up(enorm * enorm) * x0norm / down(1.0 - enorm))
        core = lift(x0) + matmul(e, x0)
    ok = (enorm < 1.0)[..., None, None]
    beta = beta[..., None, None]
    return Interval(np.where(ok, down(core.lo - beta), -INF), np.where(ok, up(core.hi + beta), INF))
