"""The batched arithmetic of `verdicts.quadratic` (matmul as matrix products, the corners' forms at once, the hull's
shared sums) and the pruned corners of `corners.quadratic_corners`: the products hold exact rational products (and do
not without their rounding terms), and the enclosures are no wider than those of the forms' elementwise arithmetic
(m products and m − 1 sums per entry, one hull per corner: the code they replaced, rebuilt here from `Quadratic`'s
operators)."""
from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from psmc_cosim.verdicts import affine, corners, quadratic, robot_sets
from psmc_cosim.robots import urdf
from psmc_cosim.verdicts.robot_uncertainty import Uncertainty

ARM3 = Path(__file__).parent / "robots" / "arm3.urdf"


def reference_matmul(x, y):
    """Σ_j x[:, :, j]·y[:, j, :] by the forms' own product and sum, one j at a time."""
    m = (x.c if isinstance(x, quadratic.Quadratic) else x).shape[-1]
    total = None
    for j in range(m):
        left, right = x[:, :, j:j + 1], y[:, j:j + 1, :]
        term = left * right if isinstance(left, quadratic.Quadratic) else right.scale(left)
        total = term if total is None else total + term
    return total


def reference_corners(p, q, v, prune=False):
    """`corners.quadratic_corners` as one hull per corner of w = p + Q·v (reference_matmul for Q·v)."""
    out = [np.empty((len(p.c), len(v)) + p.c.shape[1:]) for _ in range(4)]
    for j, row in enumerate(v):
        w = p + reference_matmul(q, np.broadcast_to(row, q.c.shape[:1] + q.c.shape[2:])[:, :, None])[:, :, 0]
        h, rc = w.hull(), quadratic.centre_radius(w.c, w.r, w.d)
        out[0][:, j], out[1][:, j] = np.maximum(np.abs(h.lo), np.abs(h.hi)), np.maximum(np.maximum(h.lo, -h.hi), 0.0)
        out[2][:, j], out[3][:, j] = np.abs(w.c) + rc, np.maximum(np.abs(w.c) - rc, 0.0)
    return tuple(out)


def reference_bounds(x):
    """The hull's (lo, hi) before the remainder, each sign's pinned point and parabolas formed on their own."""
    sym = x.q + np.swapaxes(x.q, -1, -2)
    pinned = np.abs(x.a) * (1 - 4 * x.d * quadratic.U) > np.add.reduce(np.abs(sym), axis=-1)
    free = ~pinned
    cut = x.q * (free[..., :, None] & free[..., None, :])
    out = []
    for sign in (1.0, -1.0):
        z = np.where(pinned, sign * np.sign(x.a), 0.0)
        shift = np.einsum("...e,...e->...", x.a, z) + np.einsum("...e,...ef,...f->...", z, x.q, z)
        lin = np.where(free, x.a + np.einsum("...ef,...f->...e", sym, z), 0.0)
        lo, hi = quadratic.parabola_bounds(lin, cut)
        out.append(shift + (hi if sign > 0 else lo))
    return out[1], out[0]


def random_form(rng, shape, d, radius):
    c = rng.normal(size=shape)
    a = rng.normal(size=shape + (d,)) * rng.uniform(0.01, 0.3, shape + (1,))
    a[rng.random(a.shape) < 0.3] = 0.0
    q = rng.normal(size=shape + (d, d)) * 0.02
    return quadratic.Quadratic(c, a, radius * rng.random(shape), q)


def exact_value(x, index, eps):
    """The form's float polynomial c + a·ε + εᵀqε at the rational point ``eps``, exactly (without its remainder)."""
    c, a, q = Fraction(float(x.c[index])), x.a[index], x.q[index]
    d = len(eps)
    return (c + sum(Fraction(float(a[e])) * eps[e] for e in range(d))
            + sum(Fraction(float(q[e, f])) * eps[e] * eps[f] for e in range(d) for f in range(d)))


@pytest.mark.parametrize("kind", ["float-form", "form-float", "form-form"])
def test_matmul_holds_the_exact_product_at_points(kind):
    """Exact factors (r = 0, d = 3) and rational points ε: Σ_j x_ij(ε)·y_jl(ε) in rationals lies within the product's
    float polynomial at ε ± r."""
    rng = np.random.default_rng(11)
    x = random_form(rng, (2, 3, 4), 3, 0.0) if kind != "float-form" else rng.normal(size=(2, 3, 4))
    y = random_form(rng, (2, 4, 2), 3, 0.0) if kind != "form-float" else rng.normal(size=(2, 4, 2))
    with quadratic.quiet():
        z = quadratic.matmul(x, y)
    for _ in range(3):
        eps = [Fraction(int(v), 64) for v in rng.integers(-64, 65, 3)]
        for k, i, col in np.ndindex(2, 3, 2):
            xi = [exact_value(x, (k, i, j), eps) if kind != "float-form" else Fraction(float(x[k, i, j])) for j in range(4)]
            yl = [exact_value(y, (k, j, col), eps) if kind != "form-float" else Fraction(float(y[k, j, col])) for j in range(4)]
            true = sum(p * s for p, s in zip(xi, yl))
            assert abs(exact_value(z, (k, i, col), eps) - true) <= Fraction(float(z.r[k, i, col])), (kind, k, i, col)


def test_the_products_rounding_terms_are_needed(monkeypatch):
    """Float matrices times exact constant forms (no symbols' terms: the remainder is the rounding alone): every
    entry holds the exact rational product, and with u = 0 some entry does not."""
    rng = np.random.default_rng(4)
    x, cy = rng.normal(size=(3, 5, 6)), rng.normal(size=(3, 6, 4))
    exact = [[[sum(Fraction(float(x[k, i, j])) * Fraction(float(cy[k, j, col])) for j in range(6)) for col in range(4)]
              for i in range(5)] for k in range(3)]

    def held():
        for left, right in ((x, quadratic.constant(cy, 1, 2)[0]), (quadratic.constant(x, 1, 2)[0], cy),
                            (quadratic.constant(x, 1, 2)[0], quadratic.constant(cy, 1, 2)[0])):
            z = quadratic.matmul(left, right)
            yield all(abs(Fraction(float(z.c[k, i, col])) - exact[k][i][col]) <= Fraction(float(z.r[k, i, col]))
                      for k, i, col in np.ndindex(3, 5, 4))
    assert all(held())
    monkeypatch.setattr(quadratic, "U", 0.0)
    monkeypatch.setattr(quadratic, "TINY", 0.0)
    assert not all(held())


def test_matmul_is_no_wider_than_the_elementwise_sums():
    """Random forms with remainders (K = 8, 5 × 5 times 5 × 3, d = 9) and dense random float factors: the batched
    product of two forms has at most the elementwise sums' remainder (their r is inflated once, not 2m − 1 times);
    with a float factor its rounding term, γ_k per term, can exceed the one the sums' partial magnitudes give where
    they cancel, by at most 1e-8 of r here (measured 5e-10 to 1e-9); the hulls are within theirs to 4 ulps (the centres'
    floats are summed in another order)."""
    rng = np.random.default_rng(8)
    x, y, f = random_form(rng, (8, 5, 5), 9, 1e-6), random_form(rng, (8, 5, 3), 9, 1e-6), rng.normal(size=(8, 5, 5))
    with quadratic.quiet():
        for left, right, slack in ((x, y, 0.0), (f, y, 1e-8), (x, f[:, :, :3], 1e-8)):
            new, old = quadratic.matmul(left, right), reference_matmul(left, right)
            assert np.all(new.r <= old.r * (1 + slack))
            hn, ho = new.hull(), old.hull()
            tol = 4 * np.spacing(np.maximum(np.abs(ho.lo), np.abs(ho.hi)))
            assert np.all(hn.lo >= ho.lo - tol) and np.all(hn.hi <= ho.hi + tol)


def test_the_hull_has_the_floats_of_each_sign_formed_alone():
    """Quadratic.bounds (one pinned point and one cross bound for both ends) gives the same floats as forming each
    end on its own (`reference_bounds`), with pinned and free symbols both present."""
    rng = np.random.default_rng(5)
    for d, scale in ((21, 0.01), (6, 0.3), (2, 1.0)):
        x = random_form(rng, (300,), d, 1e-3)
        x = quadratic.Quadratic(x.c, x.a, x.r, x.q * scale / 0.02)
        lo, hi = x.bounds()
        ref_lo, ref_hi = reference_bounds(x)
        assert np.array_equal(lo, ref_lo) and np.array_equal(hi, ref_hi)


def test_pruned_corners_keep_the_supremum():
    """sup over the corners of |w_i| (K = 6, n = 4, 16 corners, d = 7): the pruned corners' largest upper end is at
    most the one over every corner's hull and their largest lower end the same, some corners are pruned (their
    upper ends differ), and both are within the reference's one hull per corner (to 4 ulps)."""
    rng = np.random.default_rng(2)
    p, q = random_form(rng, (6, 4), 7, 1e-5), random_form(rng, (6, 4, 4), 7, 1e-5)
    q = quadratic.Quadratic(q.c * 3.0, q.a * 0.3, q.r, q.q * 0.3)
    v = corners.vertices(np.array([[-1.0, 2.0], [-0.5, 0.5], [0.0, 3.0], [-2.0, -1.0]]))
    with quadratic.quiet():
        pruned = corners.quadratic_corners(p, q, v, prune=True)
        whole = corners.quadratic_corners(p, q, v, prune=False)
        ref = reference_corners(p, q, v)
    assert np.any(pruned[0] != whole[0])
    assert np.all(pruned[0].max(axis=1) <= whole[0].max(axis=1))
    assert np.array_equal(pruned[1].max(axis=1), whole[1].max(axis=1))
    for j in (0, 2):
        tol = 4 * np.spacing(ref[j].max(axis=1))
        assert np.all(pruned[j].max(axis=1) <= ref[j].max(axis=1) + tol)
        assert np.all(pruned[j + 1].max(axis=1) >= ref[j + 1].max(axis=1) - tol)


def test_w_on_arm3_is_no_wider_than_with_the_elementwise_arithmetic(monkeypatch):
    """arm3 (link3's mass 1.08 kg in the model, ±10 %), 6 boxes of 1/4 of the range, ORDER 2: the enclosure of
    sup_U |w_i| with the batched products and pruned corners lies within the one with the elementwise sums and one
    hull per corner (`reference_matmul`, `reference_corners`), with no tolerance."""
    plant, estimate = urdf.load(ARM3), urdf.load(ARM3, overrides={"link3": {"mass": 1.08}})
    q_box, qd_box = np.array([[-0.3, 0.3], [-0.2, 0.4], [0.05, 0.2]]), np.array([[-1.0, 1.0]] * 3)
    u_box = np.array([[-10.0, 10.0], [-5.0, 25.0], [-3.0, 7.0]])
    c2, D = np.full(3, 25.0), np.array([10.0, 6.0, 20.0])
    enc = robot_sets.from_models(plant, estimate, q_box, qd_box, u_box, Uncertainty(mass=0.1))
    rng = np.random.default_rng(6)
    span = enc.box.hi - enc.box.lo
    lo = enc.box.lo + rng.random((6, 9)) * 0.75 * span
    hi = lo + 0.25 * span
    enc.order = 2
    new = enc.reaching_terms(c2, D)[3](lo, hi)
    monkeypatch.setattr(quadratic, "matmul", reference_matmul)
    monkeypatch.setattr(corners, "quadratic_corners", reference_corners)
    enc._last = None
    old = enc.reaching_terms(c2, D)[3](lo, hi)
    assert np.all(np.isfinite(new.hi)) and np.all(new.lo >= old.lo) and np.all(new.hi <= old.hi)
    assert affine.U == quadratic.U
