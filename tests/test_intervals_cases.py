"""psmc_cosim.intervals: each outward rounding, each comparison of arith, definite and bnb, at the case
that tells it apart (the survivors of `benchmarks/mutate_checks.py`, docs/measured/mutations.md).

The rounding cases are pairs whose round-to-nearest result lies on the wrong side of the exact value
(checked here with fractions.Fraction, exactly): 0.1 + 0.2 and 0.1·3 round up (so a lower end needs its
`down`), 0.1 + 0.7, 0.7·3, 1/3 and √3 round down (an upper end needs its `up`); 1/10 and √2 round up.
Other expected numbers are worked by hand in the comments.
"""
import itertools
import math
from fractions import Fraction

import numpy as np
import pytest

from psmc_cosim.errors import ParameterError
from psmc_cosim.intervals import Bound, Interval, arith, box, maximize, sqrt
from psmc_cosim.intervals.arith import lift, reciprocal, total
from psmc_cosim.intervals.definite import condition_upper, least_eigenvalue_lower, positive_stable_lower


def holds(iv, exact):
    """lo <= exact <= hi, compared as exact rationals."""
    return Fraction(float(np.ravel(iv.lo)[0])) <= exact <= Fraction(float(np.ravel(iv.hi)[0]))


def test_the_round_to_nearest_side_of_each_case():
    # the premise of every rounding test below: the double result is off the exact value on the stated side
    f = Fraction
    assert f(0.1 + 0.2) > f(0.1) + f(0.2) and f(0.1 + 0.7) < f(0.1) + f(0.7)
    assert f(0.1 * 3) > f(0.1) * 3 and f(0.7 * 3) < f(0.7) * 3
    assert f(1 / 3) < f(1, 3) and f(1 / 10) > f(1, 10)
    assert f(math.sqrt(2)) ** 2 > 2 and f(math.sqrt(3)) ** 2 < 3
    assert float(2 ** 53 + 1) < 2 ** 53 + 1 and float(2 ** 53 + 3) > 2 ** 53 + 3


@pytest.mark.parametrize("a, b", [(0.1, 0.2), (0.1, 0.7)])
def test_sums_and_differences_keep_the_exact_value(a, b):
    f = Fraction
    assert holds(Interval(a) + Interval(b), f(a) + f(b))
    assert holds(Interval(a) - Interval(-b), f(a) + f(b))
    assert holds(total(Interval(np.array([a, b]))), f(a) + f(b))


@pytest.mark.parametrize("a", [0.1, 0.7])
def test_a_product_by_a_number_keeps_the_exact_value_on_both_signs(a):
    assert holds(Interval(a) * 3.0, Fraction(a) * 3)
    assert holds(Interval(a) * -3.0, -Fraction(a) * 3)
    assert holds(Interval(a) * Interval(3.0, 3.0 + 2 ** -50), Fraction(a) * 3)     # the general product


def test_a_product_by_a_number_orders_its_ends():
    # [1, 2]·3 = [3, 6] and [1, 2]·(−2) = [−4, −2] (exact doubles: no widening needed beyond one ulp)
    r = Interval(1.0, 2.0) * 3.0
    assert r.lo <= 3 <= r.lo + 1e-15 and 6 <= r.hi <= 6 + 1e-14
    r = Interval(1.0, 2.0) * -2.0
    assert r.lo <= -4 <= r.lo + 1e-14 and -2 <= r.hi <= -2 + 1e-15
    assert (Interval(1.0, 2.0) * 0.0).hi == 0.0


def test_reciprocal_keeps_the_exact_value_and_flags_a_zero_end():
    assert holds(reciprocal(Interval(3.0)), Fraction(1, 3)) and holds(reciprocal(Interval(10.0)), Fraction(1, 10))
    for lo, hi in ((0.0, 2.0), (-2.0, 0.0), (-1.0, 1.0)):        # 0 in the interval, at an end included
        r = reciprocal(Interval(lo, hi))
        assert r.lo == -np.inf and r.hi == np.inf


def test_sqrt_keeps_the_exact_root_and_takes_zero():
    for x in (2.0, 3.0):
        r = sqrt(Interval(x))
        assert Fraction(float(r.lo)) ** 2 <= x <= Fraction(float(r.hi)) ** 2
    r = sqrt(Interval(0.0, 4.0))                                  # 0 is in the domain: [0, 2], bounded
    assert r.lo == 0.0 and 2.0 <= r.hi <= 2.0 + 1e-15


def test_integers_beyond_2_53_are_widened_and_smaller_ones_kept_exact():
    for k in (2 ** 53 + 1, 2 ** 53 + 3, -(2 ** 53 + 1)):
        assert holds(lift(k), Fraction(k))
    for k in (3, 2 ** 53, -(2 ** 53)):                            # exact doubles stay points
        p = lift(k)
        assert p.lo == p.hi == k


def test_magnitudes_and_containment_of_intervals_away_from_zero():
    # |[2, 3]| = [2, 3], |[−3, −2]| = [2, 3], [2, 3]² ⊂ [4 − ulp, 9 + ulp]
    for x in (Interval(2.0, 3.0), Interval(-3.0, -2.0)):
        assert (abs(x).lo, abs(x).hi) == (2.0, 3.0)
        sq = x ** 2
        assert 4 - 1e-14 <= sq.lo <= 4 and 9 <= sq.hi <= 9 + 1e-14
    assert abs(Interval(0.0, 3.0)).lo == 0.0 and abs(Interval(-3.0, 0.0)).lo == 0.0
    assert Interval(1.0, 2.0).contains(np.array([0.5, 1.0, 1.5, 2.0, 2.5])).tolist() == [False, True, True, True, False]


def test_a_point_box_is_a_box():
    lo, hi = box([1.0, -2.0], [1.0, 3.0])
    assert lo.tolist() == [1.0, -2.0] and hi.tolist() == [1.0, 3.0]


# ---------------------------------------------------------------- definite
def test_gershgorin_bound_is_rounded_down():
    # [[1, b], [b, 1]] with b = 2⁻⁵⁴ − 2⁻⁶⁰: λ_min = 1 − b exactly, and 1 − b rounds to nearest up to 1.0
    b = 2.0 ** -54 - 2.0 ** -60
    assert 1.0 - b == 1.0
    low = least_eigenvalue_lower(Interval(np.array([[1.0, b], [b, 1.0]])))
    assert Fraction(float(low)) <= 1 - Fraction(b)


def test_least_eigenvalue_of_an_indefinite_matrix_is_near_the_true_one():
    # [[0, 1], [1, 3]]: λ = (3 ± √13)/2, λ_min = −0.30278; Gershgorin's discs only give −1 (the congruence
    # test on S − μI proves μ just below λ_min)
    true = (3 - math.sqrt(13)) / 2
    low = float(least_eigenvalue_lower(Interval(np.array([[0.0, 1.0], [1.0, 3.0]]))))
    assert true - 1e-9 <= low <= true
    # an interval matrix: [[0, t], [t, 3]], t ∈ [0.9, 1.1]: λ_min = (3 − √(9 + 4t²))/2 is least at t = 1.1
    s = Interval(np.array([[0.0, 0.9], [0.9, 3.0]]), np.array([[0.0, 1.1], [1.1, 3.0]]))
    low = float(least_eigenvalue_lower(s))
    assert -0.6 < low <= (3 - math.sqrt(9 + 4 * 1.1 ** 2)) / 2


def test_least_eigenvalue_of_a_coupled_interval_matrix_reaches_weyl_first_candidate():
    # mid = [[0.8, −0.47], [−0.47, 0.86]], radii [[0.0035, 0.0031], [0.0031, 0.0019]]: Weyl gives λ_min ≥
    # λ_min(mid) − ρ with ρ = 0.0066 (the largest row sum of radii). The congruence scaled by the gaps proves
    # the first candidate μ = λ_min(mid) − 1.05·ρ; unscaled (X = Vᵀ) it proves only λ_min(mid) − 2.5·ρ here.
    # Every vertex (a member) has λ_min above the bound.
    m, r = np.array([[0.8, -0.47], [-0.47, 0.86]]), np.array([[0.0035, 0.0031], [0.0031, 0.0019]])
    low = float(least_eigenvalue_lower(Interval(m - r, m + r)))
    first = np.linalg.eigvalsh(m)[0] - 1.05 * 0.0066
    vertices = min(np.linalg.eigvalsh(m + np.array([[a, b], [b, c]]) * r)[0] for a, b, c in itertools.product((-1, 1), repeat=3))
    assert first - 1e-9 <= low <= vertices


def test_condition_bound_of_a_diagonal_matrix():
    # diag(3, 1): cond = 3; diag(−1, 2) is not positive definite: no bound (∞)
    c = float(condition_upper(Interval(np.diag([3.0, 1.0]))))
    assert 3.0 <= c <= 3.0 + 1e-9
    assert condition_upper(Interval(np.diag([-1.0, 2.0]))) == np.inf


def test_positive_stable_bound_of_a_rotation_family():
    # A = [[1, x], [−x, 1]], x ∈ [2, 3]: Re λ = 1 for every member; Gershgorin's row discs give 1 − 3 = −2
    a = Interval(np.array([[1.0, 2.0], [-3.0, 1.0]]), np.array([[1.0, 3.0], [-2.0, 1.0]]))
    low = float(positive_stable_lower(a))
    assert 0.0 < low <= 1.0


def test_positive_stable_bound_uses_lyapunov_only_when_it_proves_something():
    # A ∈ [[0.4, −1.3], [−2, 1]] + [[0, 0..3.2], [0, 0]] + diag(0..1.2, 0..0.8) (centre [[1, 0.3], [−2, 1.4]],
    # eigenvalues 1.2 ± 0.75i: the centre's Lyapunov P is ≻ 0). Its vertex [[0.4, −1.3], [−2, 1]] has
    # trace 1.4 and det −2.2: λ = 0.7 ± √2.69, so min Re λ ≤ 0.7 − √2.69 = −0.940. The box is not positively
    # stable and P·A + Aᵀ·P is not ⪰ 0 on it; β/(2·λ_max(P)) with β < 0 is no bound (it is −0.85 here).
    c, r = np.array([[1.0, 0.3], [-2.0, 1.4]]), np.array([[0.6, 1.6], [0.0, 0.4]])
    low = float(positive_stable_lower(Interval(c - r, c + r)))
    assert low <= 0.7 - math.sqrt(2.69)


# ---------------------------------------------------------------- bnb
def constant(value, spread=0.0):
    """An enclosure returning [value − spread, value] on every box (points included)."""
    def enclose(lo, hi):
        k = len(np.atleast_2d(lo))
        return Interval(np.full(k, value - spread), np.full(k, value))
    return enclose


def test_bound_holds_and_fails_at_the_threshold_itself():
    # sup g <= 1 proves "< 1.0000001" but not "< 1"; a witness value 0.5 fails "< 0.5"
    sup = Bound("sup", 1.0, 0.5, np.zeros(1), 1, 0.0, "tolerance", ("x",))
    assert sup.holds(1.0 + 1e-7) and not sup.holds(1.0)
    assert sup.fails(0.5) and not sup.fails(0.5 + 1e-12)
    assert sup.verdict(1.0).status == "not proved" and sup.verdict(0.5).status == "fails"
    inf = Bound("inf", -1.0, 0.5, np.zeros(1), 1, 0.0, "tolerance", ("x",))
    assert inf.holds(-1.0 - 1e-7) and not inf.holds(-1.0)
    assert inf.fails(0.5) and not inf.fails(0.5 - 1e-12)
    assert inf.verdict(-1.0).status == "not proved" and inf.verdict(0.5).status == "fails"


def test_an_exact_constant_stops_on_tolerance_and_on_a_threshold_it_reaches():
    r = maximize(constant(1.0), [0.0], [1.0], budget=2, rtol=0.0, atol=0.0)
    assert r.reason == "tolerance" and r.bound == r.estimate == 1.0
    r = maximize(constant(1.0), [0.0], [1.0], budget=2, threshold=1.0)
    assert r.reason == "threshold" and r.verdict(1.0).status == "fails"


def test_an_upper_end_at_the_threshold_is_not_decided():
    # every box's enclosure is [0, 1]: sup g ≤ 1 is all one knows, so "< 1" is neither proved nor refuted
    r = maximize(constant(1.0, spread=1.0), [0.0], [1.0], budget=0.3, threshold=1.0, max_boxes=64)
    assert r.reason != "threshold" and r.verdict(1.0).status == "not proved"


def test_an_unbounded_root_enclosure_is_refined():
    # g = 1/(x² − x + 1) on [−1, 1]: the natural enclosure of x² − x + 1 on the root box is [0, 3] (holds 0), so
    # the root's bound is ∞; on halves it is finite. sup g = 1/0.75 = 4/3 at x = 1/2.
    def enclose(lo, hi):
        x = Interval(np.asarray(lo)[:, 0], np.asarray(hi)[:, 0])
        return Interval(1.0) / (x ** 2 - x + 1.0)
    r = maximize(enclose, [-1.0], [1.0], budget=5, rtol=1e-6)
    assert np.isfinite(r.bound) and r.estimate <= 4 / 3 <= r.bound and r.gap < 1e-5


def test_an_axis_collapsed_to_a_point_is_not_split():
    # g = x·(y − x) on x ∈ [0, 1], y = 2 (a point axis, as the verdicts collapse unused ones): 2x − x² has its
    # sup 1 at x = 1; the root's natural enclosure [0, 1]·[1, 2] = [0, 2] is loose, so x must be split
    def enclose(lo, hi):
        lo, hi = np.asarray(lo), np.asarray(hi)
        x, y = Interval(lo[:, 0], hi[:, 0]), Interval(lo[:, 1], hi[:, 1])
        return x * (y - x)
    r = maximize(enclose, [0.0, 2.0], [1.0, 2.0], budget=3, rtol=1e-6)
    assert r.reason == "tolerance" and r.boxes > 1 and r.estimate <= 1 <= r.bound and r.gap < 1e-5


@pytest.mark.parametrize("kwargs, match", [
    (dict(lo=[], hi=[]), "at least one coordinate"),
    (dict(lo=[[[0.0]]], hi=[[[1.0]]]), r"arrays \(d,\) or \(m, d\)"),      # (m, d) is several start boxes
    (dict(batch=True), "batch must be an integer >= 1"),
    (dict(samples=2.5), "samples must be an integer >= 1"),
])
def test_bad_boxes_and_counts_are_refused(kwargs, match):
    args = dict(lo=[0.0], hi=[1.0]) | kwargs
    lo, hi = args.pop("lo"), args.pop("hi")
    with pytest.raises(ParameterError, match=match):
        maximize(constant(1.0), lo, hi, **args)


def test_a_batch_and_samples_of_one_are_accepted():
    r = maximize(constant(1.0), [0.0], [1.0], budget=1, batch=1, samples=1)
    assert r.bound == 1.0


def test_arith_down_and_up_are_one_double_apart():
    assert arith.down(1.0) == 1.0 - 2 ** -53 and arith.up(1.0) == 1.0 + 2 ** -52


def test_the_first_lower_estimate_climbs_to_an_interior_maximum():
    # g = −(x − 0.3)² − (y − 0.7)² on [0, 1]²: sup 0 at (0.3, 0.7), a point no sample hits. With one random
    # sample and one round of boxes, only the local maximization from the best points gets within 1e-8 of it.
    def enclose(lo, hi):
        lo, hi = np.asarray(lo), np.asarray(hi)
        x, y = Interval(lo[:, 0], hi[:, 0]), Interval(lo[:, 1], hi[:, 1])
        return -((x - 0.3) ** 2 + (y - 0.7) ** 2)
    r = maximize(enclose, [0.0, 0.0], [1.0, 1.0], budget=5, samples=1, max_boxes=1)
    assert r.reason == "box limit" and -1e-8 <= r.estimate <= 0.0 <= r.bound
    assert abs(r.witness[0] - 0.3) < 1e-3 and abs(r.witness[1] - 0.7) < 1e-3
