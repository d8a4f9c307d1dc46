"""psmc_cosim.robots: a URDF's chain, its dynamics replayed in Python and in generated C, each
checked against pinocchio (a test dependency only), the replay on other scalar types, and every
bad URDF refused naming the element."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from psmc_cosim.errors import PsmcError  # noqa: E402
from psmc_cosim.robots import dynamics, urdf  # noqa: E402
from psmc_cosim.robots.dynamics import Data  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent / "robots"))
import harness  # noqa: E402

ROBOTS = Path(pin.__file__).parents[4] / "share" / "example-robot-data" / "robots"
UR5 = ROBOTS / "ur_description" / "urdf" / "ur5_robot.urdf"
PENDULUM = ROBOTS / "double_pendulum_description" / "urdf" / "double_pendulum.urdf"
PENDULUM_CONTINUOUS = ROBOTS / "double_pendulum_description" / "urdf" / "double_pendulum_continuous.urdf"
ARM3 = Path(__file__).parent / "robots" / "arm3.urdf"
STATES = 1000
RTOL = 1e-10
PIN_RTOL, FD_RTOL = 1e-14, 1e-13      # M, h, τ; q̈ (a solve with M: measured up to 3e-14 on arm3)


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


def test_dynamics_match_pinocchio(robot):
    """RNEA, CRBA, h and gravity (the recordings replayed with floats) at 1000 random states within
    1e-14 relative (measured: at most 5.5e-15), the forward dynamics within 1e-13 (3e-14)."""
    model, pmodel = robot
    data, pdata = Data(model), pmodel.createData()
    count = STATES if pmodel.nq == model.n else 200      # the continuous pendulum: an extra, fewer states
    for q, qd, qdd, tau in states(model.n, count, 1):
        pq = pin_q(pmodel, q)
        assert close(dynamics.rnea(model, data, q, qd, qdd), pin.rnea(pmodel, pdata, pq, qd, qdd), PIN_RTOL)
        assert close(dynamics.crba(model, data, q), pin_mass(pmodel, pdata, pq), PIN_RTOL)
        assert close(dynamics.nonlinear_effects(model, data, q, qd), pin.rnea(pmodel, pdata, pq, qd, 0 * qd), PIN_RTOL)
        assert close(dynamics.gravity(model, data, q), pin.computeGeneralizedGravity(pmodel, pdata, pq), PIN_RTOL)
        assert close(dynamics.forward_dynamics(model, data, q, qd, tau), pin.aba(pmodel, pdata, pq, qd, tau), FD_RTOL)


@pytest.fixture(scope="module")
def compiled(tmp_path_factory):
    """The generated C of UR5, the double pendulum and arm3, compiled once."""
    from concurrent.futures import ThreadPoolExecutor

    def build(path):
        model = urdf.load(path)
        return path.stem, (model, pinocchio_model(path), harness.compile_shared(tmp_path_factory.mktemp(path.stem), model))

    with ThreadPoolExecutor(3) as pool:       # the compilers run in parallel
        return dict(pool.map(build, (UR5, PENDULUM, ARM3)))


@pytest.mark.parametrize("name", ["ur5_robot", "double_pendulum", "arm3"])
def test_generated_c_matches_pinocchio(compiled, name):
    """Plant and model C at 1000 random states: A = M, f = -(Cq̇ + g), B = 1, the forward
    dynamics qdd = A⁻¹(f + τ) against pin.aba (A and f within 1e-14 relative, q̈ 1e-13), and the
    partials against pinocchio's analytic RNEA derivatives (∂f̂/∂q, ∂f̂/∂q̇) within 1e-10."""
    model, pmodel, lib = compiled[name]
    pdata, n = pmodel.createData(), model.n
    for q, qd, _, tau in states(n, STATES, 2):
        plant, est = lib.dynamics(q, qd), lib.model(q, qd)
        M, h = pin_mass(pmodel, pdata, q), pin.rnea(pmodel, pdata, q, qd, np.zeros(n))
        for out in (plant, est):
            assert close(out["A"], M, PIN_RTOL) and close(-out["f"], h, PIN_RTOL) and out["A_identity"] == 0
        np.testing.assert_array_equal(plant["B"], np.eye(n))
        np.testing.assert_array_equal(est["b"], np.eye(n))
        assert not est["db_dx1"].any() and not est["db_dx2"].any() and not plant["d"].any()
        assert close(np.linalg.solve(plant["A"], plant["f"] + tau), pin.aba(pmodel, pdata, q, qd, tau), FD_RTOL)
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


def mutated(tmp_path, old, new, name="arm3.urdf", count=1):
    """arm3.urdf with ``old`` replaced by ``new`` (which must occur ``count`` times), in tmp_path."""
    text = ARM3.read_text()
    assert text.count(old) == count, old
    path = tmp_path / name
    path.write_text(text.replace(old, new))
    return path


LINK2_INERTIA = '<inertia ixx="0.004" ixy="0.0002" ixz="0.0001" iyy="0.03" iyz="-0.0003" izz="0.029"/>'
BAD = {
    "malformed XML": ('<link name="tool0"/>', '<link name="tool0">', "malformed"),
    "missing inertia": (LINK2_INERTIA, "", "<link name='link2'> (line 23): <inertial> without <inertia>"),
    "missing inertia attribute": (LINK2_INERTIA, LINK2_INERTIA.replace('iyy="0.03" ', ""), "without iyy"),
    "missing mass": ('<mass value="1.8"/>', "", "link2"),
    "inertia not positive definite": (LINK2_INERTIA, LINK2_INERTIA.replace('iyy="0.03"', 'iyy="-0.03"'),
                                      "not positive definite"),
    "zero mass with inertia": ('<mass value="1.8"/>', '<mass value="0"/>', "zero mass with a non-zero inertia"),
    "negative mass": ('<mass value="1.8"/>', '<mass value="-1.8"/>', "mass must be >= 0"),
    "mass not a number": ('<mass value="1.8"/>', '<mass value="heavy"/>', "not a number"),
    "unknown joint type": ('name="joint3" type="prismatic"', 'name="joint3" type="helical"', "unknown joint type 'helical'"),
    "floating joint": ('name="joint3" type="prismatic"', 'name="joint3" type="floating"', "unsupported joint type"),
    "closed loop": ('<joint name="tool_joint" type="fixed">\n    <parent link="link3"/><child link="tool0"/>',
                    '<joint name="tool_joint" type="fixed">\n    <parent link="link3"/><child link="link1"/>', "closed loop"),
    "xacro element": ('<link name="tool0"/>', '<link name="tool0"/><xacro:include filename="x.xacro"/>', "xacro"),
    "xacro expression": ('<mass value="1.8"/>', '<mass value="${m2}"/>', "unexpanded xacro"),
    "mesh path escapes": ('filename="meshes/link1.stl"', 'filename="../../secret.stl"', "escapes the URDF's folder"),
    "absolute mesh path": ('filename="meshes/link1.stl"', 'filename="/etc/passwd"', "escapes the URDF's folder"),
    "entity": ('<?xml version="1.0"?>', '<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY x SYSTEM "file:///etc/passwd">]>',
               "DOCTYPE"),
    "massless moving body": ('<mass value="0.9"/>\n      <inertia ixx="0.0008" ixy="0.00005" ixz="0" iyy="0.004" '
                             'iyz="0.0001" izz="0.0041"/>',
                             '<mass value="0"/>\n      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>',
                             "moves no mass", dict(tip="link3")),
    "branch with mass": ('<link name="flag"/>', '<link name="flag"><inertial><mass value="0.5"/>'
                         '<inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>',
                         "joint 'flag_joint': a branch off the base-tip chain that carries 0.5 kg", dict(tip="tool0")),
    "lower above upper": ('lower="-1.5" upper="1.8"', 'lower="1.8" upper="-1.5"', "lower (1.8) > upper (-1.5)"),
    "zero axis": ('<axis xyz="0 0.6 0.8"/>', '<axis xyz="0 0 0"/>', "axis must be a non-zero vector"),
    "undefined parent": ('<parent link="link2b"/>', '<parent link="nowhere"/>', "parent link 'nowhere' does not exist"),
    "mimic": ('<axis xyz="1 0 0"/>\n    <limit lower="0.0"', '<axis xyz="1 0 0"/><mimic joint="joint2"/>\n    <limit lower="0.0"',
              "joint 'joint3': a mimic joint on the chain"),
}


@pytest.mark.parametrize("case", BAD, ids=str)
def test_bad_urdf_is_refused_naming_the_element(tmp_path, case):
    old, new, message = BAD[case][:3]
    path = mutated(tmp_path, old, new)
    with pytest.raises(urdf.UrdfError) as error:
        urdf.load(path, **(BAD[case][3] if len(BAD[case]) > 3 else {}))
    assert isinstance(error.value, PsmcError)
    assert str(error.value).startswith("arm3.urdf: ") and message in str(error.value), str(error.value)


def test_bad_chain_requests(tmp_path):
    """A tip not below the base, unknown links, a xacro file, more than 7 joints, a branching
    tree without a tip."""
    for kwargs, message in [(dict(base="link2", tip="link1"), "not below the base link 'link2'"),
                            (dict(tip="nowhere"), "tip link 'nowhere': no such link"),
                            (dict(base="nowhere"), "base link 'nowhere': no such link")]:
        with pytest.raises(urdf.UrdfError, match=message):
            urdf.load(ARM3, **kwargs)
    xacro = tmp_path / "arm.urdf.xacro"
    xacro.write_text(ARM3.read_text())
    with pytest.raises(urdf.UrdfError, match="xacro file: expand it first"):
        urdf.load(xacro)
    def chain(k):
        links = ['<link name="l0"/>'] + [f'<link name="l{i}"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" '
                                         f'iyy="1" iyz="0" izz="1"/></inertial></link>' for i in range(1, k + 1)]
        joints = [f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/><axis xyz="0 0 1"/>'
                  f'<limit lower="-1" upper="1" velocity="1" effort="1"/></joint>' for i in range(1, k + 1)]
        path = tmp_path / f"chain{k}.urdf"
        path.write_text(f'<robot name="chain">{"".join(links + joints)}</robot>')
        return path

    with pytest.raises(urdf.UrdfError, match="8 moving joints; at most 7"):
        urdf.load(chain(8))
    with pytest.raises(urdf.UrdfError, match="joint 'j8': a branch off the base-tip chain that carries 1 kg"):
        urdf.load(chain(8), tip="l7")       # the mass below the tip moves: refused, not dropped
    assert urdf.load(chain(7)).n == 7
    branching = mutated(tmp_path, '<link name="flag"/>', '<link name="flag"><inertial><mass value="0.5"/>'
                        '<inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>')
    with pytest.raises(urdf.UrdfError, match="the tree branches here"):
        urdf.load(branching)
    with pytest.raises(urdf.UrdfError, match="joint 'joint2': a branch off the base-tip chain that carries 3.3 kg"):
        urdf.load(branching, tip="flag")    # the arm itself is then the massive branch


def test_reads_nothing_but_the_file(tmp_path):
    """With a mesh file present next to the URDF, the only file Python opens is the URDF
    (audit hook on 'open'), and an external entity is refused before anything resolves it."""
    path = mutated(tmp_path, "meshes/link1.stl", "link1.stl")
    (tmp_path / "link1.stl").write_text("solid x\nendsolid x\n")
    opened, active = [], [True]

    def hook(event, args):
        if active[0] and event == "open":
            opened.append(str(args[0]))

    sys.addaudithook(hook)
    try:
        urdf.load(path)
    finally:
        active[0] = False
    files = {Path(p).name for p in opened if isinstance(p, str) and not p.endswith((".py", ".pyc")) and "/proc/" not in p}
    assert "link1.stl" not in files and files <= {"arm3.urdf"}, files


def test_model_override_scales_the_link():
    """link3.mass = 1.8 (twice 0.9) gives the model of a URDF with mass 1.8 and twice the
    inertia, written independently."""
    text = ARM3.read_text().replace('<mass value="0.9"/>', '<mass value="1.8"/>').replace(
        'ixx="0.0008" ixy="0.00005" ixz="0" iyy="0.004" iyz="0.0001" izz="0.0041"',
        'ixx="0.0016" ixy="0.0001" ixz="0" iyy="0.008" iyz="0.0002" izz="0.0082"')
    heavy = ARM3.parent / "__heavy_test.urdf"
    try:
        heavy.write_text(text)
        expected = urdf.load(heavy)
    finally:
        heavy.unlink()
    actual = urdf.load(ARM3, overrides={"link3": {"mass": 1.8}})
    q = np.array([0.3, -0.7, 0.1])
    np.testing.assert_allclose(dynamics.crba(actual, Data(actual), q), dynamics.crba(expected, Data(expected), q), rtol=1e-13)
    for bad, message in [({"nolink": {"mass": 1}}, "no such link"), ({"link3": {"length": 1}}, "only mass"),
                         ({"link3": {"mass": -1}}, "must be a finite number > 0"), ({"tool0": {"mass": 1}}, "massless")]:
        with pytest.raises(urdf.UrdfError, match=message):
            urdf.load(ARM3, overrides=bad)


def test_spec_data_from_limits_and_the_gain_rule():
    """arm3's spec: ranges from the URDF's limits, a sine inside them, gains for h = 1e-3 with
    h ≤ D/P, c1, c2 > 0, P and D from the smallest effective inertia of the controller's model
    (recomputed with pinocchio), and a TOML that reads back to the same data."""
    import tomllib

    from psmc_cosim.design import spec_writer

    model = urdf.load(ARM3)
    changes = spec_writer.parse_model_set(["link3.mass=1.08"])
    estimate = urdf.load(ARM3, overrides=changes)
    data = spec_writer.spec_data(model, "arm3.urdf", step=1e-3, model_model=estimate, model_set=changes)
    assert data["q"] == ["joint1", "joint2", "joint3"]
    assert data["units"]["q"] == ["rad", "rad", "m"] and data["units"]["u"] == ["N.m", "N.m", "N"]
    limits_q, limits_qd = [[-2.5, 2.5], [-1.5, 1.8], [0.0, 0.25]], [[-2.0, 2.0], [-2.5, 2.5], [-0.5, 0.5]]
    # the operating set is the reference's tube: span ± 0.01, speed 2π·a/T ± 0.1 (the robot import's default
    # margins, spec_writer.ROBOT_MARGINS), cut in spec_writer.SLICES slices
    np.testing.assert_allclose(data["operating_range"]["q"], [[-0.31, 0.31], [-0.16, 0.46], [0.09, 0.16]], atol=1e-12)
    assert data["operating_range"]["slices"] == spec_writer.SLICES == 256
    speed = np.array([0.3, 0.3, 0.025]) * np.pi + 0.1
    np.testing.assert_allclose(data["operating_range"]["qd"], np.stack([-speed, speed], 1), atol=1e-12)
    assert data["actuator"] == {"u_min": [-80.0, -40.0, -100.0], "u_max": [80.0, 40.0, 100.0]}
    assert data["plant"]["urdf"] == "arm3.urdf" and data["model"]["set"] == {"link3.mass": 1.08}
    ref = data["reference"]
    for (lo, hi), (_, vmax), a, c, T in zip(limits_q, limits_qd,
                                            ref["amplitude"], ref["offset"], ref["period"]):
        assert lo < c - a and c + a < hi and a * 2 * np.pi / T <= 0.5 * vmax + 1e-15
    assert ref["amplitude"][2] == pytest.approx(0.2 * 0.125)    # prismatic: 0.2·half-width = 0.025 m
    gains, h = data["controller"], data["controller"]["sample_time"]
    for i in range(3):
        assert h <= gains["D"][i] / gains["P"][i] and gains["c1"][i] > 0 and gains["c2"][i] > 0
        assert gains["c2"][i] ** 2 == pytest.approx(4 * gains["c1"][i])                 # critically damped
    # the rule's effective inertia, min over the centre and 64 uniform points (seed 0) of 1/(M̂⁻¹)_ii,
    # recomputed with pinocchio's M of the estimate (link3 1.2 times heavier, inertia scaled)
    pmodel = pinocchio_model(ARM3)
    pmodel.inertias[3] = pin.Inertia(1.2 * pmodel.inertias[3].mass, pmodel.inertias[3].lever,
                                     1.2 * pmodel.inertias[3].inertia)
    pdata = pmodel.createData()
    lo, hi = np.array(data["operating_range"]["q"]).T
    points = [0.5 * (lo + hi)] + list(np.random.default_rng(0).uniform(lo, hi, (64, 3)))
    m_min = np.min([1 / np.diag(np.linalg.inv(pin_mass(pmodel, pdata, q))) for q in points], axis=0)
    np.testing.assert_allclose(np.array(gains["D"]) / (2 * 0.1 / h), m_min, rtol=1e-12)
    np.testing.assert_allclose(np.array(gains["P"]) / (0.1 / h) ** 2, m_min, rtol=1e-12)
    text = spec_writer.to_toml(data, "Written by psmc plant import")
    assert tomllib.loads(text) == data


def test_spec_writer_bad_options(tmp_path):
    from psmc_cosim.design import gain_rule, spec_writer

    for item, message in [("link3.mass", "expected LINK.mass=VALUE"), ("link3.mass=heavy", "not a number"),
                          ("link3.mass=-1", "finite number > 0"), ("link3.length=1", "expected LINK.mass=VALUE")]:
        with pytest.raises(spec_writer.SpecWriteError, match=message):
            spec_writer.parse_model_set([item])
    with pytest.raises(gain_rule.GainRuleError, match="sample time h must be a finite number > 0"):
        spec_writer.spec_data(urdf.load(ARM3), "arm3.urdf", step=0.0)
    spec = tmp_path / "arm.toml"
    (tmp_path / "robot").mkdir()
    assert urdf.resolve_urdf(spec, "robot/arm3.urdf") == (tmp_path / "robot" / "arm3.urdf").resolve()
    for text in ("../arm3.urdf", "/etc/arm3.urdf", "robot/../../x.urdf"):
        with pytest.raises(urdf.UrdfPathError, match="must stay inside the spec's folder"):
            urdf.resolve_urdf(spec, text)


def test_locked_branch_matches_pinocchio(tmp_path):
    """arm3 with a 0.5 kg flag on its revolute branch: refused as a chain, accepted with
    lock_branches (the flag held at q = 0), and then equal to pinocchio's model with flag_joint
    locked at 0 (buildReducedModel) at 200 random states."""
    flag = ('<link name="flag"><inertial><origin xyz="0 0.05 0.02"/><mass value="0.5"/>'
            '<inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.003"/></inertial></link>')
    path = mutated(tmp_path, '<link name="flag"/>', flag)
    with pytest.raises(urdf.UrdfError, match="lock the branch"):
        urdf.load(path, tip="tool0")
    model = urdf.load(path, tip="tool0", lock_branches=True)
    assert model.joint("joint1").body.mass == pytest.approx(2.5 + 0.3 + 0.5)
    pmodel = pinocchio_model(path)
    data, pdata = Data(model), pmodel.createData()
    for q, qd, qdd, _ in states(3, 200, 5):
        assert close(dynamics.rnea(model, data, q, qd, qdd), pin.rnea(pmodel, pdata, q, qd, qdd), PIN_RTOL)
        assert close(dynamics.crba(model, data, q), pin_mass(pmodel, pdata, q), PIN_RTOL)
