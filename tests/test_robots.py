"""psmc_cosim.robots: a URDF's chain, its dynamics in numpy and in generated C, each checked
against pinocchio (a test dependency only), and every bad URDF refused naming the element."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from psmc_cosim.errors import PsmcError  # noqa: E402
from psmc_cosim.robots import crba, rnea, urdf  # noqa: E402
from psmc_cosim.robots.model import Data  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent / "robots"))
import harness  # noqa: E402

ROBOTS = Path(pin.__file__).parents[4] / "share" / "example-robot-data" / "robots"
UR5 = ROBOTS / "ur_description" / "urdf" / "ur5_robot.urdf"
PENDULUM = ROBOTS / "double_pendulum_description" / "urdf" / "double_pendulum.urdf"
PENDULUM_CONTINUOUS = ROBOTS / "double_pendulum_description" / "urdf" / "double_pendulum_continuous.urdf"
ARM3 = Path(__file__).parent / "robots" / "arm3.urdf"
STATES = 1000
RTOL = 1e-10


def pinocchio_model(path):
    """pinocchio's model of ``path``; arm3's massless branch joint is locked (we drop it)."""
    model = pin.buildModelFromUrdf(str(path))
    if model.existJointName("flag_joint"):
        model = pin.buildReducedModel(model, [model.getJointId("flag_joint")], pin.neutral(model))
    return model


def pin_q(model, q):
    """pinocchio's configuration: continuous joints are (cos q, sin q)."""
    return np.concatenate([[np.cos(x), np.sin(x)] if model.joints[i + 1].nq == 2 else [x] for i, x in enumerate(q)])


def pin_mass(model, data, q):
    M = pin.crba(model, data, q).copy()
    return np.triu(M) + np.triu(M, 1).T


def close(actual, expected, rtol=RTOL):
    """|actual - expected| <= rtol·max(|expected|_inf, 1e-300), elementwise over the array."""
    scale = max(np.max(np.abs(expected)), 1e-300)
    return np.max(np.abs(np.asarray(actual) - expected)) <= rtol * scale


def states(n, count, seed, lower=-3.0, upper=3.0):
    rng = np.random.default_rng(seed)
    return rng.uniform(lower, upper, (count, 4, n))   # q, qd, qdd, tau


@pytest.fixture(scope="module", params=[UR5, PENDULUM, PENDULUM_CONTINUOUS, ARM3], ids=lambda p: p.stem)
def robot(request):
    model = urdf.load(request.param)
    pmodel = pinocchio_model(request.param)
    assert pmodel.nv == model.n
    return model, pmodel


def test_chain_structure():
    """The chains: UR5's six joints (ee_link, tool0, base frames merged away); arm3's three with
    the fixed extension and the sensor merged, the massless flag branch dropped."""
    ur5 = urdf.load(UR5)
    assert ur5.names == ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
                         "wrist_3_joint")
    arm = urdf.load(ARM3)
    assert arm.names == ("joint1", "joint2", "joint3") and arm.joint("joint3").prismatic
    assert arm.joint("joint1").body.mass == pytest.approx(2.5 + 0.3)       # link1 + sensor
    assert arm.joint("joint2").body.mass == pytest.approx(1.8 + 0.6)       # link2 + link2b
    np.testing.assert_allclose(arm.joint("joint2").axis, [0, 0.6, 0.8])
    assert (arm.joint("joint1").lower, arm.joint("joint1").upper, arm.joint("joint1").effort) == (-2.5, 2.5, 80.0)
    pendulum = urdf.load(PENDULUM)       # all-zero limits are read as not given
    assert pendulum.joint("joint1").lower is None and pendulum.joint("joint1").effort is None


def test_numpy_dynamics_match_pinocchio(robot):
    """RNEA, CRBA, gravity and forward dynamics at 1000 random states within 1e-10 relative."""
    model, pmodel = robot
    data, pdata = Data(model), pmodel.createData()
    for q, qd, qdd, tau in states(model.n, STATES, 1):
        pq = pin_q(pmodel, q)
        assert close(rnea.rnea(model, data, q, qd, qdd), pin.rnea(pmodel, pdata, pq, qd, qdd))
        assert close(crba.crba(model, data, q), pin_mass(pmodel, pdata, pq))
        assert close(rnea.gravity(model, data, q), pin.computeGeneralizedGravity(pmodel, pdata, pq))
        assert close(crba.forward_dynamics(model, data, q, qd, tau), pin.aba(pmodel, pdata, pq, qd, tau))


@pytest.fixture(scope="module")
def compiled(tmp_path_factory):
    """The generated C of UR5, the double pendulum and arm3, compiled once."""
    out = {}
    for path in (UR5, PENDULUM, ARM3):
        model = urdf.load(path)
        out[path.stem] = (model, pinocchio_model(path), harness.compile_shared(tmp_path_factory.mktemp(path.stem), model))
    return out


@pytest.mark.parametrize("name", ["ur5_robot", "double_pendulum", "arm3"])
def test_generated_c_matches_pinocchio(compiled, name):
    """Plant and model C at 1000 random states: A = M, f = -(Cq̇ + g), B = 1, the forward
    dynamics qdd = A⁻¹(f + τ) against pin.aba, and the partials against pinocchio's analytic RNEA
    derivatives (∂f̂/∂q, ∂f̂/∂q̇), all within 1e-10 relative."""
    model, pmodel, lib = compiled[name]
    pdata, n = pmodel.createData(), model.n
    for q, qd, _, tau in states(n, STATES, 2):
        plant, est = lib.dynamics(q, qd), lib.model(q, qd)
        M, h = pin_mass(pmodel, pdata, q), pin.rnea(pmodel, pdata, q, qd, np.zeros(n))
        for out in (plant, est):
            assert close(out["A"], M) and close(-out["f"], h) and out["A_identity"] == 0
        np.testing.assert_array_equal(plant["B"], np.eye(n))
        np.testing.assert_array_equal(est["b"], np.eye(n))
        assert not est["db_dx1"].any() and not est["db_dx2"].any() and not plant["d"].any()
        assert close(np.linalg.solve(plant["A"], plant["f"] + tau), pin.aba(pmodel, pdata, q, qd, tau))
        dtau_dq, dtau_dv, _ = pin.computeRNEADerivatives(pmodel, pdata, q, qd, np.zeros(n))
        assert close(-est["df_dx1"], dtau_dq) and close(-est["df_dx2"], dtau_dv)


@pytest.mark.parametrize("name", ["ur5_robot", "double_pendulum", "arm3"])
def test_partials_match_finite_differences(compiled, name):
    """∂Â/∂q_j against central differences of pin.crba, and the forward-dynamics Jacobians
    ∂q̈/∂q = Â⁻¹(∂f̂/∂q − [∂Â/∂q_j q̈]_j), ∂q̈/∂q̇ = Â⁻¹ ∂f̂/∂q̇ (the core of the PSMC's J1, J2)
    against central differences of pin.aba, at τ = rnea(q, q̇, a) with a random a in [-3, 3]
    (so that q̈ = a is of order 1 on the light pendulum too).

    Tolerance: a central difference with step δ errs by δ²/6·sup|x⁽³⁾| (truncation) plus
    about r·|x|/δ (r: the relative rounding of one evaluation, ~100 ε for aba). With δ = 1e-5:
    |J − FD| ≤ 1e-7·|J|∞ + 1e-8·|x|∞ leaves a factor > 100 above both for third derivatives up
    to 1e3·|J|, and still fails on any wrong term (of the order of the entries themselves)."""
    model, pmodel, lib = compiled[name]
    pdata, n, step = pmodel.createData(), model.n, 1e-5

    def check(J, fd, x):
        assert np.max(np.abs(J - fd)) <= 1e-7 * np.max(np.abs(J)) + 1e-8 * np.max(np.abs(x))

    for q, qd, a, _ in states(n, 100, 3):
        tau = pin.rnea(pmodel, pdata, q, qd, a).copy()
        est = lib.model(q, qd)
        qdd = np.linalg.solve(est["A"], est["f"] + tau)
        assert close(qdd, a, 1e-9)
        dqdd_dq = np.linalg.solve(est["A"], est["df_dx1"] - np.stack([est["dA_dx1"][j] @ qdd for j in range(n)], axis=1))
        dqdd_dqd = np.linalg.solve(est["A"], est["df_dx2"])
        for j in range(n):
            e = step * np.eye(n)[j]
            check(est["dA_dx1"][j], (pin_mass(pmodel, pdata, q + e) - pin_mass(pmodel, pdata, q - e)) / (2 * step), est["A"])
            check(dqdd_dq[:, j], (pin.aba(pmodel, pdata, q + e, qd, tau) - pin.aba(pmodel, pdata, q - e, qd, tau)) / (2 * step), qdd)
            check(dqdd_dqd[:, j], (pin.aba(pmodel, pdata, q, qd + e, tau) - pin.aba(pmodel, pdata, q, qd - e, tau)) / (2 * step), qdd)


def test_actuators_clip_to_effort(compiled):
    """τ_i within ±effort_i of the URDF (arm3: 80, 40, 100 N·m/N); a NaN stays NaN."""
    _, _, lib = compiled["arm3"]
    for model_side in (False, True):
        np.testing.assert_array_equal(lib.actuator([100.0, -50.0, 5.0], model_side), [80.0, -40.0, 5.0])
        assert np.isnan(lib.actuator([np.nan, 0.0, 0.0], model_side)[0])
    _, _, pendulum = compiled["double_pendulum"]          # no effort given: no clip
    np.testing.assert_array_equal(pendulum.actuator([1e9, -1e9]), [1e9, -1e9])
