"""Second-order forms (verdicts.quadratic) and the robot enclosures on them (robot_enclosures ORDER 2): they
hold sampled values of known functions and of W (computed independently by design.tube_bounds' float code),
a product of two symbols is exact where the affine form is not, they are narrower than the affine forms on a
stated box, and their rounding terms are needed (the test fails with u = 0)."""
from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np

from psmc_cosim.design import tube_bounds
from psmc_cosim.robots import urdf
from psmc_cosim.verdicts import affine, quadratic
from psmc_cosim.verdicts import robot_sets
from psmc_cosim.verdicts.robot_uncertainty import Uncertainty

ARM3 = Path(__file__).parent / "robots" / "arm3.urdf"


def _xy(forms, lo, hi):
    lo, hi = np.atleast_2d(lo), np.atleast_2d(hi)
    return forms.inputs(lo, hi, [0, 1], forms.symbols(lo, hi))


def _f(forms, x, y):
    """sin(x·y + x)·cos(y) + x²·y on either kind of form (or floats with numpy)."""
    with np.errstate(all="ignore"):
        return forms.sin(x * y + x) * forms.cos(y) + x * x * y


def test_a_product_of_two_symbols_is_exact():
    """x, y ∈ [1, 3]: x·y = 4 + 2ε₁ + 2ε₂ + ε₁ε₂ ranges over [1, 9]. The affine form puts ε₁ε₂ in its remainder
    (±1 around 4 ± 4: [−1, 9]); the quadratic one keeps it, is monotone in each ε (|2| > |1|), so its hull is the
    corners' values 1 and 9 (to rounding)."""
    lo, hi = np.array([1.0, 1.0]), np.array([3.0, 3.0])
    (xa, ya), (xq, yq) = _xy(affine, lo, hi), _xy(quadratic, lo, hi)
    a, q = (xa * ya).hull(), (xq * yq).hull()
    assert abs(a.lo[0] + 1.0) < 1e-12 and abs(a.hi[0] - 9.0) < 1e-12
    assert q.lo[0] <= 1.0 <= q.lo[0] + 1e-12 and q.hi[0] - 1e-12 <= 9.0 <= q.hi[0]


def test_the_forms_hold_sampled_values_and_the_quadratic_one_is_narrower():
    """_f over random boxes: every sampled value (corners included) in both hulls; on the box centred at
    (0.3, −0.05) of width 0.2 the quadratic hull's excess over the sampled range is under 1/4 of the affine one's
    (measured: 0.0055 vs 0.040)."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        centre, width = rng.uniform(-1.5, 1.5, 2), rng.uniform(0.01, 1.0, 2)
        lo, hi = centre - width / 2, centre + width / 2
        pts = lo + rng.random((4000, 2)) * (hi - lo)
        values = _f(np, pts[:, 0], pts[:, 1])
        for forms in (affine, quadratic):
            h = _f(forms, *_xy(forms, lo, hi)).hull()
            assert h.lo[0] <= values.min() and values.max() <= h.hi[0]
    lo, hi = np.array([0.2, -0.15]), np.array([0.4, 0.05])
    grid = np.stack(np.meshgrid(np.linspace(lo[0], hi[0], 301), np.linspace(lo[1], hi[1], 301)), -1).reshape(-1, 2)
    true = np.ptp(_f(np, grid[:, 0], grid[:, 1]))
    wa, wq = (float(np.squeeze(h.hi - h.lo)) for h in (_f(m, *_xy(m, lo, hi)).hull() for m in (affine, quadratic)))
    assert true < wq < wa and wq - true < 0.25 * (wa - true), (true, wq, wa)


def test_the_solve_holds_sampled_solutions():
    """M(x, y) = [[2 + x, y], [y, 3 − x]], b = [1, x·y]: M⁻¹b at sampled points of the box lies in the hull."""
    lo, hi = np.array([-0.3, -0.4]), np.array([0.2, 0.1])
    with quadratic.quiet():
        x, y = _xy(quadratic, lo, hi)
        m = quadratic.stack([x + 2.0, y, y, 3.0 - x], (2, 2))
        b = quadratic.stack([quadratic.constant(1.0, 1, 2), x * y], (2,))
        h = quadratic.solve(m, b[:, :, None]).hull()
    pts = lo + np.random.default_rng(2).random((2000, 2)) * (hi - lo)
    for px, py in pts:
        s = np.linalg.solve([[2 + px, py], [py, 3 - px]], [1.0, px * py])
        assert np.all(h.lo[0, :, 0] <= s) and np.all(s <= h.hi[0, :, 0])
    assert np.all(h.hi - h.lo < 0.5)


def test_the_rounding_terms_are_needed(monkeypatch):
    """x = 1 + 2⁻²⁰ + 2⁻⁴⁰·3 (exact) squared 12 times: the float squares drift from the exact x^4096 by far more
    than the hull's last ulps, so the hull holds the exact value only with the rounding terms (u = 0 drops them)."""
    x0 = 1.0 + 2.0 ** -20 + 3 * 2.0 ** -40
    exact = Fraction(x0) ** 4096

    def hull():
        (x,) = quadratic.inputs(np.array([[x0]]), np.array([[x0]]), [0], {})
        for _ in range(12):
            x = x * x
        h = x.hull()
        return Fraction(float(h.lo[0])) <= exact <= Fraction(float(h.hi[0]))
    assert hull()
    monkeypatch.setattr(quadratic, "U", 0.0)
    monkeypatch.setattr(affine, "U", 0.0)      # the inputs' rounding is affine's
    assert not hull()


def test_order_two_holds_w_on_arm3_and_narrows_it():
    """arm3 (link3's mass 1.08 kg in the model, ±10 % on every body), boxes of 1/4 of the range per axis: W_i of
    plants at points of each box (tube_bounds' float code) lie in the order-2 enclosure, whose largest upper end
    over the members' largest value is below the order-1 one's on most boxes."""
    plant, estimate = urdf.load(ARM3), urdf.load(ARM3, overrides={"link3": {"mass": 1.08}})
    q_box, qd_box = np.array([[-0.3, 0.3], [-0.2, 0.4], [0.05, 0.2]]), np.array([[-1.0, 1.0]] * 3)
    u_box = np.array([[-10.0, 10.0], [-5.0, 25.0], [-3.0, 7.0]])
    c2, D = np.full(3, 25.0), np.array([10.0, 6.0, 20.0])
    enc = robot_sets.from_models(plant, estimate, q_box, qd_box, u_box, Uncertainty(mass=0.1))
    rng = np.random.default_rng(5)
    span = enc.box.hi - enc.box.lo
    lo = enc.box.lo + rng.random((8, 9)) * 0.75 * span
    hi = lo + 0.25 * span
    enc.order = 1                   # affine forms (the default is ORDER = 2)
    old = enc.reaching_terms(c2, D)[3](lo, hi)
    enc.order, enc._last = 2, None
    new = enc.reaching_terms(c2, D)[3](lo, hi)
    better = 0
    for b in range(len(lo)):
        points = lo[b] + rng.random((10, 9)) * (hi[b] - lo[b])
        members = np.array([tube_bounds.reaching_need(estimate, [tube_bounds.scaled(plant, x[6:])], x[:3, None],
                                                      x[3:6, None], u_box, c2, D) for x in points])
        assert np.all(new.lo[b] <= members.min(axis=0) * (1 + 1e-9)) and np.all(members.max(axis=0) <= new.hi[b] * (1 + 1e-9))
        best = members.max()
        better += (new.hi[b].max() - best) < 0.5 * (old.hi[b].max() - best)
    assert better >= 6, better
