"""Branch and bound over a union of boxes (intervals.bnb with start boxes (m, d)) and the robot proofs over
the slices of a tube (verdicts.robot_enclosures with plants.slices.Slices): sups worked out by hand, the
witness inside a start box, each slice's own u box held by the bound, and the single-box search unchanged."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import sympy

from psmc_cosim import intervals as iv
from psmc_cosim.design import tube_bounds
from psmc_cosim.intervals.arith import Interval
from psmc_cosim.plants.slices import Slices
from psmc_cosim.robots import urdf
from psmc_cosim.verdicts import proved
from psmc_cosim.verdicts import robot_sets
from psmc_cosim.verdicts.robot_uncertainty import Uncertainty

ARM3 = Path(__file__).parent / "robots" / "arm3.urdf"


def _bowl(lo, hi):
    """g(x, y) = 5 − (x − 3)² − (y − 1)², enclosed over K boxes."""
    x, y = Interval(lo[:, 0], hi[:, 0]), Interval(lo[:, 1], hi[:, 1])
    return 5.0 - (x - 3.0) * (x - 3.0) - (y - 1.0) * (y - 1.0)


def _inside(x, lo, hi):
    return np.any(np.all((np.asarray(lo) <= x) & (x <= np.asarray(hi)), axis=1))


def test_the_sup_over_a_union_is_the_largest_of_the_boxes_sups():
    """Boxes [0, 1] × [0, 2] and [2, 2.5] × [0, 3]: g's sup is 5 − 4 = 1 at (1, 1) on the first and
    5 − 0.25 = 4.75 at (2.5, 1) on the second, so 4.75 over the union (not 5, at (3, 1), in their hull)."""
    lo, hi = [[0.0, 0.0], [2.0, 0.0]], [[1.0, 2.0], [2.5, 3.0]]
    b = iv.maximize(_bowl, lo, hi, budget=5.0, rtol=1e-9, atol=1e-12)
    assert 4.75 <= b.bound <= 4.75 + 1e-6 and 4.75 - 1e-6 <= b.estimate <= 4.75
    np.testing.assert_allclose(b.witness, [2.5, 1.0], atol=1e-3)
    # the inf, with the boxes in the other order: −5 at (0, 0) and (0, 2) on the first (9 + 1 off), 0 on the second
    b = iv.minimize(_bowl, lo[::-1], hi[::-1], budget=5.0, rtol=1e-9, atol=1e-12)
    assert -5.0 - 1e-6 <= b.bound <= -5.0 <= b.estimate <= -5.0 + 1e-6
    assert min(np.abs(b.witness - [0.0, 0.0]).max(), np.abs(b.witness - [0.0, 2.0]).max()) <= 1e-3


def test_the_estimate_is_a_point_of_one_start_box():
    """Five disjoint boxes scattered in [−4, 4]²: g = sin(3x)·cos(2y) + x/4 (its sup over the hull lies
    outside them); every witness, of the sup and of the inf, lies in one of the boxes, and g there is
    its estimate; the bound holds g at 4000 points of the union."""
    x, y = sympy.symbols("x y")
    f = iv.IntervalFunction(sympy.sin(3 * x) * sympy.cos(2 * y) + x / 4, (x, y))
    rng = np.random.default_rng(3)
    lo = np.array([[-4.0, -4.0], [-1.5, 2.0], [0.3, -0.2], [2.8, 3.1], [-3.0, 1.0]])
    hi = lo + np.array([[0.4, 0.3], [0.2, 0.5], [0.1, 0.1], [0.3, 0.4], [0.2, 0.1]])
    pts = np.vstack([lo[j] + rng.random((800, 2)) * (hi[j] - lo[j]) for j in range(5)])
    g = np.sin(3 * pts[:, 0]) * np.cos(2 * pts[:, 1]) + pts[:, 0] / 4
    for run, sense in ((iv.maximize, 1), (iv.minimize, -1)):
        b = run(iv.component(f, ()), lo, hi, budget=5.0, rtol=1e-8)
        assert _inside(b.witness, lo, hi)
        at = np.sin(3 * b.witness[0]) * np.cos(2 * b.witness[1]) + b.witness[0] / 4
        assert at == pytest.approx(b.estimate, abs=1e-12)
        assert sense * b.bound >= sense * (g.max() if sense > 0 else g.min()) - 1e-12
        assert abs(b.bound - b.estimate) <= 1e-6


def test_an_axis_every_start_box_pins_is_never_cut():
    """A tag coordinate j (0 or 1, a point in each start box) read by the objective: g = c_j·x with c = (1, 3),
    x in [0, 1] (j = 0) and [0, 0.5] (j = 1): sup 1.5 at x = 0.5, j = 1; no enclosed box spans two tags."""
    seen = []

    def enclose(lo, hi):
        seen.append(np.max(hi[:, 1] - lo[:, 1]))
        c = np.where(np.rint(lo[:, 1]) == 1, 3.0, 1.0)
        return Interval(c * lo[:, 0], c * hi[:, 0])
    b = iv.maximize(enclose, [[0.0, 0.0], [0.0, 1.0]], [[1.0, 0.0], [0.5, 1.0]], budget=3.0, rtol=1e-9, split="sensitivity")
    assert b.bound == pytest.approx(1.5, abs=1e-9) and list(b.witness) == [0.5, 1.0]
    assert max(seen) <= 1e-3 + 1e-12        # the sensitivity probes step 1e-3 along it; the boxes none


# the old single-box search's output on this case (main before the start boxes): the same floats
OLD = {("max", "sensitivity"): (3.0202315783458986, 3.020231402854755, (1.5, 0.9148564339806614), 135),
       ("min", "sensitivity"): (-0.34504131724765236, -0.345041296480819, (0.587402158928403, -1.0), 229),
       ("max", "overshoot"): (3.0202315783458986, 3.020231402854755, (1.5, 0.9148564339806614), 135),
       ("min", "overshoot"): (-0.34504131724765236, -0.345041296480819, (0.587402158928403, -1.0), 229)}


@pytest.mark.parametrize("sense, split", sorted(OLD))
def test_a_single_box_search_is_unchanged(sense, split):
    """The single-box search (lo, hi (d,), and (1, d)) gives the old code's bound, estimate, witness and box count."""
    x, y = sympy.symbols("x y")
    f = iv.IntervalFunction(x * sympy.sin(y) + x**2 - y**2 * x / 3, (x, y))
    objective, run = (iv.abs_component(f, ()), iv.maximize) if sense == "max" else (iv.component(f, ()), iv.minimize)
    for lo, hi in (([0.5, -1], [1.5, 2]), ([[0.5, -1]], [[1.5, 2]])):
        b = run(objective, lo, hi, budget=30, rtol=1e-7, split=split, batch=16, samples=64)
        assert (b.bound, b.estimate, tuple(b.witness), b.boxes) == OLD[sense, split]


def _slices():
    """Two slices of arm3's state: overlapping q, q̇ boxes with u boxes far apart (slice 1's torque on
    joint 2 is 30 N·m above slice 0's)."""
    q = np.array([[[-0.3, 0.0], [-0.2, 0.1], [0.05, 0.12]], [[-0.1, 0.3], [0.0, 0.4], [0.1, 0.2]]])
    qd = np.array([[[-1.0, 0.2], [-0.5, 1.0], [-0.3, 0.0]], [[-0.2, 1.0], [-1.0, 0.3], [0.0, 0.3]]])
    u = np.array([[[-10.0, -6.0], [-5.0, 0.0], [-3.0, -1.0]], [[4.0, 10.0], [25.0, 35.0], [2.0, 7.0]]])
    return Slices(np.array([0.0, 1.0, 2.0]), 2.0, q, qd, u)


@pytest.fixture(scope="module")
def arm3():
    return urdf.load(ARM3), urdf.load(ARM3, overrides={"link3": {"mass": 1.08}})


def test_each_slice_is_bounded_at_its_own_u_box(arm3):
    """W_i over the union of two slices, each at its own u box: the bound holds W_i at dense samples of
    each slice at its u box (independent float code, `tube_bounds.reaching_need`), and it is below W_i of
    slice 0's states at the hull of the two u boxes (so no slice was taken at the hull of U)."""
    plant, estimate = arm3
    c2, D = np.full(3, 25.0), np.array([10.0, 6.0, 20.0])
    s = _slices()
    enc = robot_sets.from_models(plant, estimate, None, None, None, Uncertainty(), slices=s)
    bounds = robot_sets.reaching_bounds(enc, c2, D, budget=12.0, rtol=0.01)
    rng = np.random.default_rng(2)
    dense, at_hull = np.zeros(3), np.zeros(3)
    hull = np.stack([s.u[:, :, 0].min(axis=0), s.u[:, :, 1].max(axis=0)], axis=-1)
    for j in range(2):
        q = s.q[j, :, :1] + rng.random((3, 3000)) * (s.q[j, :, 1:] - s.q[j, :, :1])
        qd = s.qd[j, :, :1] + rng.random((3, 3000)) * (s.qd[j, :, 1:] - s.qd[j, :, :1])
        dense = np.maximum(dense, tube_bounds.reaching_need(estimate, [plant], q, qd, s.u[j], c2, D))
        if j == 0:
            at_hull = tube_bounds.reaching_need(estimate, [plant], q, qd, hull, c2, D)
    upper = np.array([b.bound for b in bounds])
    assert np.all(upper >= dense * (1 - 1e-12)), (upper, dense)
    assert np.all(np.array([b.estimate for b in bounds]) <= upper)
    assert np.any(upper < at_hull), (upper, at_hull)
    for i, b in enumerate(bounds):          # each witness in its slice's box, W_i there at its u box is the estimate
        j = int(b.witness[-1])
        assert b.witness[-1] == j and np.all(s.q[j, :, 0] <= b.witness[:3]) and np.all(b.witness[:3] <= s.q[j, :, 1])
        assert np.all(s.qd[j, :, 0] <= b.witness[3:6]) and np.all(b.witness[3:6] <= s.qd[j, :, 1])
        there = tube_bounds.reaching_need(estimate, [plant], b.witness[:3, None], b.witness[3:6, None], s.u[j], c2, D)[i]
        assert there >= b.estimate * (1 - 1e-9)
        assert b.reason != "tolerance" or b.bound - b.estimate <= 0.01 * b.bound


def test_the_conditions_over_slices(arm3):
    """M, M̂ ≻ 0 and cond(M̂) over the slices of a ±10 % plant set (the scale factors split on every slice);
    the reaching check with k just above the bound's estimate fails or is not proved, and with k twice the
    dense sampled need is proved; the witness's u is in its slice's u box."""
    plant, estimate = arm3
    c2, D = np.full(3, 25.0), np.array([10.0, 6.0, 20.0])
    s = _slices()
    enc = robot_sets.from_models(plant, estimate, None, None, None, Uncertainty(mass=0.1), slices=s)
    assert enc.box.names[-1] == "slice" and enc.box.starts[0].shape == (2, 10)
    sign, _ = proved.sign(enc, proved.Budget(6.0, 2))
    assert sign.status == "proved" and "in slice" in sign.detail
    assert proved.conditioning(enc, proved.Budget(4.0, 1)).status == "proved"
    ok = proved.reaching(enc, proved.Budget(10.0, 1), c2, np.full(3, 1e4), D)
    assert ok.status == "proved", ok.detail
    need = np.array([b.estimate for b in robot_sets.reaching_bounds(enc, c2, D, budget=6.0)])
    i = int(np.argmax(need))
    k = np.full(3, 1e4)
    k[i] = 0.9 * need[i]
    bad = proved.reaching(enc, proved.Budget(6.0, 1), c2, k, D)
    assert bad.status == "fails", bad.detail
    u = np.asarray(bad.point["u"])
    assert any(np.all((s.u[j, :, 0] <= u) & (u <= s.u[j, :, 1])) for j in range(2))


def test_prove_all_over_slices_of_an_imported_spec(tmp_path):
    """`prove_all` with slices: every robot condition is proved over them and says "over 2 slices of the
    tube" (the sampling condition, not a set's, does not), each estimate's point named in its slice; the slices
    are the two halves of the operating range along q1, each at the range's u box."""
    from psmc_cosim.cli import main
    from psmc_cosim.plants.load import load

    out = tmp_path / "arm3.toml"
    assert main(["plant", "import", str(ARM3), "--out", str(out), "--sampled-k", "--no-premise-run"]) == 0
    spec = load(out)
    q, qd, u = (np.asarray(spec.ranges[key], float) for key in ("q", "qd", "u"))
    middle = 0.5 * q[0, 0] + 0.5 * q[0, 1]
    halves = np.stack([q, q])
    halves[0, 0, 1], halves[1, 0, 0] = middle, middle
    s = Slices(np.array([0.0, 1.0, 2.0]), 2.0, halves, np.stack([qd, qd]), np.stack([u, u]))
    g = {key: np.asarray(spec.gains[key], float) for key in ("c2", "k", "D", "P")}
    found = {c.key: c for c in proved.prove_all(spec, **g, step=1e-3, budget=20.0, slices=s)}
    for key in ("sign", "dfhat1_dx4", "conditioning"):
        assert found[key].status == "proved" and found[key].detail.endswith("[over 2 slices of the tube]"), found[key].detail
    assert "in slice" in found["sign"].detail and "over" not in found["sampling"].detail
    assert found["reaching"].detail.endswith("[over 2 slices of the tube]")
