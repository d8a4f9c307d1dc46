"""Proofs for URDF specs (verdicts.robot_enclosures, verdicts.affine): the enclosures hold values
computed independently (pinocchio; a hand-worked one-link arm), the proved reaching bound holds a
supremum worked out by hand, and a robot whose sampled supremum is below its true one is never
"proved". Small boxes and budgets of a second or two: each test runs in seconds."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from psmc_cosim.design import tube_bounds
from psmc_cosim.robots import urdf
from psmc_cosim.verdicts import affine, proved
from psmc_cosim.verdicts import robot_sets
from psmc_cosim.verdicts.robot_uncertainty import Uncertainty

ARM3 = Path(__file__).parent / "robots" / "arm3.urdf"
G = 9.81
# one link about y: its centre of mass at (L, 0, 0) in the link frame, I_yy about the centre of mass
MASS, L, IYY = 2.0, 0.4, 0.05
ONE_LINK = f"""<?xml version="1.0"?>
<robot name="pendulum">
  <link name="base"/>
  <link name="arm">
    <inertial><origin xyz="{L} 0 0"/><mass value="{MASS}"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="{IYY}" iyz="0" izz="0.05"/></inertial>
  </link>
  <joint name="swing" type="revolute">
    <parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" velocity="2" effort="50"/>
  </joint>
</robot>
"""


@pytest.fixture(scope="module")
def arm3():
    plant = urdf.load(ARM3)
    estimate = urdf.load(ARM3, overrides={"link3": {"mass": 1.08}})
    return plant, estimate


def _pin_scaled(model, scales):
    pin = pytest.importorskip("pinocchio")
    sys.path.insert(0, str(Path(__file__).parent))
    from test_robots import pinocchio_model

    out = pinocchio_model(model)
    for j, s in enumerate(scales):
        inertia = out.inertias[j + 1]
        out.inertias[j + 1] = pin.Inertia(inertia.mass * s, inertia.lever, inertia.inertia * s)
    return out


def test_enclosures_hold_pinocchio(arm3):
    """M and h of pinocchio (CRBA, RNEA) at random states and random plants of the ±10 % set lie in
    the enclosures of small boxes around them; so do the model's M̂, ĥ and ∂ĥ/∂q̇ (central differences)."""
    pin = pytest.importorskip("pinocchio")
    plant, estimate = arm3
    rng = np.random.default_rng(5)
    q_box, qd_box = np.array([[-0.3, 0.3], [-0.2, 0.4], [0.05, 0.2]]), np.array([[-1.0, 1.0]] * 3)
    enc = robot_sets.from_models(plant, estimate, q_box, qd_box, None, Uncertainty(mass=0.1), split=True)
    for _ in range(6):
        x = np.concatenate([rng.uniform(*q_box.T), rng.uniform(*qd_box.T), rng.uniform(0.9, 1.1, 3)])
        width = np.concatenate([np.full(6, 0.02), np.full(3, 0.01)])
        lo, hi = (x - rng.uniform(0, 1, 9) * width)[None], (x + rng.uniform(0, 1, 9) * width)[None]
        M, f = enc.plant_terms(lo, hi)
        Mh, fh, dfh = enc.model_terms(lo, hi)
        pm, em = _pin_scaled(ARM3, x[6:]), _pin_scaled(ARM3, [1.0, 1.0, 1.2])
        pd, ed = pm.createData(), em.createData()
        q, qd = x[:3], x[3:6]
        M_pin = pin.crba(pm, pd, q)
        assert M.contains(np.triu(M_pin) + np.triu(M_pin, 1).T).all()
        assert f.contains(-pin.rnea(pm, pd, q, qd, np.zeros(3))).all()
        Mh_pin = pin.crba(em, ed, q)
        assert Mh.contains(np.triu(Mh_pin) + np.triu(Mh_pin, 1).T).all()
        assert fh.contains(-pin.rnea(em, ed, q, qd, np.zeros(3))).all()
        eps = 1e-6
        jac = np.stack([(pin.rnea(em, ed, q, qd - e, np.zeros(3)) - pin.rnea(em, ed, q, qd + e, np.zeros(3))) / (2 * eps)
                        for e in np.eye(3) * eps], axis=1)
        assert (dfh.lo[0] - 1e-6 <= jac).all() and (jac <= dfh.hi[0] + 1e-6).all()
        # and tight on a small box: first order exact, so the hull is at most 1.5x the spread of M over
        # the box's corners and inside samples (point enclosures: the values to rounding) plus a little
        pts = lo + rng.random((200, 9)) * (hi - lo)
        pts[:2] = lo[0], hi[0]
        spread = np.ptp(enc.plant_terms(pts, pts)[0].mid(), axis=0)
        assert np.all(M.hi[0] - M.lo[0] <= 1.5 * spread + 1e-3 * np.max(np.abs(M_pin)))


def test_affine_forms_enclose_and_round_outward():
    """x·y − x² + sin(x) over a box: the hull holds every sampled value, and a product of two exact
    doubles whose exact value needs more than 53 bits lies inside the point form's hull but not in
    the float's."""
    lo, hi = np.array([[0.3, -1.2]]), np.array([[0.9, 0.4]])
    x, y = affine.inputs(lo, hi, range(2), affine.symbols(lo, hi))
    with affine.quiet():
        value = (x * y - x * x + affine.sin(x)).hull()
    rng = np.random.default_rng(0)
    pts = lo + rng.random((2000, 2)) * (hi - lo)
    exact = pts[:, 0] * pts[:, 1] - pts[:, 0] ** 2 + np.sin(pts[:, 0])
    assert (value.lo[0] <= exact.min()) and (exact.max() <= value.hi[0])
    a = b = np.array([[1.0 + 2.0 ** -30]])          # a·b = 1 + 2^-29 + 2^-60: not a double
    fa, fb = affine.inputs(a, a, [0], {})[0], affine.inputs(b, b, [0], {})[0]
    prod = (fa * fb).hull()
    from fractions import Fraction
    true = Fraction(a[0, 0]) * Fraction(b[0, 0])
    assert Fraction(float(prod.lo[0])) < true < Fraction(float(prod.hi[0]))
    assert Fraction(float(a[0, 0] * b[0, 0])) != true


def _one_link(tmp_path, mass_hat):
    path = tmp_path / "pendulum.urdf"
    path.write_text(ONE_LINK, encoding="utf-8")
    plant = urdf.load(path)
    return plant, urdf.load(path, overrides={"arm": {"mass": mass_hat}})


def test_one_link_reaching_bound_holds_the_hand_worked_supremum(tmp_path):
    """One link swinging about y with gravity −z: M = I_yy + m·l² and h = −m·g·l·cos q (the centre of
    mass at (l cos q, 0, −l sin q)), the model's mass m̂ (its inertia scaled alike). With A = c2 − D/M̂
    and α ∈ [0.9, 1.1] scaling the plant's mass and inertia,
    w = A·((1/(αM) − 1/M̂)·u + g·l·cos q·(m/M − m̂/M̂)) is affine in u, in cos q and in 1/α, so its
    supremum is at a corner of (u, cos q, 1/α): the proved bound must hold it, the estimate stay below."""
    m_hat = 2.5
    plant, estimate = _one_link(tmp_path, m_hat)
    q_box, qd_box, u_box = np.array([[-0.5, 0.3]]), np.array([[-1.0, 1.0]]), np.array([[-4.0, 9.0]])
    c2, D = 20.0, 3.0
    M, Mh = IYY + MASS * L ** 2, (IYY + MASS * L ** 2) * m_hat / MASS
    A = c2 - D / Mh
    K = G * L * (MASS / M - m_hat / Mh)         # h/M = −g·l·cos q·m/M; the mass ratio m/M does not change with α
    corners = [abs(A * ((1 / (a * M) - 1 / Mh) * u + K * c)) for a in (0.9, 1.1) for u in u_box[0]
               for c in (np.cos(0.5), 1.0)]
    true = max(corners)
    for split in (False, True):      # α affine symbols over the set, or box coordinates (the default)
        enc = robot_sets.from_models(plant, estimate, q_box, qd_box, u_box, Uncertainty(mass=0.1), split=split)
        (bound,) = robot_sets.reaching_bounds(enc, [c2], [D], budget=4.0, rtol=1e-3)
        assert bound.estimate <= true * (1 + 1e-9) and true * (1 - 1e-12) <= bound.bound <= true * 1.01
        # the estimate: exact at a corner α with split, within α's second-order remainder without
        assert bound.estimate >= true * (0.99 if split else 0.9)
    # and the same through the spec-level check: k just above the supremum proves, just below fails
    for k, status in ((true * 1.05, "proved"), (true * 0.95, "fails")):
        check = proved.reaching(enc, proved.Budget(5.0, 1), [c2], [k], [D])
        assert check.status == status, check.detail


def test_a_sampled_supremum_below_the_true_one_is_not_proved(arm3):
    """arm3 (3 joints) with its model 20 % heavy on link3: k set between the best of 8 samples of W (the
    centre and 7 random states) and the best of 2000 (a value W reaches, recomputed at its point by the
    independent float code of design.tube_bounds) must not be proved, whatever the budget; the rigorous
    bound is at least that value."""
    plant, estimate = arm3
    q_box, qd_box = np.array([[-0.3, 0.3], [-0.2, 0.4], [0.05, 0.2]]), np.array([[-1.0, 1.0], [-1.0, 1.0], [-0.3, 0.3]])
    u_box = np.array([[-10.0, 10.0], [-5.0, 25.0], [-3.0, 7.0]])
    c2, D = np.full(3, 25.0), np.array([10.0, 6.0, 20.0])
    enc = robot_sets.from_models(plant, estimate, q_box, qd_box, u_box, Uncertainty())
    w = enc.reaching_terms(c2, D)[3]
    rng = np.random.default_rng(1)
    pts = enc.box.lo + rng.random((2000, 6)) * (enc.box.hi - enc.box.lo)
    pts[0] = 0.5 * enc.box.lo + 0.5 * enc.box.hi
    values = w(pts, pts).lo
    sampled, best = values[:8].max(axis=0), values.max(axis=0)
    i = int(np.argmax(best / sampled))
    assert best[i] > 1.2 * sampled[i], (best, sampled)          # the few samples miss part of the supremum
    x = pts[np.argmax(values[:, i])]
    independent = tube_bounds.reaching_need(estimate, [plant], x[:3, None], x[3:, None], u_box, c2, D)
    assert independent[i] == pytest.approx(best[i], rel=1e-9), (independent, best)
    k = 10.0 * best
    k[i] = 0.5 * (sampled[i] + best[i])
    check = proved.reaching(enc, proved.Budget(2.0, 1), c2, k, D)
    assert check.status != "proved" and check.value >= best[i] / k[i]


def test_body_contributions_sum_to_the_chain_and_scale_it(arm3):
    """Σ_b M_b = M and Σ_b f_b = f at a state (the recordings of one chain agree), and Σ_b α_b·(M_b, f_b)
    is the chain with body b's mass and inertia times α_b (tube_bounds.scaled, another recording)."""
    from psmc_cosim.robots import recordings, tape

    plant, _ = arm3
    q, qd, alpha = [0.2, -0.1, 0.12], [0.5, -0.7, 0.1], np.array([0.9, 1.07, 1.1])
    parts = tape.replay(recordings.body_contributions(plant), recordings.inputs(q=q, qd=qd))
    M = np.array([[sum(alpha[b] * parts[f"out->A{b}[{i * 3 + k}]"] for b in range(3)) for k in range(3)] for i in range(3)])
    f = np.array([sum(alpha[b] * parts[f"out->f{b}[{i}]"] for b in range(3)) for i in range(3)])
    M_ref, h_ref = tube_bounds.mass_and_bias(tube_bounds.scaled(plant, alpha), np.array(q)[:, None], np.array(qd)[:, None])
    np.testing.assert_allclose(M, M_ref[0], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(f, -h_ref[0], rtol=1e-12, atol=1e-12)


def test_the_stated_uncertainty_and_definiteness_for_every_plant(arm3, tmp_path):
    """The import's header line gives the set; a bad one is refused naming the file; M ≻ 0 is proved for
    every plant of a ±10 % set and a 1 kg payload (λ_min(M(α)) ≥ min α·λ_min(M)), M̂ ≻ 0 and cond(M̂) too."""
    from types import SimpleNamespace

    from psmc_cosim.verdicts.robot_uncertainty import UncertaintyLineError, scale_box, stated_uncertainty

    spec = tmp_path / "s.toml"
    spec.write_text("# uncertainty: mass=0.1,payload=1   (comment)\nname = 'x'\n", encoding="utf-8")
    found = stated_uncertainty(SimpleNamespace(path=spec))
    assert found == Uncertainty(0.1, 1.0)
    plant, estimate = arm3
    lo, hi = scale_box(plant, found)
    assert np.allclose(lo, 0.9) and np.allclose(hi[:2], 1.1) and hi[2] == pytest.approx(1.1 + 1.0 / 0.9)
    spec.write_text("# uncertainty: mass=2\n", encoding="utf-8")
    with pytest.raises(UncertaintyLineError, match="s.toml.*mass in \\[0, 1\\)"):
        stated_uncertainty(SimpleNamespace(path=spec))
    q_box, qd_box = np.array([[-0.3, 0.3], [-0.2, 0.4], [0.05, 0.2]]), np.array([[-1.0, 1.0]] * 3)
    enc = robot_sets.from_models(plant, estimate, q_box, qd_box, None, found)
    sign, model = proved.sign(enc, proved.Budget(6.0, 2))
    assert sign.status == "proved" and model.status == "proved", sign.detail
    assert proved.conditioning(enc, proved.Budget(3.0, 1)).status == "proved"


def test_the_enclosure_over_the_set_holds_its_members_and_shrinks_when_alpha_is_split(arm3):
    """arm3 with ±10 % on every body (the default: α coordinates of the box). At a state x, W_i(x, α) of
    plants at the set's corners and inside it (masses and inertias ×0.9 … ×1.1, computed independently by
    design.tube_bounds' float code on the scaled chain) lie inside the enclosure over the whole α box, and
    at each α's point box to rounding. Split into 8^3 α boxes, the largest upper end comes within 2 % of
    the largest member's value: the dependency between the same α_b in M(α)⁻¹ and in the bias terms shrinks
    with α's width (with α symbols over the whole set it never did: [0.47, 0.69] at one state of the double
    pendulum)."""
    plant, estimate = arm3
    q_box, qd_box = np.array([[-0.3, 0.3], [-0.2, 0.4], [0.05, 0.2]]), np.array([[-1.0, 1.0]] * 3)
    u_box = np.array([[-10.0, 10.0], [-5.0, 25.0], [-3.0, 7.0]])
    c2, D = np.full(3, 25.0), np.array([10.0, 6.0, 20.0])
    enc = robot_sets.from_models(plant, estimate, q_box, qd_box, u_box, Uncertainty(mass=0.1))
    assert enc.box.names[6:] == ("s1", "s2", "s3") and np.allclose(enc.box.lo[6:], 0.9) and np.allclose(enc.box.hi[6:], 1.1)
    w = enc.reaching_terms(c2, D)[3]
    rng = np.random.default_rng(3)
    x = np.array([0.21, 0.33, 0.17, -0.8, 0.6, 0.25])
    corners = np.array(np.meshgrid(*[[0.9, 1.1]] * 3)).reshape(3, -1).T
    alphas = np.vstack([corners, rng.uniform(0.9, 1.1, (6, 3))])
    members = np.array([tube_bounds.reaching_need(estimate, [tube_bounds.scaled(plant, a)], x[:3, None], x[3:, None],
                                                  u_box, c2, D) for a in alphas])
    whole = w(np.concatenate([x, enc.box.lo[6:]])[None], np.concatenate([x, enc.box.hi[6:]])[None])
    assert np.all(whole.lo[0] <= members.min(axis=0)) and np.all(members.max(axis=0) <= whole.hi[0])
    points = np.hstack([np.broadcast_to(x, (len(alphas), 6)), alphas])
    at = w(points, points)
    assert np.all(at.lo <= members * (1 + 1e-9)) and np.all(members * (1 - 1e-9) <= at.hi)
    np.testing.assert_allclose(at.lo, members, rtol=1e-9)
    edges = np.linspace(0.9, 1.1, 9)
    grid = np.array(np.meshgrid(*[np.arange(8)] * 3)).reshape(3, -1).T
    lo = np.hstack([np.broadcast_to(x, (len(grid), 6)), edges[grid]])
    hi = np.hstack([np.broadcast_to(x, (len(grid), 6)), edges[grid + 1]])
    split = w(lo, hi).hi.max(axis=0)
    best = members.max(axis=0)
    assert np.all(best <= split) and np.all(split <= 1.02 * best), (split, best)
    assert np.all(whole.hi[0] - best > 5 * (split - best))          # the unsplit enclosure was much looser
    # the lower estimates at the centres of the boxes just enclosed come from the same forms (ε = 0): they
    # must hold the point's value (a fresh point enclosure, the second array a copy so that no cache applies)
    blo = enc.box.lo + rng.random((64, 9)) * 0.9 * (enc.box.hi - enc.box.lo)
    bhi = blo + 0.1 * (enc.box.hi - enc.box.lo)
    w(blo, bhi)
    centres = 0.5 * blo + 0.5 * bhi
    cached, fresh = w(centres, centres), w(centres, centres.copy())
    assert np.all(cached.lo <= fresh.lo) and np.all(fresh.hi <= cached.hi) and np.any(cached.hi > fresh.hi)


def test_the_solve_proves_a_matrix_nonsingular_where_the_row_sums_do_not():
    """M(x) = [[1, 1.5·x1], [0.1·x2, 1]], x ∈ [−1, 1]²: E = I − M has ‖|E|‖∞ = 1.5 ≥ 1, so the plain Neumann
    bound proves nothing, but ρ(|E|) = √0.15 < 1: the weighted norm proves M nonsingular, and the
    enclosure of M⁻¹·b holds the exact solutions (Cramer's rule) at sampled x."""
    lo, hi = np.array([[-1.0, -1.0]]), np.array([[1.0, 1.0]])
    x1, x2 = affine.inputs(lo, hi, range(2), affine.symbols(lo, hi))
    one = affine.constant(1.0, 1, 2)
    with affine.quiet():
        m = affine.stack([one, x1.scale(1.5), x2.scale(0.1), one], (2, 2))
        b = affine.constant(np.array([[1.0], [2.0]]), 1, 2)
        out = affine.solve(m, b).hull()
    assert np.all(np.isfinite(out.lo)) and np.all(np.isfinite(out.hi))
    rng = np.random.default_rng(4)
    for a1, a2 in rng.uniform(-1, 1, (300, 2)):
        det = 1.0 - 0.15 * a1 * a2
        exact = np.array([(1.0 - 1.5 * a1 * 2.0) / det, (2.0 - 0.1 * a2) / det])
        assert np.all(out.lo[0, :, 0] <= exact) and np.all(exact <= out.hi[0, :, 0])
    e_abs = np.array([[[0.0, 1.5], [0.1, 0.0]]])
    v = affine.perron_weights(e_abs)
    assert affine.weighted_norm(e_abs, v)[0] == pytest.approx(np.sqrt(0.15), rel=1e-3)


def test_the_parametric_recording_is_the_chain_at_its_own_parameters_and_linear_in_them(arm3):
    """`recordings.parametric` at the chain's own parameters gives the RNEA's τ and the CRBA's M of the
    chain (float replays of the other recordings), and at the difference of two chains' parameters it gives
    the difference of their τ and M: what `robot_mismatch` rests on."""
    from psmc_cosim.robots import recordings, tape

    plant, estimate = arm3
    rng = np.random.default_rng(11)
    q, qd, qdd = (list(v) for v in rng.normal(size=(3, 3)))
    state = recordings.inputs(q=q, qd=qd, qdd=qdd)

    def at(values):
        inputs = dict(state, **{f"p{b}[{k}]": values[b][k] for b in range(3) for k in range(recordings.PARAMETERS)})
        out = tape.replay(recordings.parametric(plant), inputs)
        return np.array([out[f"tau[{i}]"] for i in range(3)]), np.array([out[f"out->A[{a}]"] for a in range(9)])

    def direct(chain):
        tau = tape.replay(recordings.inverse_dynamics(chain), state)
        dyn = tape.replay(recordings.plant_dynamics(chain), recordings.inputs(q=q, qd=qd))
        return np.array([tau[f"tau[{i}]"] for i in range(3)]), np.array([dyn[f"out->A[{a}]"] for a in range(9)])

    own, model = recordings.parameter_values(plant), recordings.parameter_values(estimate)
    for mine, theirs in zip(at(own), direct(plant)):
        np.testing.assert_allclose(mine, theirs, rtol=1e-13, atol=1e-13)
    diff = [[a - b for a, b in zip(x, y)] for x, y in zip(model, own)]
    for mine, e, p in zip(at(diff), direct(estimate), direct(plant)):
        np.testing.assert_allclose(mine, e - p, rtol=1e-9, atol=1e-12)
    assert np.any(np.abs(at(diff)[0]) > 1e-3)       # the override (link3 × 1.08/m) does change τ


def test_the_one_program_error_holds_w_and_is_narrower_than_the_difference_of_the_chains(arm3):
    """On arm3's box q ∈ [−0.3, 0.3] × [−0.2, 0.4] × [0.05, 0.2], q̇ ∈ [−1, 1]³ with ±10 % on every body:
    W_i of plants at the α corners and inside points at the corners and inside points of 12 sub-boxes (1/8
    of the range per axis), computed by design.tube_bounds' float code, lie in the enclosure whose model
    error is one replay (`robot_mismatch`), and that enclosure's upper ends are below those of the
    difference of the two chains' enclosures (ONE_PROGRAM False) on every box, by at least 20 % of the
    excess over the members' largest value on the widest with the affine forms (order 1; with the quadratic ones,
    the default, both are tighter and the one replay is no wider)."""
    plant, estimate = arm3
    q_box, qd_box = np.array([[-0.3, 0.3], [-0.2, 0.4], [0.05, 0.2]]), np.array([[-1.0, 1.0]] * 3)
    u_box = np.array([[-10.0, 10.0], [-5.0, 25.0], [-3.0, 7.0]])
    c2, D = np.full(3, 25.0), np.array([10.0, 6.0, 20.0])
    rng = np.random.default_rng(4)
    for order in (1, 2):            # the affine forms (the rule's 20 %), and the quadratic ones (the default): held, no wider
        enc = robot_sets.from_models(plant, estimate, q_box, qd_box, u_box, Uncertainty(mass=0.1))
        assert enc.mismatch
        enc.order = order
        span = enc.box.hi - enc.box.lo
        lo = enc.box.lo + rng.random((12, 9)) * 0.875 * span
        hi = lo + 0.125 * span
        new = enc.reaching_terms(c2, D)[3](lo, hi)
        enc.mismatch, enc._last = False, None
        old = enc.reaching_terms(c2, D)[3](lo, hi)
        for b in range(len(lo)):
            corners = np.array(np.meshgrid(*[[0.0, 1.0]] * 9)).reshape(9, -1).T[::37]
            points = lo[b] + np.vstack([corners, rng.random((6, 9))]) * (hi[b] - lo[b])
            members = np.array([tube_bounds.reaching_need(estimate, [tube_bounds.scaled(plant, x[6:])], x[:3, None],
                                                          x[3:6, None], u_box, c2, D) for x in points])
            assert np.all(new.lo[b] <= members.min(axis=0) * (1 + 1e-9)) and np.all(members.max(axis=0) <= new.hi[b] * (1 + 1e-9))
            assert np.all(new.hi[b] <= old.hi[b] * (1 + 1e-12))
        excess_new, excess_old = (new.hi - new.lo).max(), (old.hi - old.lo).max()
        assert excess_new < (0.8 if order == 1 else 1.0 + 1e-12) * excess_old, (order, excess_new, excess_old)


def test_chains_of_different_kinematics_keep_the_difference_of_their_enclosures(arm3, tmp_path):
    """The identities need one kinematics: a model with another gravity is not `same_kinematics`."""
    from psmc_cosim.verdicts import robot_mismatch

    plant, estimate = arm3
    assert robot_mismatch.same_kinematics(plant, estimate)
    tilted = urdf.load(ARM3, gravity=[0.0, 1.0, -9.8])
    assert not robot_mismatch.same_kinematics(plant, tilted)
    enc = robot_sets.from_models(plant, tilted, np.array([[-0.3, 0.3]] * 3), np.array([[-1.0, 1.0]] * 3), None)
    assert not enc.mismatch


def test_sin_and_cos_forms_hold_their_values_with_the_curvature_over_the_box():
    """sin and cos of x ∈ [c − ρ, c + ρ]: every sampled value lies in the hull, and the remainder is the
    curvature's over the box, not ½ρ² (|f''| ≤ 1): for sin about 0 at most ½ρ²·sin ρ (+ rounding), for cos
    about 0 at most ¼ρ² (cos'' = −cos keeps its sign: half the Lagrange interval moves the centre)."""
    rng = np.random.default_rng(2)
    for c, rho in ((0.0, 0.35), (1.2, 0.2), (-2.9, 0.5), (0.7, 1e-9), (3.0, 2.0)):
        lo, hi = np.array([[c - rho]]), np.array([[c + rho]])
        (x,) = affine.inputs(lo, hi, [0], affine.symbols(lo, hi))
        pts = np.concatenate([[c - rho, c + rho], rng.uniform(c - rho, c + rho, 4000)])
        for fn, ref in ((affine.sin, np.sin), (affine.cos, np.cos)):
            with affine.quiet():
                form = fn(x)
            h = form.hull()
            assert h.lo[0] <= ref(pts).min() and ref(pts).max() <= h.hi[0]
            # the form itself (centre + slope·ε), not only its hull
            eps = (pts - c) / rho if rho > 0 else np.zeros_like(pts)
            assert np.all(np.abs(ref(pts) - (form.c[0] + form.a[0, 0] * eps)) <= form.r[0])
    lo, hi = np.array([[-0.35]]), np.array([[0.35]])
    (x,) = affine.inputs(lo, hi, [0], affine.symbols(lo, hi))
    with affine.quiet():
        s, co = affine.sin(x), affine.cos(x)
    assert s.r[0] <= 0.5 * 0.35 ** 2 * np.sin(0.35) * 1.001 + 1e-15 < 0.5 * 0.35 ** 2 / 2.5
    assert co.r[0] <= 0.25 * 0.35 ** 2 * 1.001 + 1e-15
