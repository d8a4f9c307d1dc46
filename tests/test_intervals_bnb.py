"""psmc_cosim.intervals: branch and bound, the affine-in-u supremum and the definiteness proofs.

Every expected supremum or infimum is worked by hand in the test's comment. The bounds must
hold it (sup ≤ bound, estimate ≤ sup), and the verdicts must follow.
"""
import math
import time

import numpy as np
import pytest
import sympy

from psmc_cosim.errors import ParameterError
from psmc_cosim.intervals import (AffineInU, Interval, IntervalFunction, abs_component, component, condition,
                                  least_eigenvalue, least_eigenvalue_lower, maximize, minimize, positive_stable,
                                  positive_stable_lower)

x, y, t = sympy.symbols("x y t", real=True)


def test_sup_of_abs_x_sin_y_plus_x_squared():
    # |x·sin y + x²| on [0.5, 1.5] × [−1, 2]: x·(sin y + x) ≥ x(x − 1) ≥ −1/4, and the largest value is at
    # x = 1.5, y = π/2: 1.5 + 2.25 = 3.75.
    f = IntervalFunction(x * sympy.sin(y) + x ** 2, (x, y))
    r = maximize(abs_component(f, ()), [0.5, -1.0], [1.5, 2.0], budget=10, rtol=1e-6, names=("x", "y"))
    assert r.estimate <= 3.75 <= r.bound
    assert r.bound - r.estimate <= 1e-5 and r.reason == "tolerance"
    assert abs(r.witness[0] - 1.5) < 1e-6 and abs(r.witness[1] - math.pi / 2) < 1e-3
    assert r.verdict(3.76).status == "proved"
    v = r.verdict(3.7)
    assert v.status == "fails" and v.text.startswith("fails at x = 1.5, y = 1.57") and set(v.point) == {"x", "y"}


def test_inf_of_x_sin_y_plus_x_squared():
    # on [0.5, 1.5] × [−2, 2]: sin y = −1 at y = −π/2, and x² − x is least at x = 0.5: −0.25
    f = IntervalFunction(x * sympy.sin(y) + x ** 2, (x, y))
    r = minimize(component(f, ()), [0.5, -2.0], [1.5, 2.0], budget=10, rtol=1e-6)
    assert r.sense == "inf" and r.bound <= -0.25 <= r.estimate
    assert r.gap < 1e-5
    assert r.verdict(-0.26).status == "proved" and r.verdict(-0.2).status == "fails"


def test_least_eigenvalue_of_a_2x2_matrix_in_closed_form():
    # S(t) = [[2 + t, 1], [1, 2 − t]] has λ = 2 ± √(1 + t²); on t ∈ [−1, 0.5] the least is 2 − √2 at t = −1
    s = IntervalFunction(sympy.Matrix([[2 + t, 1], [1, 2 - t]]), (t,))
    r = minimize(least_eigenvalue(s), [-1.0], [0.5], budget=10, rtol=1e-6)
    true = 2 - math.sqrt(2)
    assert r.bound <= true <= r.estimate and r.gap < 1e-5
    assert abs(r.witness[0] + 1) < 1e-6
    assert r.verdict(0.5).status == "proved"
    assert r.verdict(0.6).status == "fails"
    one_box = least_eigenvalue_lower(s([-1.0], [0.5]))
    assert one_box[0] <= true


def test_a_matrix_singular_between_grid_points_is_not_proved_definite():
    # S(q) = [[1, a], [a, 1]], a(q) = 1.001·exp(−50(q − 0.3183)²) ∈ (0, 1.001]: λ_min = 1 − a < 0 where
    # 50(q − 0.3183)² < ln 1.001, i.e. |q − 0.3183| < 0.00447: between the grid points 0.3 and 0.4 of an
    # 11-point grid, at all of which λ_min > 0 (at 0.3: 1 − 0.984).
    q = sympy.Symbol("q", real=True)
    a = sympy.Float(1.001) * sympy.exp(-50 * (q - sympy.Float(0.3183)) ** 2)
    s = IntervalFunction(sympy.Matrix([[1, a], [a, 1]]), (q,))
    grid = np.linspace(0, 1, 11)
    assert all(np.linalg.eigvalsh(np.array([[1, av], [av, 1]]))[0] > 0 for av in 1.001 * np.exp(-50 * (grid - 0.3183) ** 2))
    r = minimize(least_eigenvalue(s), [0.0], [1.0], budget=5, threshold=0.0)
    assert r.bound <= 1 - 1.001
    assert r.verdict(0.0).status != "proved"


def test_n_dimensional_sampled_supremum_below_the_true_one_is_not_proved():
    # g = 1 + 10·exp(−Σ((x_i − 0.61)/0.02)²) on [0, 1]⁶: sup = 11 at x_i = 0.61, but random samples
    # almost never come near the peak (its volume is ~1e-10), so their maximum stays near 1.
    xs = sympy.symbols("x1:7", real=True)
    g = 1 + 10 * sympy.exp(-sum(((xi - sympy.Float(0.61)) / sympy.Float(0.02)) ** 2 for xi in xs))
    f = IntervalFunction(g, xs)
    pts = np.random.default_rng(0).random((4096, 6))
    assert f.at(pts).hi.max() < 2
    r = maximize(component(f, ()), np.zeros(6), np.ones(6), budget=3, threshold=5.0)
    assert r.bound >= 11
    assert r.verdict(5.0).status != "proved"


def test_affine_in_u_supremum_is_exact_over_the_u_box():
    # w = (x − 0.3) + x·u₁ − u₂, u₁ ∈ [−1, 3] (c 1, r 2), u₂ ∈ [0, 2] (c 1, r 1):
    # sup_u |w| = |x − 0.3 + x − 1| + 2|x| + 1 = |2x − 1.3| + 2x + 1, largest at x = 1: 0.7 + 3 = 3.7.
    def offset(lo, hi):
        return Interval(np.asarray(lo)[:, :1], np.asarray(hi)[:, :1]) - 0.3

    def gain(lo, hi):
        xv = Interval(np.asarray(lo)[:, 0], np.asarray(hi)[:, 0])
        return Interval(np.stack([xv.lo, -np.ones_like(xv.lo)], -1)[:, None, :], np.stack([xv.hi, -np.ones_like(xv.hi)], -1)[:, None, :])

    w = AffineInU(offset, gain, centre=[1.0, 1.0], radius=[2.0, 1.0])
    r = maximize(w.component(0), [0.0], [1.0], budget=5, rtol=1e-9)
    assert r.estimate <= 3.7 <= r.bound and r.gap < 1e-9
    # at x = 0: |−1.3| + 0 + 1 = 2.3, the same as the best vertex of the u box
    at0 = w(np.array([[0.0]]), np.array([[0.0]]))
    vertices = [abs(-0.3 + 0 * u1 - u2) for u1 in (-1, 3) for u2 in (0, 2)]
    assert at0.lo[0, 0] <= max(vertices) == 2.3 <= at0.hi[0, 0]


def test_positive_stable_general_form_needs_lyapunov_not_gershgorin():
    # A(x) = [[1, x], [−x, 1]]: λ = 1 ± i·x, Re λ = 1 for every x; Gershgorin's discs reach 1 − |x| < 0
    # for |x| > 1, while P = I/2 gives P·A + Aᵀ·P = I.
    a = IntervalFunction(sympy.Matrix([[1, x], [-x, 1]]), (x,))
    r = minimize(positive_stable(a), [-3.0], [3.0], budget=10, rtol=1e-3, threshold=0.0)
    assert r.bound <= 1 <= r.estimate + 1e-12
    assert r.verdict(0.0).status == "proved"
    # A(x) = [[x, 1], [−1, x]]: Re λ = x, negative for x < 0: fails at x = −0.1
    b = IntervalFunction(sympy.Matrix([[x, 1], [-1, x]]), (x,))
    r = minimize(positive_stable(b), [-0.1], [1.0], budget=5, threshold=0.0)
    assert r.bound <= -0.1 and r.verdict(0.0).status == "fails" and r.witness[0] < 0
    # n = 1: the sign of a, the bound is its lower end
    assert positive_stable_lower(Interval(np.array([[[0.5]]]), np.array([[[2.0]]])))[0] == 0.5


def test_condition_number_of_a_diagonal_matrix():
    # S = diag(1 + x, 2), x ∈ [0, 3]: cond = max/min = 2 at x = 0 (2/1) and at x = 3 (4/2), 1 at x = 1
    s = IntervalFunction(sympy.Matrix([[1 + x, 0], [0, 2]]), (x,))
    r = maximize(condition(s), [0.0], [3.0], budget=5, rtol=1e-6)
    assert r.estimate <= 2 <= r.bound and r.gap < 1e-5


def test_the_budget_is_respected_and_the_bound_still_encloses():
    # Σ sin(5 x_i) over [0, 3]⁸: sup = 8 (every x_i = π/10); hard to close in 0.5 s
    xs = sympy.symbols("x1:9", real=True)
    f = IntervalFunction(sum(sympy.sin(5 * xi) * sympy.cos(3 * xi) for xi in xs), xs)
    start = time.thread_time()                                 # the budget's clock: this thread's CPU seconds
    r = maximize(component(f, ()), np.zeros(8), 3 * np.ones(8), budget=0.5, rtol=0.0)
    elapsed = time.thread_time() - start
    assert r.reason == "budget" and elapsed < 1.5 and r.seconds < 1.5
    # sin 5x·cos 3x = (sin 8x + sin 2x)/2 ≤ 1 per term, so any valid bound may be near 8, never below the estimate
    assert r.estimate <= r.bound
    assert "not proved (gap" in r.verdict(r.estimate + 0.5 * r.gap).text


@pytest.mark.parametrize("kwargs, match", [
    (dict(lo=[0.0, np.nan], hi=[1.0, 1.0]), "box: bounds must be finite"),
    (dict(lo=[2.0], hi=[1.0]), "box: lower bound must be <= upper bound"),
    (dict(budget=-1.0), "budget must be a finite number > 0"),
    (dict(budget=float("nan")), "budget must be a finite number > 0"),
    (dict(rtol=-0.1), "rtol must be a finite number >= 0"),
    (dict(batch=0), "batch must be an integer >= 1"),
])
def test_bad_input_raises_a_parameter_error_naming_it(kwargs, match):
    f = IntervalFunction(x ** 2, (x,))
    args = dict(lo=[0.0], hi=[1.0])
    args.update(kwargs)
    lo, hi = args.pop("lo"), args.pop("hi")
    with pytest.raises(ParameterError, match=match):
        maximize(component(f, ()), lo, hi, **args)


def test_a_point_box_stops_at_once_with_its_enclosure():
    # X = {(1, 2)}: nothing to split; g = x·y = 2 exactly, so bound and estimate are 2 within rounding
    f = IntervalFunction(x * y, (x, y))
    r = maximize(component(f, ()), [1.0, 2.0], [1.0, 2.0], budget=5, rtol=0.0)
    assert r.reason == "resolution" and r.seconds < 2
    assert r.estimate <= 2 <= r.bound and r.gap < 1e-14


def _loose_along_y(lo, hi):
    """An enclosure of g(x, y) = x·(1 − x) (sup 1/4 at x = 1/2) that is loose along y, on which g does not
    depend: 2·(Y − Y) ∋ 0 is added, as a product of factors that cancel would add it."""
    xl, xh, yl, yh = lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1]
    g = Interval(np.minimum(xl * (1 - xh), xh * (1 - xl)) - 1e-12, np.maximum(xl, xh) * (1 - np.minimum(xl, xh)) + 1e-12)
    spread = 2.0 * (yh - yl)
    return Interval(g.lo - spread, g.hi + spread)


def test_overshoot_splitting_splits_the_axis_where_the_enclosure_is_loose_first():
    # g's sampled sensitivity along y is 0, so the default splits y last and stays above the threshold 0.3
    # within 2000 boxes; split="overshoot" measures the excess 2·0.02 along y and splits it first.
    options = dict(budget=30, threshold=0.3, max_boxes=2000, batch=64, samples=64)
    plain = maximize(_loose_along_y, [0.0, 0.0], [1.0, 1.0], **options)
    smart = maximize(_loose_along_y, [0.0, 0.0], [1.0, 1.0], split="overshoot", **options)
    assert plain.estimate <= 0.25 and smart.estimate <= 0.25 <= smart.bound <= plain.bound
    assert smart.verdict(0.3).status == "proved" and smart.reason == "threshold"
    assert plain.verdict(0.3).status == "not proved"


def test_split_must_be_a_known_rule():
    with pytest.raises(ParameterError, match="split must be"):
        maximize(_loose_along_y, [0.0, 0.0], [1.0, 1.0], split="widest")
