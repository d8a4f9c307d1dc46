"""intervals.jets: forward-mode derivative enclosures over boxes and the centred (mean-value) form
of a composite. Each enclosure must contain values computed independently in floats at points of
the box, and the centred form's overestimate must shrink like width² where the composite of
interval products shrinks like width."""
import numpy as np
import pytest
import sympy

from psmc_cosim import intervals as iv
from psmc_cosim.intervals import jets

X, Y = sympy.symbols("x y", real=True)


def _points(lo, hi, k=400, seed=0):
    rng = np.random.default_rng(seed)
    return lo + rng.random((k, lo.size)) * (hi - lo)


def test_the_jet_of_a_product_and_quotient_holds_the_derivative_at_every_point():
    """h = f·g/(2 + g) with f = sin x·y, g = x² + cos y: its derivative by hand (quotient rule)."""
    f = iv.IntervalFunction(sympy.sin(X) * Y, (X, Y))
    g = iv.IntervalFunction(X ** 2 + sympy.cos(Y), (X, Y))
    lo, hi = np.array([[0.2, -0.5]]), np.array([[0.6, 0.1]])
    h = jets.of(f, lo, hi) * jets.of(g, lo, hi) / (2.0 + jets.of(g, lo, hi))
    for x, y in _points(lo[0], hi[0]):
        fv, gv = np.sin(x) * y, x ** 2 + np.cos(y)
        fx, fy, gx, gy = np.cos(x) * y, np.sin(x), 2 * x, -np.sin(y)
        value = fv * gv / (2 + gv)
        # d/dz (f g/(2+g)) = (f' g + f g')/(2+g) − f g g'/(2+g)²
        der = [(a * gv + fv * b) / (2 + gv) - fv * gv * b / (2 + gv) ** 2 for a, b in ((fx, gx), (fy, gy))]
        assert h.val.lo[0] <= value <= h.val.hi[0]
        assert np.all(h.der.lo[0] <= der) and np.all(der <= h.der.hi[0])


def test_matmul_of_jets_holds_the_product_rule():
    a = iv.IntervalFunction(sympy.Matrix([[X, Y], [X * Y, 1]]), (X, Y))
    b = iv.IntervalFunction(sympy.Matrix([[sympy.cos(X), 0], [Y, X]]), (X, Y))
    lo, hi = np.array([[0.1, 0.3]]), np.array([[0.4, 0.5]])
    p = jets.matmul(jets.of(a, lo, hi), jets.of(b, lo, hi))
    v = jets.matvec(jets.of(a, lo, hi), jets.of(b, lo, hi)[..., 0])
    for x, y in _points(lo[0], hi[0], 100):
        am, bm = np.array([[x, y], [x * y, 1]]), np.array([[np.cos(x), 0], [y, x]])
        dam = np.array([[[1, 0], [0, 1]], [[y, x], [0, 0]]])          # (2, 2, d)
        dbm = np.array([[[-np.sin(x), 0], [0, 0]], [[0, 1], [1, 0]]])
        der = np.einsum("ijd,jk->ikd", dam, bm) + np.einsum("ij,jkd->ikd", am, dbm)
        assert np.all(p.val.lo[0] <= am @ bm) and np.all(am @ bm <= p.val.hi[0])
        assert np.all(p.der.lo[0] <= der) and np.all(der <= p.der.hi[0])
        assert np.all(v.val.lo[0] <= am @ bm[:, 0]) and np.all(am @ bm[:, 0] <= v.val.hi[0])


def composite():
    """h = A⁻¹·B·A⁻¹·v with A = [[2 + cos x, sin y], [sin y, 3]], B = [[1, x], [x, 1]], v = (1, y):
    a product of functions of the same (x, y), where interval products lose the dependency."""
    a = sympy.Matrix([[2 + sympy.cos(X), sympy.sin(Y)], [sympy.sin(Y), 3]])
    pieces = {"adj": iv.IntervalFunction(a.adjugate(), (X, Y)), "det": iv.IntervalFunction(a.det(), (X, Y)),
              "B": iv.IntervalFunction(sympy.Matrix([[1, X], [X, 1]]), (X, Y)),
              "v": iv.IntervalFunction(sympy.Matrix([1, Y]), (X, Y))}

    def formula(get):
        inv = get("adj") / jets.per_box(get("det"), 2)
        return jets.matvec(jets.matmul(jets.matmul(inv, get("B")), inv), get("v")[..., 0])

    def floats(x, y):
        am = np.array([[2 + np.cos(x), np.sin(y)], [np.sin(y), 3]])
        inv = np.linalg.inv(am)
        return inv @ np.array([[1, x], [x, 1]]) @ inv @ np.array([1, y])
    return formula, pieces, floats


def test_the_centred_form_holds_the_composite_and_shrinks_like_width_squared():
    formula, pieces, floats = composite()
    centre = np.array([0.7, 0.4])
    natural, centred = [], []
    for half in (0.1, 0.05, 0.025):
        lo, hi = (centre - half)[None], (centre + half)[None]
        out = jets.centred(formula, pieces, lo, hi)
        plain = formula(lambda k, a=lo, b=hi: pieces[k].enclose(a, b))
        values = np.array([floats(*p) for p in _points(lo[0], hi[0], 300)])
        assert np.all(out.lo[0] <= values.min(axis=0)) and np.all(values.max(axis=0) <= out.hi[0])
        true = values.max(axis=0) - values.min(axis=0)
        natural.append(float(np.max(plain.width()[0] - true)))
        centred.append(float(np.max(out.width()[0] - true)))
    # halving the box: the natural composite's excess about halves, the centred one's about quarters
    assert natural[1] / natural[2] < 2.6
    assert centred[1] / centred[2] > 3.2 and centred[0] / centred[1] > 3.0
    assert centred[2] < natural[2] / 4


def test_on_point_boxes_the_centred_form_is_the_formula_at_the_point():
    formula, pieces, floats = composite()
    p = np.array([[0.3, -0.2]])
    out = jets.centred(formula, pieces, p, p)
    assert np.all(out.lo[0] <= floats(0.3, -0.2)) and np.all(floats(0.3, -0.2) <= out.hi[0])
    assert np.all(out.width() < 1e-12)


def test_a_piece_without_gradient_falls_back_to_the_natural_form():
    f = iv.IntervalFunction(sympy.sign(X) * Y, (X, Y))             # its derivative has a DiracDelta
    lo, hi = np.array([[-0.5, 1.0]]), np.array([[0.5, 2.0]])
    out = jets.centred(lambda get: get("f") * 2.0, {"f": f}, lo, hi)
    assert out.lo[0] == pytest.approx(-4.0) and out.hi[0] == pytest.approx(4.0)
