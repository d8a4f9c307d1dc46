"""The gain rule's need of the switching's own torque (design.tube_bounds.chatter_coupling) and the
fixed point of k it enters (design.spec_writer.settle)."""
from __future__ import annotations

import numpy as np

from psmc_cosim.design import gain_rule, spec_writer, tube_bounds
from psmc_cosim.plants import tube
from psmc_cosim.robots import urdf

# one revolute joint about z (gravity along -z does no work): M = izz + m·x² = 0.01 + 2·0.3² = 0.19,
# constant, and h = 0 (no Coriolis term with one joint)
PENDULUM = """<robot name="one"><link name="base"/>
<link name="arm"><inertial><origin xyz="0.3 0 0"/><mass value="2"/>
<inertia ixx="0.001" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
<joint name="j" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
<limit lower="-1" upper="1" velocity="2" effort="10"/></joint></robot>"""
ARM3 = urdf.load(__import__("pathlib").Path(__file__).parent / "robots" / "arm3.urdf")


def _states(n, m=5):
    rng = np.random.default_rng(3)
    return rng.uniform(-0.5, 0.5, (n, m)), rng.uniform(-1.0, 1.0, (n, m))


def test_one_joint_coupling_by_hand(tmp_path):
    """X = |c2 − D/M̂|·|M̂/M − 1|: for the plant with every mass and inertia ×1.1, M = 1.1·M̂, so
    X = |100 − 10/0.19|·(1 − 1/1.1) = 47.368…·0.0909… = 4.3062; for the exact plant X = 0."""
    path = tmp_path / "one.urdf"
    path.write_text(PENDULUM)
    model = urdf.load(path)
    q, qd = _states(1)
    X = tube_bounds.chatter_coupling(model, [model, tube_bounds.scaled(model, [1.1])], q, qd, [100.0], [10.0])
    np.testing.assert_allclose(X, [[(100.0 - 10.0 / 0.19) * (1.0 - 1.0 / 1.1)]], rtol=1e-9)
    assert np.all(tube_bounds.chatter_coupling(model, [model], q, qd, [100.0], [10.0]) < 1e-12)


def test_the_coupling_is_the_step_through_the_model_error():
    """For a step u = M̂·z the need A·(M⁻¹ − M̂⁻¹)·u is at most X·|z| per joint, and reaches X's row
    sum for some sign pattern of z (the entries' max over states and plants)."""
    plant = tube_bounds.scaled(ARM3, [0.8, 1.3, 1.1])
    q, qd = _states(3, 1)
    c2, D = [60.0, 60.0, 60.0], [1.5, 1.2, 3.0]
    X = tube_bounds.chatter_coupling(ARM3, [plant], q, qd, c2, D)
    A, _, M_hat = tube_bounds.loop_terms(ARM3, q, qd, c2, D)
    M, _ = tube_bounds.mass_and_bias(plant, q, qd)
    signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T
    w = np.array([A[0] @ (np.linalg.inv(M[0]) - np.linalg.inv(M_hat[0])) @ M_hat[0] @ z for z in signs])
    assert np.all(np.abs(w) <= X.sum(axis=1) * (1 + 1e-12))
    np.testing.assert_allclose(np.abs(w).max(axis=0), X.sum(axis=1), rtol=1e-9)


def test_settle_is_the_fixed_point_of_the_smooth_need_and_the_coupling():
    """arm3 at 1 ms: the settled k lies within SETTLED of K_MARGIN·(W + h·X·k), W the need on the u box
    without the switching's step, and above K_MARGIN·W."""
    data = spec_writer.spec_data(ARM3, "arm3.urdf", step=1e-3)
    limits = {"u": np.stack([data["actuator"]["u_min"], data["actuator"]["u_max"]], axis=1)}
    inputs = spec_writer.tube_inputs(data, ARM3, ARM3, tube_bounds.Uncertainty(), tube.Margins(), limits)
    spec_writer.choose_gains(data, inputs)
    ctrl = data["controller"]
    k = np.asarray(ctrl["k"])
    smooth = spec_writer.u_tube(data, inputs, np.zeros(3))
    W = tube_bounds.sampled_need(inputs, smooth, ctrl["c2"], ctrl["D"])
    X = tube_bounds.sampled_coupling(inputs, ctrl["c2"], ctrl["D"])
    fixed = gain_rule.K_MARGIN * (W + 1e-3 * X @ k)
    assert np.all(k >= gain_rule.K_MARGIN * W) and np.all(X @ k > 0)
    assert np.all(np.abs(fixed / k - 1.0) <= spec_writer.SETTLED), fixed / k
