"""The vector law (n = N_DOF coordinates) of the Plant and PSMC FMUs.

n = 1: the FMUs built from the vector code give today's scalar numbers to the last bit, checked
against a plain-Python replica of the scalar law written in the scalar C's operation order
(`scalar_loop`, below; floats are IEEE doubles in both, and the FMUs compile with
-ffp-contract=off), driven by the same reference.

n = 2: the same model.c files compiled for N_DOF = 2 with a hand-coded 2-link arm (tests/ndof/)
against the independent numpy oracle of DESIGN.md section 7 (tests/oracle_ndof.py).
"""
import math

import numpy as np
import pytest

import oracle_ndof
from psmc_cosim.cosim import scenarios
from psmc_cosim.cosim.master import simulate

H = 1e-5
M_HAT = 2.23606797749979  # the PSMC's declared start value of m_hat


# ------------------------------------------------------------------ n = 1: the scalar law, replicated
def _plant_accel(t, q, qd, u):
    """Eq. 17 as the scalar Plant computed it: f + b (u + f_contact) + d, f_contact = 0."""
    m = 3.0 + 1.5 * math.sin(abs(qd) * t)
    c = 1.2 + 0.2 * math.sin(abs(qd) * t)
    return -c * qd * abs(qd) / m + 1.0 / m * (u + 0.0) + 0.1 * math.sin(1.0 * t) / m


def _rk4(t, dt, u, q, v):
    a1 = _plant_accel(t, q, v, u)
    v2 = v + 0.5 * dt * a1
    a2 = _plant_accel(t + 0.5 * dt, q + 0.5 * dt * v, v2, u)
    v3 = v + 0.5 * dt * a2
    a3 = _plant_accel(t + 0.5 * dt, q + 0.5 * dt * v2, v3, u)
    v4 = v + dt * a3
    a4 = _plant_accel(t + dt, q + dt * v3, v4, u)
    return q + dt / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4), v + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)


def _psmc(q, qd, p, pd, ref, P=1e4, D=1.0, lam=1.0, c1=1e4, c2=10.0, k=1e5, m_p=1.0):
    """(u, s, f_smc, fhat1, dfhat1_dx2) of the scalar PSMC (surface reference_acceleration)."""
    x1d, x2d, x2dd, x2ddd = ref
    u = P * (p - q) + D * (pd - qd)
    f, df2, b = -(1.0 / M_HAT) * qd * abs(qd), -2.0 * (1.0 / M_HAT) * abs(qd), 1.0 / M_HAT
    fhat1 = f + b * u
    d1, d2, d3, d4 = 0.0 + 0.0 * u - b * P, df2 + 0.0 * u - b * D, b * P, b * D
    e3 = fhat1 - x2dd
    s = c1 * (q - x1d) + c2 * (qd - x2d) + e3
    K = c1 * qd + c2 * fhat1 + d1 * qd + d2 * fhat1 + d3 * pd + d4 * (-u / m_p) - c1 * x2d - c2 * x2dd - x2ddd
    sgn = float((s > 0.0) - (s < 0.0))
    return u, s, -(m_p / d4) * (K + k * sgn + lam * s), fhat1, d2


def scalar_loop(refs):
    """The scalar closed loop on the reference rows ``refs`` (q_d, qd_d, qdd_d, qddd_d per t_k)."""
    q = qd = p = pd = 0.0
    rows = []
    for i, ref in enumerate(refs):
        u, s, f_smc, fhat1, j2 = _psmc(q, qd, p, pd, ref)
        rows.append((q, qd, p, pd, u, s, f_smc, fhat1, j2))
        t = i * H
        q, qd = _rk4(t, H, u, q, qd)
        a = (f_smc - u) / 1.0
        p, pd = p + pd * H + 0.5 * a * H * H, pd + a * H
    return np.array(rows)


@pytest.mark.parametrize("version", (2, 3))
def test_n1_loop_is_the_scalar_law_bit_for_bit(fmu_dir, version):
    df = simulate(scenarios.get("sine").system({}), stop=0.05, step=H, fmi_version=version, fmu_dir=fmu_dir)
    refs = df[["reference.q_d", "reference.qd_d", "reference.qdd_d", "reference.qddd_d"]].to_numpy().tolist()
    expected = scalar_loop(refs)
    columns = ["plant.q", "plant.qd", "controller.p", "controller.pd", "controller.u", "controller.s",
               "controller.f_smc", "controller.fhat1", "controller.dfhat1_dx2"]
    assert np.abs(expected[:, 5]).max() > 0.1  # the switching term acts: the test could fail
    for j, col in enumerate(columns):
        np.testing.assert_array_equal(df[col].to_numpy(), expected[:, j], err_msg=col)


# ------------------------------------------------------------------ n = 2: the arm against the oracle
GAINS = dict(P=1e4, D=1.0, c1=1e4, c2=10.0, k=1e5, m_p=1.0)


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    from ndof import harness

    plant, ctrl = harness.arm_models(tmp_path_factory.mktemp("arm"))
    yield harness, plant, ctrl
    plant.close()
    ctrl.close()


def _c_run(arm, stop, gains):
    harness, plant, ctrl = arm
    return harness.simulate(plant, ctrl, stop, H, oracle_ndof.sine_reference, {"lambda": 1.0, **gains})


@pytest.mark.parametrize("m_p", [(1.0, 1.0), (0.5, 3.0)], ids=["m_p=1", "m_p=(0.5,3)"])
def test_n2_arm_agrees_with_the_numpy_oracle(arm, m_p):
    """max|e1| and sup|s| per joint over 0.05 s within 1e-9 relative of the oracle (which solves
    with Cramer's rule and complex-step Jacobians: only rounding separates the two)."""
    gains = dict(GAINS, m_p=m_p)
    c = _c_run(arm, 0.05, gains)
    o = oracle_ndof.simulate(0.05, H, gains=gains)
    e1_c, s_c = np.abs(c["e1"]).max(0), np.abs(c["s"]).max(0)
    e1_o, s_o = oracle_ndof.summary(o)
    np.testing.assert_allclose(e1_c, e1_o, rtol=1e-9, atol=0)
    np.testing.assert_allclose(s_c, s_o, rtol=1e-9, atol=0)
    assert np.all(s_o > 0.3) and np.all(e1_o > 1e-5)  # a loop that moves and switches
    for key in ("q", "qd", "p", "u"):
        scale = np.abs(o[key]).max(0)
        assert np.all(np.abs(c[key] - o[key]).max(0) <= 1e-9 * scale), key


def test_n2_dfhat1_dx2_is_the_jacobian_J2(arm):
    """The output dfhat1_dx2 is the 2 x 2 matrix J2 = ∂f̂1/∂x2, row-major, coupling the joints."""
    c = _c_run(arm, 0.002, GAINS)
    g = {k: np.full(2, v) for k, v in (oracle_ndof.GAINS | GAINS).items()}
    x = [float(v) for v in np.concatenate([c["q"][-1], c["qd"][-1], c["p"][-1], c["pd"][-1]])]
    J2 = oracle_ndof.jacobians(x, g, oracle_ndof.model_arm())[1]
    np.testing.assert_allclose(c["dfhat1_dx2"][-1].reshape(2, 2), J2, rtol=1e-12, atol=1e-12 * np.abs(J2).max())
    assert abs(J2[0, 1]) > 1e-3 * abs(J2[0, 0])  # off-diagonal: a real matrix, not a diagonal


def test_n2_m_p_is_arbitrary(arm):
    """m_p cancels (DESIGN.md section 3, per joint): per-joint proxy masses change nothing but rounding."""
    a = _c_run(arm, 0.02, dict(GAINS, m_p=(1.0, 1.0)))
    b = _c_run(arm, 0.02, dict(GAINS, m_p=(0.25, 4.0)))
    for key in ("q", "s", "u"):
        assert np.abs(a[key] - b[key]).max() <= 1e-6 * np.abs(a[key]).max(), key


def test_n2_smc_solves_the_model_for_u(tmp_path):
    """SMC, manipulator form (Â = Ĥ, B̂ = I): u = Ĥ·(qdd_d − c∘e2 − k∘sgn s − λ∘s) − f̂, f̂ = −Ĉ q̇."""
    from ndof import harness

    smc = harness.arm_smc(tmp_path)
    values = dict(c=(100.0, 50.0), k=(1.0, 2.0), u_max=(0.0, 0.0), q=(0.1, 0.7), qd=(0.3, -0.2),
                  q_d=(0.1001, 0.6995), qd_d=(0.31, -0.21), qdd_d=(1.5, -0.5), qddd_d=(0.0, 0.0))
    for name, value in values.items():
        smc[name] = value
    smc["lambda"] = (3.0, 4.0)
    smc.initialize()
    smc.update(0.0)
    e1 = np.subtract(values["q"], values["q_d"])
    e2 = np.subtract(values["qd"], values["qd_d"])
    s = e2 + np.multiply(values["c"], e1)
    H11, H12, H22, h = oracle_ndof.arm_terms(values["q"][1], oracle_ndof.model_arm())
    q1d, q2d = values["qd"]
    coriolis = np.array([-h * q2d * q1d - h * (q1d + q2d) * q2d, h * q1d * q1d])
    a = np.array(values["qdd_d"]) - values["c"] * e2 - values["k"] * np.sign(s) - np.array([3.0, 4.0]) * s
    expected = np.array([[H11, H12], [H12, H22]]) @ a + coriolis
    np.testing.assert_allclose(smc["u"], expected, rtol=1e-13)
    np.testing.assert_allclose(smc["s"], s, rtol=1e-13)
    smc["u_max"] = (0.1, 0.0)  # the clip is per coordinate
    smc.update(0.0)
    assert smc["u"][0] == np.clip(expected[0], -0.1, 0.1) and smc["u"][1] == pytest.approx(expected[1], rel=1e-13)
    smc.close()


def test_n2_plant_faults_are_per_coordinate(arm):
    """A wall on joint 2 only (joint 1 is past its q_wall but has no stiffness or damping); noise on
    joint 1's q and joint 2's qd only, coordinate i of step n drawing the pair of sample 2n + i
    (oracle.normal_pair: splitmix64 + Box-Muller, written independently of the C)."""
    import oracle

    _, plant, _ = arm
    faults = dict(q0=(0.2, 0.5), qd0=(0.0, 1.0), q_wall=(0.0, 0.4), wall_stiffness=(0.0, 1e3),
                  wall_damping=(0.0, 10.0), noise_q_std=(1e-3, 0.0), noise_qd_std=(0.0, 2e-3))
    try:
        for name, value in faults.items():
            plant[name] = value
        plant["n_sub"], plant["noise_seed"] = 1, 7
        plant.initialize()
        for n in range(3):
            plant.update(n * H)
            q, qd = plant["q"].copy(), plant["qd"].copy()
            assert plant["f_contact"][0] == 0.0
            assert plant["f_contact"][1] == min(0.0, 1e3 * (0.4 - q[1]) - 10.0 * qd[1]) < -100.0
            z0, _ = oracle.normal_pair(7, 2 * n)
            _, z1 = oracle.normal_pair(7, 2 * n + 1)
            assert plant["q_meas"][0] == q[0] + 1e-3 * z0 and plant["q_meas"][1] == q[1]
            assert plant["qd_meas"][1] == qd[1] + 2e-3 * z1 and plant["qd_meas"][0] == qd[0]
            plant["u"] = (0.0, 0.0)
            plant.step(n * H, H)
    finally:  # the module's arm is shared: back to no faults, at rest
        for name in faults:
            plant[name] = (0.0, 0.0)
