"""intervals.taylor and jets.taylor_centred: second-order derivative enclosures over boxes and the
Taylor form of a composite. Hessians are checked against hand-derived ones at points of the box;
the Taylor form against hand-worked ranges and float values sampled in the box, including a case
where a form that dropped the second-order remainder would exclude a true value."""
import numpy as np
import pytest
import sympy

from psmc_cosim import intervals as iv
from psmc_cosim.intervals import jets, taylor
from psmc_cosim.errors import ParameterError
from test_intervals_jets import composite   # h = A⁻¹·B·A⁻¹·v, the first-order form's case too

X, Y = sympy.symbols("x y", real=True)


def _jet2(fn, lo, hi):
    grad = fn.gradient()
    return taylor.Jet2(fn(lo, hi), grad(lo, hi), grad.gradient()(lo, hi))


def test_the_hessian_of_a_product_and_a_reciprocal_at_a_point():
    """h = x·y at (2, 3): ∇h = (3, 2), ∇²h = [[0, 1], [1, 0]]; 1/x at 2: 1/2, −1/4, 2/x³ = 1/4."""
    p = np.array([[2.0, 3.0]])
    x = _jet2(iv.IntervalFunction(X, (X, Y)), p, p)
    y = _jet2(iv.IntervalFunction(Y, (X, Y)), p, p)
    h = x * y
    assert h.val.lo[0] <= 6 <= h.val.hi[0]
    assert np.allclose(h.der.mid()[0], [3, 2]) and np.allclose(h.hes.mid()[0], [[0, 1], [1, 0]])
    r = x.reciprocal()
    assert np.allclose(r.val.mid()[0], 0.5) and np.allclose(r.der.mid()[0], [-0.25, 0])
    assert np.allclose(r.hes.mid()[0], [[0.25, 0], [0, 0]])
    q = y / x                                      # y/x: ∂²/∂x² = 2y/x³ = 0.75, ∂²/∂x∂y = −1/x² = −0.25
    assert np.allclose(q.hes.mid()[0], [[0.75, -0.25], [-0.25, 0]])


def test_matmul_of_jet2s_holds_the_second_derivative_at_every_point():
    """A = [[x, y], [x·y, 1]], B = [[cos x, 0], [y, x]]: (AB)'' by hand, at points of the box."""
    a = iv.IntervalFunction(sympy.Matrix([[X, Y], [X * Y, 1]]), (X, Y))
    b = iv.IntervalFunction(sympy.Matrix([[sympy.cos(X), 0], [Y, X]]), (X, Y))
    lo, hi = np.array([[0.1, 0.3]]), np.array([[0.4, 0.5]])
    prod = jets.matmul(_jet2(a, lo, hi), _jet2(b, lo, hi))
    rng = np.random.default_rng(1)
    for x, y in lo[0] + rng.random((100, 2)) * (hi[0] - lo[0]):
        # entry (0, 0) = x cos x + y²: ∂xx = −2 sin x − x cos x, ∂xy = 0, ∂yy = 2
        # entry (1, 1) = x: all zero; entry (1, 0) = x·y·cos x + y: ∂xx = −2y sin x − x y cos x, ∂xy = cos x − x sin x
        h00 = [[-2 * np.sin(x) - x * np.cos(x), 0], [0, 2]]
        h10 = [[-2 * y * np.sin(x) - x * y * np.cos(x), np.cos(x) - x * np.sin(x)], [np.cos(x) - x * np.sin(x), 0]]
        for (i, j), want in (((0, 0), h00), ((1, 0), h10), ((1, 1), np.zeros((2, 2)))):
            assert np.all(prod.hes.lo[0, i, j] <= want) and np.all(np.asarray(want) <= prod.hes.hi[0, i, j])


def test_the_taylor_form_of_a_concave_product_is_its_exact_range():
    """h = x·(4 − x) on [1, 3]: range [3, 4]. Natural [1, 3]·[1, 3] = [1, 9]; first order 4 + [−2, 2]·[−1, 1]
    = [2, 6]; Taylor: h(2) = 4, h'(2) = 0, h'' = −2, so 4 + ½·(−2)·[0, 1] = [3, 4]."""
    f = {"x": iv.IntervalFunction(X, (X,))}
    lo, hi = np.array([[1.0]]), np.array([[3.0]])

    def formula(get):
        return get("x") * (4.0 - get("x"))
    first = jets.centred(formula, f, lo, hi)
    second = jets.taylor_centred(formula, f, lo, hi)
    assert first.lo[0] == pytest.approx(2.0) and first.hi[0] == pytest.approx(6.0)
    assert second.lo[0] == pytest.approx(3.0) and second.hi[0] == pytest.approx(4.0)
    assert second.lo[0] <= 3.0 and 4.0 <= second.hi[0]       # rounded outward: the exact ends are inside


def test_the_remainder_is_what_keeps_the_true_minimum_inside():
    """Without the ½h''Δ² term the same form would be h(c) + h'(c)Δ = [4, 4], which misses h(1) = 3: the
    Taylor form must hold h at sampled points, the ends included."""
    f = {"x": iv.IntervalFunction(X, (X,))}
    lo, hi = np.array([[1.0]]), np.array([[3.0]])
    out = jets.taylor_centred(lambda get: get("x") * (4.0 - get("x")), f, lo, hi)
    for x in np.linspace(1.0, 3.0, 41):
        assert out.lo[0] <= x * (4 - x) <= out.hi[0]
    assert out.lo[0] < 4.0 - 0.9


def test_the_taylor_form_holds_the_composite_and_beats_the_first_order_form():
    formula, pieces, floats = composite()
    centre = np.array([0.7, 0.4])
    rng = np.random.default_rng(2)
    first, second = [], []
    for half in (0.2, 0.1, 0.05):
        lo, hi = (centre - half)[None], (centre + half)[None]
        out = jets.taylor_centred(formula, pieces, lo, hi)
        values = np.array([floats(*p) for p in lo[0] + rng.random((300, 2)) * (hi[0] - lo[0])])
        assert np.all(out.lo[0] <= values.min(axis=0)) and np.all(values.max(axis=0) <= out.hi[0])
        true = values.max(axis=0) - values.min(axis=0)
        first.append(float(np.max(jets.centred(formula, pieces, lo, hi).width()[0] - true)))
        second.append(float(np.max(out.width()[0] - true)))
    assert all(s <= f for s, f in zip(second, first))
    assert second[1] / second[2] > 3.2          # the excess still shrinks at least like width²


def test_several_boxes_at_once_agree_with_one_at_a_time():
    formula, pieces, _ = composite()
    lo = np.array([[0.5, 0.2], [0.0, -0.3]])
    hi = lo + np.array([[0.1, 0.2], [0.3, 0.1]])
    both = jets.taylor_centred(formula, pieces, lo, hi)
    for k in range(2):
        one = jets.taylor_centred(formula, pieces, lo[k:k + 1], hi[k:k + 1])
        assert np.array_equal(both.lo[k], one.lo[0]) and np.array_equal(both.hi[k], one.hi[0])


def test_a_piece_without_a_lipschitz_hessian_falls_back_to_the_first_order_form():
    f = iv.IntervalFunction(sympy.Abs(X) * Y, (X, Y))      # its Hessian has a DiracDelta
    lo, hi = np.array([[-0.5, 1.0]]), np.array([[0.5, 2.0]])
    out = jets.taylor_centred(lambda get: get("f") * 2.0, {"f": f}, lo, hi)
    same = jets.centred(lambda get: get("f") * 2.0, {"f": f}, lo, hi)
    assert np.array_equal(out.lo, same.lo) and np.array_equal(out.hi, same.hi)


@pytest.mark.parametrize("width", [0.0, -0.1, 1.5, float("nan")])
def test_maximize_refuses_an_overshoot_width_outside_0_1(width):
    with pytest.raises(ParameterError, match="overshoot_width"):
        iv.maximize(lambda a, b: iv.Interval(a[:, 0], b[:, 0]), [0.0], [1.0], split="overshoot", overshoot_width=width)


def test_a_wider_overshoot_box_still_gives_a_rigorous_bound():
    """sup of x·(4 − x) over [1, 3] is 4: the bound is ≥ 4 whichever thin boxes set the weights."""
    f = iv.IntervalFunction(X * (4 - X) + 0 * Y, (X, Y))
    b = iv.maximize(f.enclose, [1.0, 0.0], [3.0, 1.0], budget=2, split="overshoot", overshoot_width=0.25)
    assert 4.0 <= b.bound <= 4.01 and b.estimate <= 4.0
