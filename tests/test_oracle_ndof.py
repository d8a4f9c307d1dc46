"""Self-tests of the n-DOF numpy oracle (tests/oracle_ndof.py) against what DESIGN.md section 7
states and against facts derived by hand, so that the oracle can be trusted as a reference."""
import numpy as np
import pytest

import oracle_ndof as o

H = 1e-5


def _gains():
    return {k: np.full(2, v) for k, v in o.GAINS.items()}


def test_complex_step_jacobians_agree_with_central_differences_and_the_closed_forms():
    """J1..J4 by complex step against central differences (step 1e-6: truncation and rounding both
    ~1e-9 relative), and J3 = Ĥ⁻¹P, J4 = Ĥ⁻¹D (B̂ = Ĥ⁻¹ for the arm, DESIGN.md section 7)."""
    g, arm = _gains(), o.model_arm()
    x = [0.3, -0.7, 1.5, -2.0, 0.301, -0.699, 1.6, -1.9]
    J = np.hstack(o.jacobians(x, g, arm))
    fd = np.empty((2, 8))
    for j in range(8):
        step = 1e-6 * max(1.0, abs(x[j]))
        up, down = list(x), list(x)
        up[j] += step
        down[j] -= step
        fd[:, j] = (np.array(o.fhat1(up, g, arm)) - np.array(o.fhat1(down, g, arm))) / (2 * step)
    np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-6 * np.abs(J).max())
    H11, H12, H22, _ = o.arm_terms(x[1], arm)
    B = np.linalg.inv(np.array([[H11, H12], [H12, H22]]))
    np.testing.assert_allclose(J[:, 4:6], B * 1e4, rtol=1e-12)
    np.testing.assert_allclose(J[:, 6:8], B * 1.0, rtol=1e-12)
    assert abs(J[0, 3]) > 1e-3 * abs(J[0, 2])  # J2 couples the joints


def test_plant_rk4_conserves_energy_of_the_free_arm():
    """Without input and disturbance the arm is conservative: kinetic energy ½ q̇ᵀH q̇ stays
    constant to RK4's O(h⁴) error (checked to 1e-9 relative over 2000 steps of 1e-4 s)."""
    def energy(q, qd):
        H11, H12, H22, _ = o.arm_terms(q[1], o.ARM)
        return 0.5 * qd @ np.array([[H11, H12], [H12, H22]]) @ qd

    q, qd = np.array([0.2, 0.4]), np.array([1.0, -2.0])
    e0 = energy(q, qd)
    for _ in range(2000):
        q, qd = o.rk4(q, qd, np.zeros(2), 1e-4, disturbance=0.0)
    assert abs(q[1] - 0.4) > 0.1  # it moved
    assert energy(q, qd) == pytest.approx(e0, rel=1e-9)


@pytest.fixture(scope="module")
def short_run():
    return o.simulate(0.2, H)


def test_sampled_sliding_band_is_k_h(short_run):
    """DESIGN.md section 4 (iii) per joint: after reaching, |s| stays of order k·h plus the drift of K
    within a step (≤ k·h·(h·P/D)): k·h ≤ sup|s| ≤ k·h·(1 + h·P/D) = [1, 1.1] for the paper's gains,
    and DESIGN.md section 7 measured 1.05 per joint over 1 s (the band is reached within 0.2 s)."""
    _, s = o.summary(short_run)
    kh, drift = 1e5 * H, H * 1e4 / 1.0
    assert np.all(s >= kh) and np.all(s <= kh * (1 + drift))
    np.testing.assert_allclose(s, 1.05, rtol=0.01)


def test_tracking_error_is_within_the_error_dynamics_bound(short_run):
    """ė1 = e2, ė2 = −c1·e1 − c2·e2 + (s + d) per joint (DESIGN.md section 4), d = q̈ − f̂1, so with
    e1(0) = e2(0) = 0: |e1| ≤ κ·‖g‖₁, κ = sup|s + d| = sup|c1·e1 + c2·e2 + q̈ − q̈_d|, g the impulse
    response of 1/(σ² + c2σ + c1) (ζ = 0.05, ωn = 100: ‖g‖₁ integrated numerically)."""
    r = short_run
    refs = [o.sine_reference(t) for t in r["time"]]
    qdd = np.array([o.plant_accel(q, qd, u) for q, qd, u in zip(r["q"], r["qd"], r["u"])])
    e2 = r["qd"] - np.array([ref[1] for ref in refs])
    kappa = np.abs(1e4 * r["e1"] + 10.0 * e2 + qdd - np.array([ref[2] for ref in refs])).max(0)
    t = np.arange(0.0, 2.0, 1e-5)
    wd = np.sqrt(1e4 - 25.0)
    g1 = np.sum(np.abs(np.exp(-5.0 * t) * np.sin(wd * t) / wd)) * 1e-5
    e1 = np.abs(r["e1"]).max(0)
    assert np.all(e1 <= kappa * g1)
    assert np.all(e1 >= 0.02 * kappa * g1)  # and not vacuous: within a factor 50 of the bound


def test_m_p_is_arbitrary():
    """m_p cancels (DESIGN.md section 3): per-joint proxy masses change the run only by rounding."""
    a = o.simulate(0.01, H)
    b = o.simulate(0.01, H, gains={"m_p": (0.25, 4.0)})
    for key in ("q", "s", "u"):
        assert np.abs(a[key] - b[key]).max() <= 1e-6 * np.abs(a[key]).max(), key
