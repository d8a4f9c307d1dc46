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
    refs = df[["reference.q_d", "reference.qd_d", "reference.qdd_d", "reference.qddd_d"]].to_numpy()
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
