"""`verdicts.affine.solve` (and `quadratic.solve`) in the centre's Cholesky basis (`solves.BASIS`): on a family of
ill-conditioned SPD matrices whose eigenvectors turn over the box, the diagonal basis cannot prove the matrix
nonsingular (its |E| has spectral radius ≥ 1) while the Cholesky basis does, and the enclosure holds the exact
solutions (numpy's, at sampled points) of right-hand sides that carry a remainder of their own."""
from __future__ import annotations

import numpy as np
import pytest

from psmc_cosim.verdicts import affine, quadratic, solves


def _family(forms):
    """M(x) = R(θ)·diag(1, λ)·R(θ)ᵀ, θ = 0.6 + 0.02·x1, λ = 0.01·(1 + 0.2·x2), as forms over x ∈ [−1, 1]² (one box),
    and B = [1 + 0.5·x1, −2 + x2]ᵀ with a remainder 0.01 on each entry."""
    lo, hi = np.array([[-1.0, -1.0]]), np.array([[1.0, 1.0]])
    x1, x2 = forms.inputs(lo, hi, range(2), forms.symbols(lo, hi))
    theta = x1.scale(0.02) + 0.6
    lam = x2.scale(0.002) + 0.01
    c, s = forms.AFFINE_OPS.cos(theta), forms.AFFINE_OPS.sin(theta)
    m = forms.stack([c * c + lam * s * s, c * s - lam * c * s, c * s - lam * c * s, s * s + lam * c * c], (2, 2))
    b = forms.stack([x1.scale(0.5) + 1.0, x2 - 2.0], (2, 1))
    b.r = b.r + 0.01
    return m, b


def _exact(x1, x2, rho):
    theta, lam = 0.6 + 0.02 * x1, 0.01 * (1 + 0.2 * x2)
    r = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    return np.linalg.solve(r @ np.diag([1.0, lam]) @ r.T, np.array([1 + 0.5 * x1, -2 + x2]) + rho)


@pytest.mark.parametrize("forms", [affine, quadratic])
def test_the_cholesky_basis_proves_what_the_diagonal_one_cannot_and_holds_the_solutions(forms, monkeypatch):
    with affine.quiet():
        monkeypatch.setattr(solves, "BASIS", "diagonal")
        m, b = _family(forms)
        diagonal = forms.solve(m, b).hull()
        monkeypatch.setattr(solves, "BASIS", "cholesky")
        out = forms.solve(m, b).hull()
    assert not np.all(np.isfinite(diagonal.hi))
    assert np.all(np.isfinite(out.lo)) and np.all(np.isfinite(out.hi))
    rng = np.random.default_rng(3)
    worst = 0.0
    for x1, x2, r1, r2 in rng.uniform(-1, 1, (400, 4)):
        exact = _exact(x1, x2, 0.01 * np.array([r1, r2]))
        assert np.all(out.lo[0, :, 0] <= exact) and np.all(exact <= out.hi[0, :, 0])
        worst = max(worst, float(np.max(np.abs(exact))))
    assert np.max(np.maximum(-out.lo, out.hi)) < 1.5 * worst      # within 1.2x here (both forms)


def test_the_remainder_is_needed(monkeypatch):
    """Dropping B's remainder from the enclosure (its image taken as zero) leaves sampled solutions outside it."""
    monkeypatch.setattr(solves, "remainder_image", lambda p, y, eh, ok, r, terms: np.zeros_like(r))
    with affine.quiet():
        m, b = _family(affine)
        b.r = b.r + 0.5
        out = affine.solve(m, b).hull()
    rng = np.random.default_rng(4)
    outside = 0
    for x1, x2, r1, r2 in rng.uniform(-1, 1, (200, 4)):
        exact = _exact(x1, x2, 0.51 * np.sign(np.array([r1, r2])))
        outside += int(np.any(exact < out.lo[0, :, 0]) or np.any(exact > out.hi[0, :, 0]))
    assert outside > 0
