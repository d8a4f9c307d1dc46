"""Metrics and bounds on synthetic signals with known answers."""
import math

import numpy as np
import pytest

from psmc_cosim.analysis import bounds, metrics


def second_order_step(zeta, wn, t):
    wd = wn * math.sqrt(1 - zeta ** 2)
    phi = math.acos(zeta)
    return 1 - np.exp(-zeta * wn * t) * np.sin(wd * t + phi) / math.sqrt(1 - zeta ** 2)


def test_overshoot_of_a_second_order_step_matches_the_closed_form():
    zeta, wn = 0.3, 20.0
    t = np.arange(0, 3, 1e-5)
    y = second_order_step(zeta, wn, t)
    expected = 100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2))
    assert metrics.overshoot(t, y, np.ones_like(t), 0.0, 1.0, 3.0) == pytest.approx(expected, rel=1e-4)
    # a downward jump is measured with the sign of the jump
    assert metrics.overshoot(t, -y, -np.ones_like(t), 0.0, -1.0, 3.0) == pytest.approx(expected, rel=1e-4)


def test_settling_time_of_a_first_order_step():
    tau = 0.1
    t = np.arange(0, 2, 1e-5)
    y = 1 - np.exp(-t / tau)
    assert metrics.settling_time(t, y, np.ones_like(t), 0.0, 1.0, 2.0) == pytest.approx(tau * math.log(50), abs=2e-5)
    assert metrics.overshoot(t, y, np.ones_like(t), 0.0, 1.0, 2.0) == 0.0
    assert metrics.settling_time(t, y, np.ones_like(t), 0.0, 1.0, 0.2) == math.inf


def test_chattering_index_of_known_sinusoids():
    h = 1e-3 / 101  # the 1 ms window is 101 samples (an odd count, centred)
    t = np.arange(200000) * h
    A, f = 0.5, 5000.0  # 5 periods in the 1 ms window: the moving average removes nothing
    # 20 samples a period miss the peaks by < 1 %
    assert metrics.chattering_index(t, A * np.sin(2 * np.pi * f * t)) == pytest.approx(4 * A * f, rel=1e-2)
    slow = metrics.chattering_index(t, A * np.sin(2 * np.pi * 1.0 * t))  # smooth: almost nothing left
    assert slow < 1e-4 * 4 * A * 1.0
    # a smooth signal plus step-to-step alternation of amplitude a: C = 2 a / h
    a = 1e-3
    x = np.sin(2 * np.pi * t) + a * (-1.0) ** np.arange(t.size)
    assert metrics.chattering_index(t, x) == pytest.approx(2 * a / h, rel=2e-2)


def test_max_tracking_error_reaching_time_and_sup():
    t = np.linspace(0, 2, 2001)
    q_d = np.sin(t)
    q = q_d + np.where(t < 1, 1.0, 1e-3 * np.cos(50 * t))
    assert metrics.max_tracking_error(t, q, q_d, 1.0) == pytest.approx(1e-3, rel=1e-3)
    s = 5.0 - 10 * t
    assert metrics.reaching_time(t, s) == pytest.approx(0.5, abs=1e-3)
    assert metrics.reaching_time(t, np.ones_like(t)) == math.inf
    assert metrics.sup_after(t, s, 1.5) == pytest.approx(15.0)


def test_lumped_disturbance_is_true_minus_model_acceleration():
    assert list(metrics.lumped_disturbance([1.0, 2.0], [0.5, 3.0])) == [0.5, -1.0]


def test_literal_bound_16_is_negative_for_the_paper():
    # dfhat1/dx2 = -D/m_hat at x2 = 0, ||D|| ~ 0.1, k = 1e5
    assert bounds.literal_bound_16(-1 / math.sqrt(5), 0.1, 1e5) < 0


def test_sampled_bound_is_invariant_for_a_simulated_discrete_sliding_mode():
    """s_{k+1} = (1 - lam h) s_k - k h sgn s_k + w_k with |w_k| <= W stays within B."""
    rng = np.random.default_rng(1)
    for k, W in ((1e5, 0.05), (1.0, 5e-6), (1.0, 3e-5)):
        h, lam = 1e-5, 1.0
        s = 10 * k * h  # just outside the band: reaches within a few steps
        sup = 0.0
        B = bounds.sampled_bound(h, k, lam, W)
        for i in range(200000):
            s = (1 - lam * h) * s - k * h * np.sign(s) + rng.uniform(-W, W)
            if i > 150000:
                sup = max(sup, abs(s))
        assert sup <= B
        assert sup > 0.5 * (k * h)  # the band is not trivially loose


def test_bound_check_fails_when_violated():
    """A run whose |s| exceeds B must be flagged: W too small for the measured w."""
    h, k, lam = 1e-5, 1.0, 1.0
    s = np.array([3e-5, -3e-5, 3e-5, -3e-5])
    w = bounds.measured_w(s, h, k, lam)
    assert np.max(np.abs(w)) > k * h
    B = bounds.sampled_bound(h, k, lam, W=1e-6)
    assert np.max(np.abs(s)) > B


def test_continuous_bound():
    assert bounds.continuous_bound(10.0, 0.1, 2.0, 1.0) == 0.0          # k > |g| sup|d|: s -> 0
    assert bounds.continuous_bound(10.0, 0.1, 0.5, 2.0) == pytest.approx(0.25)
    assert bounds.continuous_bound(10.0, 0.1, 0.5, 0.0) == math.inf
