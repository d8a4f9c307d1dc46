"""psmc_cosim.intervals: outward rounding, the elementary functions' premise, expressions, matrices.

Expected values are exact rationals (fractions.Fraction of the doubles) or worked by hand in the
comments; none comes from the code under test.
"""
import math
from fractions import Fraction

import mpmath
import numpy as np
import pytest
import sympy

from psmc_cosim.errors import ParameterError, PsmcError
from psmc_cosim.intervals import (Interval, IntervalFunction, IntervalOps, UnsupportedExpression, arith, box, cos, elementary,
                                  exp, inverse, log, matmul, matvec, sin, sqrt)


def encloses(iv, exact):
    """Whether every exact Fraction lies in [lo, hi] (compared exactly, as Fractions)."""
    lo, hi = np.ravel(iv.lo), np.ravel(iv.hi)
    exact = np.ravel(np.asarray(exact, dtype=object))
    return all(Fraction(float(a)) <= e <= Fraction(float(b)) for a, b, e in zip(lo, hi, exact))


# ---------------------------------------------------------------- outward rounding
def test_sum_and_quotient_hold_the_exact_value_that_round_to_nearest_misses():
    # 0.1 + 0.2 of the doubles is 0.3000000000000000166533453693773481063544750213623046875 exactly;
    # round-to-nearest gives 0.30000000000000004, above it. 1/3 is not a double.
    exact_sum = Fraction(0.1) + Fraction(0.2)
    assert Fraction(0.1 + 0.2) != exact_sum
    assert encloses(Interval(0.1) + Interval(0.2), [exact_sum])
    assert encloses(Interval(1.0) / Interval(3.0), [Fraction(1, 3)])
    assert encloses(Interval(0.1) * Interval(3.0), [Fraction(0.1) * 3])


def test_without_outward_rounding_the_same_check_fails(monkeypatch):
    """The test above is sensitive: with down/up made the identity, the exact values fall outside."""
    monkeypatch.setattr(arith, "down", lambda x: x)
    monkeypatch.setattr(arith, "up", lambda x: x)
    assert not encloses(Interval(0.1) + Interval(0.2), [Fraction(0.1) + Fraction(0.2)])
    assert not encloses(Interval(1.0) / Interval(3.0), [Fraction(1, 3)])


def test_random_operations_enclose_exact_results_of_their_end_points():
    rng = np.random.default_rng(7)
    a = np.sort(rng.normal(size=(2, 300)) * 10.0 ** rng.integers(-3, 4, size=300), axis=0)
    b = np.sort(rng.normal(size=(2, 300)) * 10.0 ** rng.integers(-3, 4, size=300), axis=0)
    x, y = Interval(a[0], a[1]), Interval(b[0], b[1])
    for k in range(300):
        xs = [Fraction(a[0, k]), Fraction(a[1, k]), (Fraction(a[0, k]) + Fraction(a[1, k])) / 2]
        ys = [Fraction(b[0, k]), Fraction(b[1, k])]
        for op, res in ((lambda u, v: u + v, x + y), (lambda u, v: u - v, x - y), (lambda u, v: u * v, x * y)):
            assert all(encloses(res[k], [op(u, v)]) for u in xs for v in ys)
        if not (b[0, k] <= 0 <= b[1, k]):
            assert all(encloses((x / y)[k], [u / v]) for u in xs for v in ys)


def test_division_by_an_interval_holding_zero_is_unbounded_not_silent():
    r = Interval(1.0) / Interval(-1.0, 2.0)
    assert r.lo == -np.inf and r.hi == np.inf
    r = Interval(1.0, 2.0) / Interval(0.0, 2.0)
    assert not r.is_bounded()


def test_powers_abs_sign_min_max():
    x = Interval(-2.0, 1.0)
    assert (x ** 2).lo == 0 and (x ** 2).hi >= 4 and (x ** 2).hi <= 4 + 1e-14
    c = x ** 3
    assert c.lo <= -8 <= c.lo + 1e-14 and 1 <= c.hi <= 1 + 1e-14
    inv = Interval(2.0, 3.0) ** -1
    assert encloses(inv, [Fraction(1, 3)]) and encloses(inv, [Fraction(1, 2)]) and inv.hi - inv.lo < 0.17 + 1e-14
    assert encloses(Interval(0.1) ** 5, [Fraction(0.1) ** 5])
    assert (abs(x).lo, abs(x).hi) == (0, 2)
    s = arith.sign(x)
    assert (s.lo, s.hi) == (-1, 1)
    assert (arith.minimum(x, Interval(0.0, 3.0)).hi, arith.maximum(x, Interval(0.0, 3.0)).lo) == (1, 0)


def test_sqrt_and_log_outside_their_domain_are_flagged():
    assert not sqrt(Interval(-1.0, 4.0)).is_bounded()
    assert not log(Interval(-1.0, 1.0)).is_bounded()
    r = sqrt(Interval(2.0))
    assert r.lo ** 2 < 2 < r.hi ** 2 or (r.lo <= math.sqrt(2) <= r.hi)
    assert log(Interval(0.0, 1.0)).lo == -np.inf


# ---------------------------------------------------------------- elementary functions
HARD = [1e-300, 1e-8, 0.5, 1.0, math.pi / 2, math.pi, 2 * math.pi, 3 * math.pi / 2, 710.0 / 113, 1e4 + 0.3, 355.0,
        -0.9999999, 1.0000001, 700.0, -700.0, 0.69314718]


def ulp_error(fn, mp_fn, xs):
    got = fn(np.asarray(xs))
    with mpmath.workdps(50):
        exact = [mp_fn(mpmath.mpf(float(x))) for x in xs]
    return max(float(abs(mpmath.mpf(float(g)) - e) / np.spacing(abs(float(g))) if g != 0 else 0) for g, e in zip(got, exact))


@pytest.mark.parametrize("name", ["sin", "cos", "exp", "log", "tanh", "arctan"])
def test_premise_numpy_elementary_functions_are_within_4_ulp(name):
    """elementary.py widens by ULPS = 8 on the premise that numpy's functions err by ≤ 4 ulp."""
    rng = np.random.default_rng(1)
    xs = list(rng.uniform(-20, 20, 400)) + [x for x in HARD if not (name == "log" and x <= 0)]
    if name == "log":
        xs = [abs(x) + 1e-3 for x in xs]
    if name == "exp":
        xs = [max(min(x, 700.0), -700.0) for x in xs]
    mp = {"sin": mpmath.sin, "cos": mpmath.cos, "exp": mpmath.exp, "log": mpmath.log, "tanh": mpmath.tanh, "arctan": mpmath.atan}
    assert ulp_error(getattr(np, name), mp[name], xs) <= 4
    assert elementary.ULPS >= 2 * 4


def test_sin_cos_take_their_crests_and_troughs():
    # sin over [1, 2] holds the crest π/2: [sin 1, 1]; cos over [3, 3.5] holds the trough π: [−1, cos 3.5]
    s = sin(Interval(1.0, 2.0))
    assert s.hi == 1 and s.lo <= math.sin(1.0) <= s.lo + 1e-15
    c = cos(Interval(3.0, 3.5))
    assert c.lo == -1 and c.hi >= math.cos(3.5) and c.hi <= math.cos(3.5) + 1e-15
    assert (sin(Interval(0.0, 7.0)).lo, sin(Interval(0.0, 7.0)).hi) == (-1, 1)
    # a monotone stretch: sin over [0.1, 0.2] is [sin 0.1, sin 0.2] (no crest)
    m = sin(Interval(0.1, 0.2))
    assert m.hi < 0.2 and m.lo > 0.09


def test_elementary_enclosures_hold_the_50_digit_values():
    rng = np.random.default_rng(3)
    lo = rng.uniform(-5, 5, 200)
    hi = lo + rng.uniform(0, 0.5, 200)
    pts = [lo, hi, 0.5 * lo + 0.5 * hi]
    for fn, mp in ((sin, mpmath.sin), (cos, mpmath.cos), (exp, mpmath.exp), (elementary.tanh, mpmath.tanh),
                   (elementary.atan, mpmath.atan)):
        r = fn(Interval(lo, hi))
        with mpmath.workdps(50):
            for p in pts:
                for k in range(200):
                    v = mp(mpmath.mpf(float(p[k])))
                    assert mpmath.mpf(float(r.lo[k])) <= v <= mpmath.mpf(float(r.hi[k]))
    pi = elementary.PI
    with mpmath.workdps(50):
        assert mpmath.mpf(float(pi.lo)) < mpmath.pi < mpmath.mpf(float(pi.hi))


# ---------------------------------------------------------------- expressions
x, y = sympy.symbols("x y", real=True)


def test_expression_natural_form_matches_hand_worked_range():
    # x·sin(y) + x² on [0.5, 1.5] × [−1, 2]: sin y reaches 1 at y = π/2, so the sup is 1.5 + 2.25 = 3.75
    f = IntervalFunction(x * sympy.sin(y) + x ** 2, (x, y))
    r = f([0.5, -1.0], [1.5, 2.0])
    assert r.shape == (1,)
    assert r.hi[0] >= 3.75 and r.lo[0] <= 0.5 * math.sin(-1.0) + 0.25


def test_mean_value_form_is_tighter_on_a_small_box_and_still_encloses():
    # x − x² on [0.4, 0.6]: exact range [0.24, 0.25]; natural [0.04, 0.44]; mean value 0.25 ± 0.2·0.1
    f = IntervalFunction(x - x ** 2, (x,))
    nat, enc = f([0.4], [0.6]), f.enclose([0.4], [0.6])
    assert nat.lo[0] < 0.05 and nat.hi[0] > 0.43
    assert 0.229 < enc.lo[0] <= 0.24 and 0.25 <= enc.hi[0] < 0.271


def test_rationals_and_constants_are_exact_enclosures():
    f = IntervalFunction(sympy.Rational(1, 3) * x + sympy.pi, (x,), constants={})
    r = f([1.0], [1.0])
    with mpmath.workdps(40):
        v = mpmath.mpf(1) / 3 + mpmath.pi
        assert mpmath.mpf(float(r.lo[0])) <= v <= mpmath.mpf(float(r.hi[0]))
    g = IntervalFunction(sympy.Symbol("a", real=True) * x, (x,), constants={"a": 0.1})
    assert encloses(g([3.0], [3.0]), [Fraction(0.1) * 3])


def test_matrix_expression_shapes_and_cse_do_not_confuse_a_symbol_named_like_cse():
    x0 = sympy.Symbol("x0", real=True)
    f = IntervalFunction(sympy.Matrix([[sympy.cos(x0) * x, x], [x ** 2, 1]]), (x0, x))
    r = f(np.zeros((5, 2)), np.ones((5, 2)))
    assert r.shape == (5, 2, 2)
    assert np.all(r.hi[:, 1, 1] == 1) and np.all(r.hi[:, 0, 0] >= 1)


def test_unsupported_and_unknown_symbols_raise_psmc_errors():
    with pytest.raises(UnsupportedExpression, match="gamma"):
        IntervalFunction(sympy.gamma(x), (x,))
    with pytest.raises(UnsupportedExpression, match="symbol z"):
        IntervalFunction(sympy.Symbol("z") * x, (x,))
    assert issubclass(UnsupportedExpression, PsmcError)


def test_box_rejects_nan_reversed_and_mismatched_bounds():
    with pytest.raises(ParameterError, match="q range: bounds must be finite"):
        box([0.0, np.nan], [1.0, 1.0], "q range")
    with pytest.raises(ParameterError, match="lower bound must be <= upper bound.*index 1"):
        box([0.0, 2.0], [1.0, 1.0])
    with pytest.raises(ParameterError, match="one shape"):
        box([0.0], [1.0, 1.0])


# ---------------------------------------------------------------- matrices and ops
def test_matmul_matvec_enclose_exact_products():
    a = Interval(np.array([[0.1, 0.2], [0.3, 0.7]]))
    b = np.array([[3.0, 0.1], [0.7, 1.0 / 3]])
    p = matmul(a, b)
    f = Fraction
    exact = [[f(0.1) * f(3.0) + f(0.2) * f(0.7), f(0.1) * f(0.1) + f(0.2) * f(1 / 3)],
             [f(0.3) * 3 + f(0.7) * f(0.7), f(0.3) * f(0.1) + f(0.7) * f(1 / 3)]]
    assert encloses(p, exact)
    v = matvec(a, np.array([0.1, 0.2]))
    assert encloses(v, [Fraction(0.1) ** 2 + Fraction(0.2) ** 2, Fraction(0.3) * Fraction(0.1) + Fraction(0.7) * Fraction(0.2)])


def test_inverse_encloses_members_and_refuses_a_singular_box():
    # [[2, t], [t, 2]]⁻¹ = [[2, −t], [−t, 2]] / (4 − t²) for t ∈ [0, 0.5]
    t = Interval(0.0, 0.5)
    s = Interval(np.array([[2.0, 0.0], [0.0, 2.0]]), np.array([[2.0, 0.5], [0.5, 2.0]]))
    inv = inverse(s)
    for tv in np.linspace(0, 0.5, 11):
        exact = np.array([[2, -tv], [-tv, 2]]) / (4 - tv * tv)
        assert np.all(inv.lo <= exact) and np.all(exact <= inv.hi)
    assert np.all(inv.is_bounded()) and t.width() == 0.5
    singular = inverse(Interval(np.array([[1.0, 0.5], [0.5, 1.0]]), np.array([[1.0, 1.5], [1.5, 1.0]])))
    assert not np.any(singular.is_bounded())


def test_ops_namespace_replays_a_recorded_program_like_the_expression():
    # t0 = sin(q); t1 = t0 * qd; t2 = t1 + 0.5; t3 = t2 - cos(q)
    ops = IntervalOps()
    q, qd = ops.input([0.1, 1.0], [0.2, 1.5]), ops.input([1.0, -1.0], [2.0, 1.0])
    t = ops.binary("-", ops.binary("+", ops.binary("*", ops.call("sin", q), qd), ops.const(0.5)), ops.call("cos", q))
    qs, qds = sympy.symbols("q qd", real=True)
    f = IntervalFunction(sympy.sin(qs) * qds + sympy.Rational(1, 2) - sympy.cos(qs), (qs, qds), cse=False)
    r = f(np.array([[0.1, 1.0], [1.0, -1.0]]), np.array([[0.2, 2.0], [1.5, 1.0]]))
    assert np.allclose(t.lo, r.lo) and np.allclose(t.hi, r.hi)


def test_mean_value_form_of_any_function_with_its_gradient():
    # f = x₁x₂ on [0.9, 1.1] × [1.9, 2.1]: f(c) = 2, ∇f ∈ ([1.9, 2.1], [0.9, 1.1]), X − c = ±0.1, so the form is
    # 2 ± (0.21 + 0.11) = [1.68, 2.32]; the exact range is [0.9·1.9, 1.1·2.1] = [1.71, 2.31].
    from psmc_cosim.intervals import intersect, mean_value

    def fn(lo, hi):
        return Interval(lo[:, 0], hi[:, 0]) * Interval(lo[:, 1], hi[:, 1])

    def grad(lo, hi):
        return Interval(np.stack([lo[:, 1], lo[:, 0]], -1), np.stack([hi[:, 1], hi[:, 0]], -1))

    lo, hi = np.array([[0.9, 1.9]]), np.array([[1.1, 2.1]])
    mv = mean_value(fn, grad, lo, hi)
    assert 1.68 - 1e-12 <= mv.lo[0] <= 1.71 and 2.31 <= mv.hi[0] <= 2.32 + 1e-12
    both = intersect(fn(lo, hi), mv)
    assert both.lo[0] >= mv.lo[0] and both.hi[0] <= mv.hi[0] and both.lo[0] <= 1.71


def test_a_forward_mode_dual_over_intervals_runs_its_own_operators():
    # Interval · Dual must defer to Dual (NotImplemented), giving Dual(3·[1, 2], 3·1)
    from psmc_cosim.robots.tape import Dual

    d = Dual(Interval(1.0, 2.0), 1.0)
    for r in (Interval(3.0) * d, Interval(3.0) + d - Interval(0.0)):
        assert isinstance(r, Dual)
    r = Interval(3.0) * d
    assert r.v.lo <= 3 and r.v.hi >= 6 and r.d.lo <= 3 <= r.d.hi


def test_real_powers_go_through_exp_log_and_integer_only_in_arith():
    from psmc_cosim.intervals import power

    r = power(Interval(2.0, 3.0), 0.5)
    assert r.lo <= math.sqrt(2) and r.hi >= math.sqrt(3) and r.hi - r.lo < 0.32
    with pytest.raises(ParameterError, match="exponent must be an integer"):
        Interval(2.0) ** 0.5


def test_an_uncertain_parameter_as_an_interval_constant_or_as_a_variable():
    # m·x with m ∈ [0.9, 1.1] (a mass ±10 %) and x ∈ [1, 2]: the image is [0.9, 2.2] either way
    m = sympy.Symbol("m", real=True)
    as_constant = IntervalFunction(m * x, (x,), constants={"m": Interval(0.9, 1.1)})([1.0], [2.0])
    as_variable = IntervalFunction(m * x, (x, m))([1.0, 0.9], [2.0, 1.1])
    for r in (as_constant, as_variable):
        assert r.lo[0] <= 0.9 and r.hi[0] >= 2.2 and r.hi[0] - r.lo[0] < 1.3 + 1e-12


def test_boxes_of_the_wrong_width_are_refused_naming_the_variables():
    f = IntervalFunction(x * y, (x, y))
    with pytest.raises(ParameterError, match=r"shape \(K, 2\) for x, y"):
        f([[0.0, 1.0, 2.0]], [[1.0, 2.0, 3.0]])


def test_inverse_mean_value_form_encloses_and_is_tighter_on_a_small_box():
    # S(t) = [[2 + sin t, cos t], [cos t, 2 − sin t]] (det = 4 − sin²t − cos²t = 3), t ∈ [0.3, 0.4]:
    # S⁻¹ = [[2 − sin t, −cos t], [−cos t, 2 + sin t]]/3. Its entries move together, which the plain
    # inverse of the entrywise box ignores.
    from psmc_cosim.intervals import inverse_mean_value

    s = IntervalFunction(sympy.Matrix([[2 + sympy.sin(t_), sympy.cos(t_)], [sympy.cos(t_), 2 - sympy.sin(t_)]]), (t_,))
    lo, hi = np.array([[0.3]]), np.array([[0.4]])
    mv = inverse_mean_value(s, s.gradient(), lo, hi)
    plain = inverse(s.enclose(lo, hi))
    for tv in np.linspace(0.3, 0.4, 11):
        exact = np.array([[2 - math.sin(tv), -math.cos(tv)], [-math.cos(tv), 2 + math.sin(tv)]]) / 3
        assert np.all(mv.lo[0] <= exact) and np.all(exact <= mv.hi[0])
        assert np.all(plain.lo[0] <= exact) and np.all(exact <= plain.hi[0])
    assert np.all(mv.hi - mv.lo <= plain.hi - plain.lo) and np.sum(mv.hi - mv.lo) < 0.5 * np.sum(plain.hi - plain.lo)


t_ = sympy.Symbol("t", real=True)


def test_ops_constants_exact_or_widened_to_hold_their_decimal():
    exact, widened = IntervalOps().const(0.1), IntervalOps(widen_constants=True).const(0.1)
    assert exact.lo == exact.hi == 0.1
    assert encloses(widened, [Fraction(1, 10)]) and not encloses(exact, [Fraction(1, 10)])
