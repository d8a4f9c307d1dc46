"""plants.slices at the edges of what it accepts: one slice, MAX_SLICES slices, a u box whose lower end is 0
exactly, and a coordinate whose slices have no width (the survivors of `benchmarks/mutate_checks.py` on
plants/slices.py, each case worked by hand).

The reference is q_d = C + A·sin(πt) (period 2 s, phase 0): over the first quarter of the period
q_d ∈ [C, C + A], over the whole period [C − A, C + A]; q̇_d = πA·cos(πt) ∈ [−πA, πA].
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from psmc_cosim.plants.slices import MAX_SLICES, slice_boxes
from psmc_cosim.plants.tube import TubeError

C, A = 0.2, 0.3
SINE = {"shape": "sine", "amplitude": A, "offset": C, "period": 2.0, "phase": 0.0}
MQ, MV = 0.01, 0.05


def _box(u=None):
    w = math.pi * A
    return {"q": np.array([[C - A - MQ, C + A + MQ]]), "qd": np.array([[-w - MV, w + MV]]), "u": u}


def test_one_slice_is_the_whole_box():
    s = slice_boxes(SINE, 1, _box(), 1)
    np.testing.assert_allclose(s.q[0], _box()["q"], atol=1e-12)
    np.testing.assert_allclose(s.qd[0], _box()["qd"], atol=1e-12)
    np.testing.assert_allclose(s.edges, [0.0, 2.0])


def test_the_largest_count_is_taken_and_one_more_is_refused():
    s = slice_boxes(SINE, 1, _box(), MAX_SLICES)
    assert len(s.q) == MAX_SLICES
    # every slice's q box is the hull of C + A sin(πt) over [2j/m, 2(j+1)/m] widened by MQ: its width at most
    # the travel πA·(2/m) plus 2·MQ
    assert np.all(s.q[:, 0, 1] - s.q[:, 0, 0] <= math.pi * A * 2.0 / MAX_SLICES + 2 * MQ + 1e-12)
    with pytest.raises(TubeError, match=r"slices must be a whole number in \[1, 4096\]"):
        slice_boxes(SINE, 1, _box(), MAX_SLICES + 1)
    with pytest.raises(TubeError, match="slices must be a whole number"):
        slice_boxes(SINE, 1, _box(), 0)


def test_slice_zero_holds_u_zero_when_the_box_starts_at_zero_exactly():
    # u_ref = 2 + q_d: over the period [2 + C − A, 2 + C + A], over slice 0 of 4 [2 + C, 2 + C + A]. The box
    # u = [0, 5] has the lower margin 2 + C − A; slice 0's widened box starts at (2 + C) − (2 + C − A) = A > 0,
    # and since the box holds u = 0 (its lower end is 0 itself) slice 0 is widened down to 0.
    s = slice_boxes(SINE, 1, _box(np.array([[0.0, 5.0]])), 4, lambda q, qd, qdd: 2.0 + q)
    assert s.u[0, 0, 0] == 0.0
    assert s.u[1, 0, 0] == pytest.approx(A, abs=1e-12)      # slice 1 (q_d in [C, C + A] too) is not


def test_a_coordinate_of_zero_width_has_slices_of_zero_width():
    # q_d = C exactly (amplitude 0) in a box [C, C]: every slice is the point C, a box of zero width, not an error
    flat = dict(SINE, amplitude=0.0)
    box = {"q": np.array([[C, C]]), "qd": np.array([[0.0, 0.0]]), "u": None}
    s = slice_boxes(flat, 1, box, 4)
    np.testing.assert_array_equal(s.q[:, 0], [[C, C]] * 4)
    np.testing.assert_array_equal(s.qd[:, 0], [[0.0, 0.0]] * 4)


def test_slice_zero_holds_u_zero_when_the_box_ends_at_zero_exactly():
    # the mirror: u_ref = −2 − q_d over slice 0 is [−2 − C − A, −2 − C], the box [−5, 0]: slice 0 reaches up to 0
    s = slice_boxes(SINE, 1, _box(np.array([[-5.0, 0.0]])), 4, lambda q, qd, qdd: -2.0 - q)
    assert s.u[0, 0, 1] == 0.0
    assert s.u[1, 0, 1] == pytest.approx(-A, abs=1e-12)


def test_a_sample_on_its_slices_edges_is_inside_and_one_ulp_beyond_is_not():
    from psmc_cosim.verdicts.slice_premises import slice_exit

    s = slice_boxes(SINE, 1, _box(), 4)
    times = np.array([0.1, 0.2, 0.3])                 # all in slice 0 (t in [0, 0.5])
    lo, hi = s.qd[0, 0]
    assert slice_exit(s, "qd", times, np.array([[lo, hi, 0.5 * (lo + hi)]]), 0) is None
    out = slice_exit(s, "qd", times, np.array([[lo, np.nextafter(hi, np.inf), hi]]), 0)
    assert (out.t, out.slice, out.value) == (0.2, 0, np.nextafter(hi, np.inf))
    out = slice_exit(s, "qd", times, np.array([[np.nextafter(lo, -np.inf), lo, hi]]), 0)
    assert out.t == 0.1


def test_a_box_across_slice_indices_gets_the_hull_of_their_u_boxes():
    from types import SimpleNamespace

    from psmc_cosim.verdicts.robot_box import sliced

    # three slices of one coordinate with u boxes [0, 1], [5, 6], [−2, −1]: a box whose slice coordinate spans
    # [0, 2] reads the hull [−2, 6]; [1, 1] reads [5, 6] alone
    q = np.array([[[0.0, 1.0]], [[1.0, 2.0]], [[2.0, 3.0]]])
    u = np.array([[[0.0, 1.0]], [[5.0, 6.0]], [[-2.0, -1.0]]])
    box = sliced(1, ("q1", "qd1"), SimpleNamespace(q=q, qd=q, u=u))
    lo, hi = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]), np.array([[3.0, 3.0, 2.0], [2.0, 2.0, 1.0]])
    a, b, rows = box.rows(lo, hi)
    np.testing.assert_array_equal(rows, [[[-2.0, 6.0]], [[5.0, 6.0]]])
    np.testing.assert_array_equal(a, lo[:, :2]) and np.testing.assert_array_equal(b, hi[:, :2])


@pytest.mark.parametrize("bad", ["q", "qd", "none", "u"])
def test_slices_of_the_wrong_shape_are_refused_naming_the_shapes(bad):
    from types import SimpleNamespace

    from psmc_cosim.errors import PsmcError
    from psmc_cosim.verdicts.robot_box import sliced

    good = np.zeros((3, 2, 2))
    arrays = {"q": good, "qd": good, "u": None}
    if bad == "none":
        arrays = {"q": np.zeros((0, 2, 2)), "qd": np.zeros((0, 2, 2)), "u": None}
    elif bad == "u":
        arrays["u"] = np.zeros((3, 1, 2))
    else:
        arrays[bad] = np.zeros((3, 1, 2))
    with pytest.raises(PsmcError, match=r"slices: (q and qd must be arrays|u must be an array)"):
        sliced(2, ("q1", "q2", "qd1", "qd2"), SimpleNamespace(**arrays))


def test_one_slice_makes_a_sliced_box_equal_to_it():
    from types import SimpleNamespace

    from psmc_cosim.verdicts.robot_box import sliced

    q, u = np.array([[[0.0, 1.0]]]), np.array([[[2.0, 3.0]]])
    box = sliced(1, ("q1", "qd1"), SimpleNamespace(q=q, qd=q, u=u))
    assert box.count == 1
    np.testing.assert_array_equal(box.lo, [0.0, 0.0, 0.0]) and np.testing.assert_array_equal(box.hi, [1.0, 1.0, 0.0])
    np.testing.assert_array_equal(box.u, [[2.0, 3.0]])
