"""Linear solves M⁻¹·B on forms over boxes (`affine.solve`, `quadratic.solve`): rigorous, in floats.

The forms' module (`affine` or `quadratic`) is passed in (``forms``: its ``matmul``, ``add_interval`` and ``exact``),
so this module imports neither. M is scaled by powers of two (exact) to S·M·S with a diagonal near 1, then brought
near I by the float matrix P (`whitened`; `BASIS`): N = P·S·M·S·Pᵀ (`solve`). The Neumann bound of the
tail is taken in the norm weighted by the Perron vector of |Ê| (`neumann_bound`).
"""
from __future__ import annotations

import contextlib

import numpy as np

from .. import intervals as iv
from ..intervals.arith import Interval, down, up

U = 2.0 ** -53


def scaled_inverse(m):
    """The preparation of a solve with the form matrices ``m`` (K, n, n), Affine or `quadratic.Quadratic`: the
    powers of two s (K, n) with diag(S·M·S) near 1 (exact), S·M·S, the float inverse Y of its centre (0 where
    it is not finite) and (K,) ok where it is."""
    n = m.c.shape[-1]
    diag = np.diagonal(m.c, axis1=-2, axis2=-1)
    s = np.where(diag > 0, np.exp2(np.round(-0.5 * np.log2(np.where(diag > 0, diag, 1.0)))), 1.0)
    ms = m.scale(s[:, :, None] * s[:, None, :])
    ok = np.all(np.isfinite(ms.c), axis=(-2, -1))
    centre = np.where(ok[:, None, None], ms.c, np.eye(n))
    try:
        y = np.linalg.inv(centre)
    except np.linalg.LinAlgError:
        y = np.linalg.pinv(centre)
    ok &= np.all(np.isfinite(y), axis=(-2, -1))
    return s, ms, np.where(ok[:, None, None], y, 0.0), ok


BASIS = "cholesky"
"""The basis `solve` bounds its residual in: "cholesky", the centre's Cholesky factor (P = L⁻¹ with L·Lᵀ = S·M_c·S,
so P·S·M·S·Pᵀ is near I: the residual E is the relative variation of M in its own energy norm, symmetric), or
"diagonal", the powers of two S alone. Measured on the Panda's tube (h = 1 ms, slices of 0.03 rad in q): the
weighted norm of |Ê| for M̂ on 4 slices 0.52-1.72 in the diagonal basis, 0.14-0.33 in the Cholesky one (the
sampled spectral norm of the variation 0.1-0.3); the diagonal one did not prove M̂ nonsingular on 2 of the 4."""


def whitened(m, forms):
    """The preparation of a solve (`solve`): (S (K, n) powers of two, P (K, n, n) floats, N = P·S·M·S·Pᵀ (a form),
    the float inverse Y of N's centre, (K,) ok). P = L⁻¹ for the Cholesky factor L of the centre of S·M·S where
    it has one (`BASIS`), else I. Any float P serves: N nonsingular proves P and M nonsingular."""
    n = m.c.shape[-1]
    s, ms, y, ok = scaled_inverse(m)
    k = len(s)
    p = np.broadcast_to(np.eye(n), (k, n, n)).copy()
    if BASIS == "cholesky":
        centre = np.where(ok[:, None, None], 0.5 * (ms.c + np.swapaxes(ms.c, 1, 2)), np.eye(n))
        try:
            p = np.linalg.inv(np.linalg.cholesky(centre)) if k else p
        except np.linalg.LinAlgError:              # some centre not positive definite: those boxes keep I
            for j in range(k):
                with contextlib.suppress(np.linalg.LinAlgError):
                    p[j] = np.linalg.inv(np.linalg.cholesky(centre[j]))
        good = np.all(np.isfinite(p), axis=(-2, -1))
        p = np.where(good[:, None, None], p, np.eye(n))
        ms = forms.matmul(forms.matmul(p, ms), np.swapaxes(p, 1, 2))
        c = np.where(np.all(np.isfinite(ms.c), axis=(-2, -1))[:, None, None], ms.c, np.eye(n))
        with contextlib.suppress(np.linalg.LinAlgError):
            y = np.where(ok[:, None, None], np.linalg.inv(c), 0.0)
        ok = ok & np.all(np.isfinite(y), axis=(-2, -1))
    return s, p, ms, np.where(ok[:, None, None], y, 0.0), ok


def solve(m, b, terms, forms, depth=1):
    """X = M⁻¹·B for form matrices M (K, n, n) and B (K, n, l) (module docstring; ``forms`` the forms' module,
    this one or `quadratic`); unbounded where M is not proved nonsingular on the box.

    M is scaled by powers of two (exact) to S·M·S with a diagonal near 1 and brought near I by P (`whitened`:
    N = P·S·M·S·Pᵀ), Y is the float inverse of N's centre and E = I − Y·N (a form). B's form is split into
    its exact part B₁ (the form without its remainder) and the remainder ρ (|ρ| ≤ r). For B₁, X' = N⁻¹·P·S·B₁
    solves (I − E)·X' = X₀ = Y·P·S·B₁, so X' = X₀ + E·X₀ + … + E^depth·X₀ + E^(depth+1)·X' exactly (depth 1 here,
    2 for `quadratic`: its tail is third order), and E^(depth+1)·X' is enclosed through |X'| ≤ Σ_{k<K} |Ê|^k·|X₀|
    + e^K/(1 − e)·‖X₀‖_v·v (per column; e = ‖Ê‖_v < 1 in the norm weighted by |Ê|'s Perron vector v, which
    proves N, so M, nonsingular): a term of the size of the solution, not of |M⁻¹|·|B|; then S·Pᵀ·X'. The
    remainder's image (S·M·S)⁻¹·S·ρ is bounded in the scaled basis (`remainder_image`), where it does not pass
    through |Pᵀ|·|P|.
    """
    n = m.c.shape[-1]
    s, p, ns, y, ok = whitened(m, forms)
    e = forms.matmul(y, ns).scale(-1.0) + np.eye(n)
    bs = b.scale(s[:, :, None])
    linear = forms.exact(bs)
    x0 = forms.matmul(y, forms.matmul(p, linear) if BASIS == "cholesky" else linear)
    eh = e.hull()
    bound, ok = neumann_bound(eh, x0.hull(), ok, terms)
    out = x0
    for _ in range(depth):
        out = x0 + forms.matmul(e, out)
        bound = iv.matmul(eh, bound)
    out = forms.add_interval(out, iv.matmul(eh, bound))
    if BASIS == "cholesky":
        out = forms.matmul(np.swapaxes(p, 1, 2), out)
    rest = remainder_image(p, y, eh, ok, bs.r, terms)
    out = forms.add_interval(out, Interval(-rest, rest)).scale(s[:, :, None])
    out.r = np.where(ok[:, None, None], out.r, np.inf)
    return out


def remainder_image(p, y, eh, ok, r, terms):
    """G ≥ |(S·M·S)⁻¹·ρ| entrywise for every |ρ| ≤ r (K, n, l) (`solve`; infinite where not ``ok``): with
    (S·M·S)⁻¹ = Pᵀ·Y·P + Pᵀ·E·N⁻¹·P, G = |Pᵀ·Y·P|·r + |Pᵀ|·|Ê|·Z, Z ≥ |N⁻¹·P·ρ| the Neumann bound from
    |Y·P|·r (every product rounded up)."""
    pt, r = Interval(np.swapaxes(p, 1, 2)), Interval(r)
    yp = iv.matmul(Interval(y), Interval(p))
    centre = iv.matmul(Interval(iv.matmul(pt, yp).mag()), r).hi
    z0 = iv.matmul(Interval(yp.mag()), r).hi
    z = neumann_bound(eh, Interval(-z0, z0), ok, terms)[0].hi
    spread = iv.matmul(Interval(pt.mag()), iv.matmul(Interval(eh.mag()), Interval(z))).hi
    g = up(centre + spread)
    return np.where(ok[:, None, None] & np.isfinite(g), g, np.inf)


def perron_weights(e_abs, rounds=16):
    """Positive weights v (K, n) with |Ê|·v ≈ ρ(|Ê|)·v: power iterations of v ↦ |Ê|v/‖|Ê|v‖∞ + v/‖v‖∞ from
    ones (the shift keeps a cyclic |Ê|, such as [[0, a], [b, 0]], from oscillating), floored at 1e-6 of the
    largest entry (floats only; `weighted_norm` bounds what they give rigorously)."""
    v = np.ones(e_abs.shape[:-1])
    for _ in range(rounds):
        step = np.einsum("kij,kj->ki", e_abs, v)
        top = np.max(step, axis=-1, keepdims=True)
        v = step / np.where(top > 0, top, 1.0) + v / np.max(v, axis=-1, keepdims=True)
        v = np.maximum(v / np.max(v, axis=-1, keepdims=True), 1e-6)
    return np.where(np.isfinite(v), v, 1.0)


def weighted_norm(e_abs, v):
    r"""An upper bound of $\|\hat E\|_v = \max_i (|\hat E|\,v)_i / v_i$ (rounded up) for magnitudes
    ``e_abs`` ≥ 0 (K, n, n) and weights v > 0 (K, n): the norm of $x \mapsto \max_i |x_i|/v_i$. It bounds
    $\rho(|\hat E|) \ge \rho(E)$ for every member E, so $\|\hat E\|_v < 1$ proves I − E nonsingular."""
    prod = iv.matmul(Interval(e_abs), Interval(v[..., None])).hi[..., 0]
    return np.max(up(prod / v), axis=-1)


def neumann_bound(eh, x0, ok, terms):
    r"""(Interval ±X ⊇ (I − E)⁻¹·X₀ entrywise, whether $e = \|\hat E\|_v < 1$ proved I − E nonsingular), v the
    Perron weights of |Ê| (`perron_weights`): X = Σ_{k<K} |Ê|^k·|X₀| + e^K/(1 − e)·‖X₀‖_v·v per column (the
    Neumann series Σ E^k·X₀; K = ``terms``). From $|\hat E|\,v \le e\,v$: $|\hat E|^k x \le e^k \|x\|_v\,v$ for
    x ≥ 0, so the tail $\sum_{k \ge K} |\hat E|^k |X_0|$ is at most $e^K/(1 - e)\,\|X_0\|_v\,v$. The weights
    make e the spectral radius of |Ê| nearly (on the UR5's tube half of ‖Ê‖∞), where ‖Ê‖∞ ≥ 1 proved nothing."""
    e_abs = Interval(eh.mag())
    weights = perron_weights(e_abs.hi)
    enorm = weighted_norm(e_abs.hi, weights)
    ok = ok & (enorm < 1.0)
    cols = Interval(x0.mag())
    xnorm = np.max(up(cols.hi / weights[..., None]), axis=-2)               # (K, l): ‖column‖_v
    factor = up(up(enorm ** terms * (1 + 4 * terms * U)) / down(1.0 - enorm))
    beta = up(up(np.where(ok, factor, np.inf)[:, None] * xnorm)[:, None, :] * weights[..., None])
    power = total = cols
    for _ in range(terms - 1):
        power = Interval(iv.matmul(e_abs, power).hi)
        total = Interval((total + power).hi)
    bound = up(total.hi + beta)
    bound = np.where(ok[:, None, None] & np.isfinite(bound), bound, np.inf)
    return Interval(-bound, bound), ok
