"""The reaching enclosure over the plants' scale factors by expansion (verdicts.robot_scales): the lemma on
random matrices (floats, computed here from the definitions: y(α) = M(α)⁻¹(u + f(α))), its tightness on one
body, and the enclosure of W_i on arm3 against dense samples computed by design.tube_bounds' float code on the
scaled chains; with robot_enclosures.SCALES = "expand" through the spec-level reaching check."""
from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from psmc_cosim.design import tube_bounds
from psmc_cosim.intervals import Interval
from psmc_cosim.robots import urdf
from psmc_cosim.verdicts import proved, robot_enclosures as renc, robot_scales
from psmc_cosim.verdicts import robot_sets
from psmc_cosim.verdicts.robot_uncertainty import Uncertainty

ARM3 = Path(__file__).parent / "robots" / "arm3.urdf"


@pytest.fixture
def expand(monkeypatch):
    monkeypatch.setattr(renc, "SCALES", "expand")


@pytest.fixture(scope="module")
def arm3():
    return urdf.load(ARM3), urdf.load(ARM3, overrides={"link3": {"mass": 1.08}})


def _problem(rng, n, m):
    """Random PSD M_b (rank 2 each), their SPD sum, biases f_b, rows A and a u box."""
    mb = []
    for _ in range(m):
        g = rng.normal(size=(n, 2)) * rng.uniform(0.2, 3.0)
        mb.append(g @ g.T)
    mb = np.array(mb)
    mb[0] += np.eye(n)                        # M_c = Σ M_b positive definite
    fb = rng.normal(size=(m, n)) * 3.0
    a = rng.normal(size=(n, n)) * 5.0
    u_box = np.sort(rng.normal(size=(n, 2)) * 4.0, axis=1)
    return mb, fb, a, u_box


def _terms(mb, fb, a, u, delta, sign=-1.0, share=True):
    """(a·y(α), its affine part a·(y₀ − M_c⁻¹Tδ), the second-order part a·M_c⁻¹ΔM M_c⁻¹Tδ) at α = 1 + δ
    (``sign`` +1 flips the affine part's sign, ``share`` False drops M_b·y₀ from τ_b: the mutations)."""
    mc, fc = mb.sum(axis=0), fb.sum(axis=0)
    y0 = np.linalg.solve(mc, u + fc)
    tau = np.array([(mb[b] @ y0 if share else 0.0) - fb[b] for b in range(len(mb))]).T       # (n, m)
    z1 = np.linalg.solve(mc, tau @ delta)
    exact = np.linalg.solve(np.tensordot(1.0 + delta, mb, 1), u + (1.0 + delta) @ fb)
    dm = np.tensordot(delta, mb, 1)
    return a @ exact, a @ (y0 + sign * z1), a @ np.linalg.solve(mc, dm @ z1)


def _bounds(mb, fb, a, u_box, rho, order):
    """(the remainder of ``order`` 1, or 2 with the second order's bound added) of `robot_scales` for floats: the
    forms' upper ends replaced by the exact values (times 1 + 1e-12)."""
    m = len(mb)
    mc, fc = mb.sum(axis=0), fb.sum(axis=0)
    u_c = u_box.mean(axis=1)
    inv = np.linalg.inv(mc)
    t = np.array([mb[b] @ inv @ (u_c + fc) - fb[b] for b in range(m)])
    aq = np.einsum("ij,jk,ik->i", a, inv, a)[None] * (1 + 1e-12)
    tq = np.einsum("bj,jk,bk->b", t, inv, t)[None] * (1 + 1e-12)
    kappa = rho / (1 - rho)
    radius = np.full(m, rho)
    v_box = u_box - u_c[:, None]
    if order == 1:
        return robot_scales.remainder_bound(aq, tq, Interval(inv[None], inv[None]), v_box, radius, rho, kappa)[0]
    rest = robot_scales.remainder_bound(aq, tq, Interval(inv[None], inv[None]), v_box, radius, rho * rho, kappa * rho)
    f = np.array([a @ inv @ mb[b] @ inv for b in range(m)])
    p = np.array([mb[b] @ inv for b in range(m)])
    half = 0.5 * (u_box[:, 1] - u_box[:, 0])
    pairs = [(x[None], 1e-12 * np.abs(x)[None]) for x in (f, t, p)]
    second = robot_scales.second_bound(*pairs, radius, half)
    return (rest + second)[0]


def test_the_expansion_holds_y_of_every_plant_on_random_matrices():
    """At random α within ±ρ (corners included) and u in its box, a·y(α) lies within the affine part ± the
    first-order remainder, and within affine + second order ± the third-order remainder, the second order
    within its bound; the affine part with its sign flipped, or with τ_b missing M_b·y₀, does not hold."""
    rng = np.random.default_rng(7)
    flipped = missing = 0
    for trial in range(20):
        n, m, rho = 4, 3, (0.1, 0.3)[trial % 2]
        mb, fb, a, u_box = _problem(rng, n, m)
        rest1, rest2 = _bounds(mb, fb, a, u_box, rho, 1), _bounds(mb, fb, a, u_box, rho, 2)
        for _ in range(40):
            delta = rho * np.where(rng.random(m) < 0.5, rng.choice([-1.0, 1.0], m), rng.uniform(-1, 1, m))
            u = u_box[:, 0] + rng.random(n) * (u_box[:, 1] - u_box[:, 0])
            exact, affine_part, _ = _terms(mb, fb, a, u, delta)
            assert np.all(np.abs(exact - affine_part) <= rest1 + 1e-9 * np.abs(exact).max())
            assert np.all(np.abs(exact - affine_part) <= rest2 + 1e-9 * np.abs(exact).max())
            flipped += np.any(np.abs(exact - _terms(mb, fb, a, u, delta, sign=1.0)[1]) > np.minimum(rest1, rest2))
            missing += np.any(np.abs(exact - _terms(mb, fb, a, u, delta, share=False)[1]) > np.minimum(rest1, rest2))
    assert flipped > 400 and missing > 200          # of 800 (630 and 318 here): the mutations fail, often


def test_the_bounds_are_attained_by_one_body():
    """One body, M = α·m, f = α·f₁, u fixed: a·(y − affine) = a·u·δ²/(α·m), the second order a·u·δ²/m and the
    third a·u·δ³/(α·m): at α = 1 − ρ each equals its bound (to rounding), so a bound missing a factor ρ or
    1/(1 − ρ) fails there."""
    m, f1, a, u, rho = 2.5, -3.0, 4.0, 7.0, 0.2
    mb, fb, rows, u_box = np.array([[[m]]]), np.array([[f1]]), np.array([[a]]), np.array([[u, u]])
    exact, affine_part, order2 = _terms(mb, fb, rows, np.array([u]), np.array([-rho]))
    rest1, rest2 = _bounds(mb, fb, rows, u_box, rho, 1), _bounds(mb, fb, rows, u_box, rho, 2)
    np.testing.assert_allclose(np.abs(exact - affine_part), a * u * rho ** 2 / ((1 - rho) * m), rtol=1e-12)
    np.testing.assert_allclose(np.abs(order2), a * u * rho ** 2 / m, rtol=1e-12)
    np.testing.assert_allclose(rest1, np.abs(exact - affine_part), rtol=1e-9)
    # second order + third (opposite signs here, the bounds add): |a·u·ρ²/m| + |a·u·ρ³/((1 − ρ)·m)|
    np.testing.assert_allclose(rest2, np.abs(order2) + np.abs(exact - affine_part - order2), rtol=1e-9)
    assert np.all(rest1 * (1 - rho) < np.abs(exact - affine_part))        # without 1/(1 − ρ): violated


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("payload", [0.0, 0.6])
def test_the_enclosure_of_w_holds_dense_samples_on_arm3(arm3, expand, payload, order, monkeypatch):
    """arm3 with ±10 % (and a 0.6 kg payload on link3), the forms affine or quadratic (``order``, renc.ORDER):
    over a small box, the enclosure of sup_U |w_i| holds W_i of
    the scaled chains at 48 states × (the α box's 8 corners and 4 inside), u over its box exactly
    (design.tube_bounds); at each state the point enclosure holds them, its lower end at most their corners'
    largest (the affine part's worst δ is a corner)."""
    plant, estimate = arm3
    q_box, qd_box = np.array([[0.1, 0.16], [0.2, 0.25], [0.1, 0.14]]), np.array([[-0.6, -0.5], [0.3, 0.4], [0.1, 0.2]])
    u_box = np.array([[-10.0, 10.0], [-5.0, 25.0], [-3.0, 7.0]])
    c2, D = np.full(3, 25.0), np.array([10.0, 6.0, 20.0])
    unc = Uncertainty(mass=0.1, payload=payload)
    monkeypatch.setattr(renc, "ORDER", order)
    enc = robot_sets.from_models(plant, estimate, q_box, qd_box, u_box, unc)
    assert enc.box.names == ("q1", "q2", "q3", "qd1", "qd2", "qd3") and enc.expansion is not None
    assert enc.expansion.forms.__name__.endswith("quadratic" if order == 2 else "affine")
    lo, hi = enc.scales
    assert (hi[2] > 1.2) == (payload > 0)
    w = enc.reaching_terms(c2, D)[3]
    rng = np.random.default_rng(5)
    states = enc.box.lo + rng.random((48, 6)) * (enc.box.hi - enc.box.lo)
    corners = np.array(np.meshgrid(*zip(lo, hi))).reshape(3, -1).T
    alphas = np.vstack([corners, lo + rng.random((4, 3)) * (hi - lo)])
    members = np.array([[tube_bounds.reaching_need(estimate, [tube_bounds.scaled(plant, s)], x[:3, None], x[3:, None],
                                                   u_box, c2, D) for s in alphas] for x in states])     # (48, 12, 3)
    whole = w(enc.box.lo[None], enc.box.hi[None])
    assert np.all(members.max(axis=(0, 1)) <= whole.hi[0])
    at = w(states, states.copy())
    assert np.all(members.max(axis=1) <= at.hi * (1 + 1e-12))
    assert np.all(at.lo <= members[:, :8].max(axis=1) * (1 + 1e-9))
    if not payload:         # close above them (2.7 % here; with the payload α_3 reaches 1.77, ρ = 0.33: 2.1x)
        assert np.all(at.hi <= members.max(axis=1) * 1.05)


def test_expand_bounds_at_most_split_at_equal_budget(arm3, monkeypatch):
    """On arm3's box with ±10 %, 6 CPU seconds each: the expansion's proved W_i are below the split α's (measured
    here at 10 s: 750-830, 720, 80 against 1180, 1360, 210; estimates 356, 220, 31 against 328, 195, 29)."""
    plant, estimate = arm3
    q_box, qd_box = np.array([[-0.3, 0.3], [-0.2, 0.4], [0.05, 0.2]]), np.array([[-1.0, 1.0]] * 3)
    u_box = np.array([[-10.0, 10.0], [-5.0, 25.0], [-3.0, 7.0]])
    c2, D = np.full(3, 25.0), np.array([10.0, 6.0, 20.0])
    out = {}
    for mode in ("split", "expand"):
        monkeypatch.setattr(renc, "SCALES", mode)
        enc = robot_sets.from_models(plant, estimate, q_box, qd_box, u_box, Uncertainty(mass=0.1))
        out[mode] = robot_sets.reaching_bounds(enc, c2, D, 6.0)
    for s, e in zip(out["split"], out["expand"]):
        assert e.estimate <= e.bound <= s.bound and s.estimate <= e.bound


ONE_LINK = """<?xml version="1.0"?>
<robot name="pendulum"><link name="base"/>
  <link name="arm"><inertial><origin xyz="0.4 0 0"/><mass value="{mass}"/>
    <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial></link>
  <joint name="swing" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" velocity="2" effort="50"/></joint>
</robot>
"""


def test_one_link_through_the_reaching_check(tmp_path, expand):
    """One link (M = I_yy + m·l², the model 25 % heavy), ±10 %: w = A·((1/(αM) − 1/M̂)·u + g·l·cos q·(m/M − m̂/M̂))
    is monotone in 1/α, u and cos q, so W is at a corner (worked out here); the expansion's bound is within
    its remainder (≤ ρ²/(1 − ρ) of the u term) of it, and the spec-level check proves k 5 % above, fails 15 % below
    (the estimate is the affine part's worst δ minus the remainder's bound: 7 % below W here)."""
    mass, length, iyy, g = 2.0, 0.4, 0.05, 9.81
    files = []
    for name, m in (("plant", mass), ("model", 1.25 * mass)):
        path = tmp_path / f"{name}.urdf"
        path.write_text(ONE_LINK.format(mass=m, ixx=0.01 * m / mass, iyy=iyy * m / mass, izz=0.05 * m / mass))
        files.append(urdf.load(path))
    q_box, qd_box, u_box = np.array([[-0.5, 0.3]]), np.array([[-1.0, 1.0]]), np.array([[-4.0, 9.0]])
    c2, D = 20.0, 3.0
    big, big_hat = iyy + mass * length ** 2, (iyy + mass * length ** 2) * 1.25
    a = c2 - D / big_hat
    k = g * length * (mass / big - 1.25 * mass / big_hat)
    true = max(abs(a * ((1 / (s * big) - 1 / big_hat) * u + k * c)) for s in (0.9, 1.1) for u in u_box[0] for c in (np.cos(0.5), 1.0))
    enc = robot_sets.from_models(*files, q_box, qd_box, u_box, Uncertainty(mass=0.1))
    (bound,) = robot_sets.reaching_bounds(enc, [c2], [D], budget=4.0, rtol=1e-4)
    slack = abs(a) * 9.0 / big * 0.1 ** 2 / 0.9
    assert bound.estimate <= true * (1 + 1e-9) and true <= bound.bound <= true + 2 * slack
    assert bound.estimate >= true * 0.9            # the affine part's worst δ minus the remainder (7 % below here)
    for gain, status in ((true * 1.05, "proved"), (true * 0.85, "fails")):
        assert proved.reaching(enc, proved.Budget(5.0, 1), [c2], [gain], [D]).status == status


# ---------------------------------------------------------------- the switching set (u over U + M̂(q)·Z)
def _direct_sup(plant, estimate, states, alpha, u_box, c2, D, hk):
    """max |w_i| (m, n) at the states (m, 2n) for the plant scaled by ``alpha`` over the vertices u = v + M̂·z of
    U + M̂Z (v a corner of the u box, z_l = ±hk_l): d = M⁻¹(u − h) − M̂⁻¹(u − ĥ) evaluated directly from the chains'
    float dynamics (design.tube_bounds), w = (c2 − M̂⁻¹(∂ĥ/∂q̇ + D))·d. A linear function of u on the polytope
    U + M̂Z takes its largest magnitude at one of these vertices."""
    n = plant.n
    q, qd = states[:, :n].T, states[:, n:].T
    mh, hh, dh = tube_bounds.model_terms(estimate, q, qd)
    a = np.diag(c2) - np.linalg.solve(mh, dh + np.diag(D))
    m, h = tube_bounds.mass_and_bias(tube_bounds.scaled(plant, alpha), q, qd)
    best = np.zeros((len(states), n))
    for v in itertools.product(*u_box):
        for signs in itertools.product((-1.0, 1.0), repeat=n):
            u = np.asarray(v) + mh @ (hk * np.asarray(signs))                       # (m, n)
            d = np.linalg.solve(m, (u - h)[..., None])[..., 0] - np.linalg.solve(mh, (u - hh)[..., None])[..., 0]
            best = np.maximum(best, np.abs(np.einsum("mij,mj->mi", a, d)))
    return best


def test_over_the_switching_set_the_enclosure_holds_direct_vertices_on_arm3(arm3, expand):
    """arm3 with ±10 %, u over U + M̂(q)·Z (h·k = (3, 6, 2)): the expansion's enclosure of sup |w_i| holds the direct
    vertex values (`_direct_sup`) at 16 states × (the α box's 8 corners, its centre and 4 inside), over the box and at
    each state; at each state its lower end is at most their largest (it is a bound at the worst corner or at the
    centre plant) and its upper end within 5 % of it (1.3 % measured). Without the switching's term the same point
    enclosures fall below the direct values (71-91 % of them at the worst state per joint)."""
    plant, estimate = arm3
    q_box, qd_box = np.array([[0.1, 0.16], [0.2, 0.25], [0.1, 0.14]]), np.array([[-0.6, -0.5], [0.3, 0.4], [0.1, 0.2]])
    u_box = np.array([[-10.0, 10.0], [-5.0, 25.0], [-3.0, 7.0]])
    c2, D, hk = np.full(3, 25.0), np.array([10.0, 6.0, 20.0]), np.array([3.0, 6.0, 2.0])
    enc = robot_sets.from_models(plant, estimate, q_box, qd_box, u_box, Uncertainty(mass=0.1))
    enc.switching = hk
    w = enc.reaching_terms(c2, D)[3]
    rng = np.random.default_rng(5)
    states = enc.box.lo + rng.random((16, 6)) * (enc.box.hi - enc.box.lo)
    lo, hi = enc.scales
    corners = np.array(list(itertools.product(*zip(lo, hi))))
    alphas = np.vstack([corners, 0.5 * (lo + hi), lo + rng.random((4, 3)) * (hi - lo)])
    members = np.stack([_direct_sup(plant, estimate, states, s, u_box, c2, D, hk) for s in alphas], axis=1)   # (16, 13, 3)
    whole = w(enc.box.lo[None], enc.box.hi[None])
    assert np.all(members.max(axis=(0, 1)) <= whole.hi[0])
    at = w(states, states.copy())
    top = members.max(axis=1)
    assert np.all(top <= at.hi * (1 + 1e-12)) and np.all(at.hi <= top * 1.05)
    assert np.all(at.lo <= members[:, :9].max(axis=1) * (1 + 1e-9))
    enc.switching = None
    assert np.all(np.any(w(states, states.copy()).hi < top, axis=0))


TWO_LINK = """<?xml version="1.0"?>
<robot name="double"><link name="base"/>
  <link name="upper"><inertial><origin xyz="0.25 0 0"/><mass value="{m1}"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <link name="lower"><inertial><origin xyz="0.2 0 0"/><mass value="{m2}"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.012"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" velocity="3" effort="60"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="lower"/><origin xyz="0.5 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="3" effort="30"/></joint>
</robot>
"""


def test_expand_and_split_over_the_switching_set_hold_the_same_sampled_sup(tmp_path, monkeypatch):
    """A double pendulum (the model 10 % heavier on the upper link, 8 % on the lower), ±10 %, u over U + M̂(q)·Z with
    h·k = (300, 200) (the step's term about 2/3 of W here): both modes' proved W_i hold the direct vertex values
    (`_direct_sup`) at 300 states × the α box's corners, and agree within a factor 2 (measured at 3 s CPU each: expand
    1.32x and 1.61x split's, 1.28x and 1.47x at 6 s; without the switching set 1.03x and 1.04x: on two strongly coupled
    bodies the expansion's bound on Σ_l|S_il|·h·k_l is the wider part: at q = (0.1, 0.5), q̇ = (0.1, −0.1) 5289 on the
    elbow against 4118 at the worst of the α box's 9 corners and centre)."""
    files = []
    for name, masses in (("plant", (2.0, 1.2)), ("model", (2.2, 1.3))):
        (tmp_path / f"{name}.urdf").write_text(TWO_LINK.format(m1=masses[0], m2=masses[1]), encoding="utf-8")
        files.append(urdf.load(tmp_path / f"{name}.urdf"))
    plant, estimate = files
    q_box, qd_box = np.array([[-0.3, 0.3], [0.2, 0.8]]), np.array([[-0.3, 0.3], [-0.3, 0.3]])
    u_box = np.array([[-2.0, 14.0], [-1.0, 6.0]])
    c2, D, hk = np.full(2, 10.0), np.ones(2), np.array([300.0, 200.0])
    rng = np.random.default_rng(1)
    box_lo, box_hi = np.concatenate([q_box[:, 0], qd_box[:, 0]]), np.concatenate([q_box[:, 1], qd_box[:, 1]])
    states = box_lo + rng.random((300, 4)) * (box_hi - box_lo)
    sampled = np.max([_direct_sup(plant, estimate, states, s, u_box, c2, D, hk).max(axis=0)
                      for s in itertools.product((0.9, 1.1), repeat=2)], axis=0)
    bounds = {}
    for mode in ("split", "expand"):
        monkeypatch.setattr(renc, "SCALES", mode)
        enc = robot_sets.from_models(plant, estimate, q_box, qd_box, u_box, Uncertainty(mass=0.1))
        enc.switching = hk
        bounds[mode] = np.array([b.bound for b in robot_sets.reaching_bounds(enc, c2, D, 3.0, rtol=0.01)])
        assert np.all(sampled <= bounds[mode])
    ratio = bounds["expand"] / bounds["split"]
    assert np.all(ratio <= 2.0) and np.all(ratio >= 0.5)
