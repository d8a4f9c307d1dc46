"""Vector-form plant specs (n named coordinates): the n = 1 spec is the scalar spec, the numeric
API of contract section 5 against numbers worked out here, the arms' mechanics against a
Lagrangian derivation, bad input naming the entry, and the generated C compiled and run."""
import ctypes
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy

from psmc_cosim.plants import codegen, expressions, spec
from psmc_cosim.plants.load import load
from psmc_cosim.plants.vector import MAX_COORDINATES

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples" / "plants"
RNG = np.random.default_rng(7)


@pytest.fixture(scope="module")
def arm2():
    return load(EXAMPLES / "arm2.toml")


@pytest.fixture(scope="module")
def arm3():
    return load(EXAMPLES / "arm3.toml")


def _points(s, m=20):
    lo, hi = s.ranges["q"].T, s.ranges["qd"].T
    return [(RNG.uniform(lo[0], lo[1]), RNG.uniform(hi[0], hi[1])) for _ in range(m)]


# ------------------------------------------------------------ n = 1: the scalar spec, bit for bit
def _duffing_vector_text():
    """duffing.toml rewritten in the vector form with one coordinate named x."""
    text = (EXAMPLES / "duffing.toml").read_text()
    for old, new in (('name = "Duffing"\n', 'name = "Duffing"\nq = ["x"]\n'),
                     ('f = "-delta*qd - alpha*q - beta*q**3"', 'f = ["-delta*qd_x - alpha*x - beta*x**3"]'),
                     ('f = "-delta_hat*qd - alpha_hat*q - beta_hat*q**3"',
                      'f = ["-delta_hat*qd_x - alpha_hat*x - beta_hat*x**3"]'),
                     ('b = "1"', 'B = [["1"]]'), ('d = "gamma*cos(omega*t)"', 'd = ["gamma*cos(omega*t)"]'),
                     ("q = [-2.0, 2.0]", "q = [[-2.0, 2.0]]"), ("q0 = -0.5", "q0 = [-0.5]")):
        assert old in text, old
        text = text.replace(old, new)
    return text


def test_a_one_coordinate_vector_spec_is_the_scalar_spec_bit_for_bit(tmp_path):
    scalar = load(EXAMPLES / "duffing.toml")
    path = tmp_path / "duffing.toml"  # the same file name: the generated C names it
    path.write_text(_duffing_vector_text())
    vector = load(path)
    assert vector.n == 1 and vector.coordinates == ("x",)
    for name in ("f", "b", "d", "f_hat", "b_hat"):
        assert getattr(vector, name) == getattr(scalar, name), name
    for name in ("q_range", "qd_range", "u_range", "actuator", "units", "reference", "initial", "controller",
                 "parameters", "model_parameters"):
        assert getattr(vector, name) == getattr(scalar, name), name
    assert codegen.plant_dynamics_c(vector) == codegen.plant_dynamics_c(scalar)
    assert codegen.plant_model_c(vector) == codegen.plant_model_c(scalar)
    for q, qd in _points(scalar, 50):
        t = RNG.uniform(0, 10)
        for a, b in zip(vector.plant_numeric(t, q, qd), scalar.plant_numeric(t, q, qd)):
            assert np.array_equal(a, b)
        for a, b in zip(vector.model_jacobians(q, qd, [3.0]), scalar.model_jacobians(q, qd, [3.0])):
            assert np.array_equal(a, b)
        # and the scalar spec's numbers are its expressions' (spec.evaluate, the checks' path)
        f, B, d = scalar.plant_numeric(t, q, qd)
        assert f[0] == spec.evaluate(scalar.f, scalar.values("plant"), q[0], qd[0], t)
        assert d[0] == spec.evaluate(scalar.d, scalar.values("plant"), q[0], qd[0], t)


PENDULUM_MANIPULATOR = """
name = "Pendulum"
q = ["theta"]
[parameters]
m = 1.0
l = 0.5
c = 0.05
g = 9.81
[plant]
M = [["m*l**2"]]
c = ["c*qd_theta"]
g = ["m*g*l*sin(theta)"]
[model]
M = [["m_hat*l_hat**2"]]
g = ["m_hat*g_hat*l_hat*sin(theta)"]
[model.parameters]
m_hat = 1.1
l_hat = 0.5
g_hat = 9.81
[operating_range]
q = [-1.0, 1.0]
qd = [-3.0, 3.0]
u = [-20.0, 20.0]
"""


def test_a_one_coordinate_manipulator_is_the_pendulum_of_the_scalar_spec(tmp_path):
    path = tmp_path / "pendulum.toml"
    path.write_text(PENDULUM_MANIPULATOR)
    s = load(path)
    scalar = load(ROOT / "tests" / "plants" / "pendulum.toml")
    assert s.forms["plant"].kind == "manipulator"
    for q, qd in _points(scalar, 30):
        u = RNG.uniform(-20, 20, 1)
        for a, b in zip(s.plant_numeric(0.0, q, qd), scalar.plant_numeric(0.0, q, qd)):
            np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-14)
        for a, b in zip(s.model_jacobians(q, qd, u), scalar.model_jacobians(q, qd, u)):
            np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-14)
        # by hand: f = -(g/l) sin q - c q̇/(m l²), b = 1/(m l²)
        f, B, d = s.plant_numeric(0.0, q, qd)
        assert math.isclose(f[0], -(9.81 / 0.5) * math.sin(q[0]) - 0.05 * qd[0] / 0.25, rel_tol=1e-14, abs_tol=1e-14)
        assert math.isclose(B[0, 0], 4.0, rel_tol=1e-15) and d[0] == 0.0


# ------------------------------------------------------------ the 2-link arm, worked out here
def _slotine_li(q2, arm):
    """H(q2), h(q2) of Slotine & Li's arm with a load, from the textbook formulas."""
    m1, l1, me, de, I1, lc1, Ie, lce = arm
    a1 = I1 + m1 * lc1 ** 2 + Ie + me * lce ** 2 + me * l1 ** 2
    a2 = Ie + me * lce ** 2
    a3, a4 = me * l1 * lce * math.cos(de), me * l1 * lce * math.sin(de)
    H12 = a2 + a3 * math.cos(q2) + a4 * math.sin(q2)
    H = np.array([[a1 + 2 * a3 * math.cos(q2) + 2 * a4 * math.sin(q2), H12], [H12, a2]])
    return H, a3 * math.sin(q2) - a4 * math.cos(q2)


ARM = (1.0, 1.0, 2.0, math.radians(30), 0.12, 0.5, 0.25, 0.6)
ARM_HAT = (1.0, 1.0, 2.4, math.radians(30), 0.144, 0.5, 0.25, 0.6)


def test_arm2_plant_and_model_are_slotine_and_lis_arm(arm2):
    for q, qd in _points(arm2):
        H, h = _slotine_li(q[1], ARM)
        C = np.array([[-h * qd[1], -h * (qd[0] + qd[1])], [h * qd[0], 0.0]])
        f, B, d = arm2.plant_numeric(0.3, q, qd)
        np.testing.assert_allclose(B, np.linalg.inv(H), rtol=1e-12)
        np.testing.assert_allclose(f, -np.linalg.solve(H, C @ qd), rtol=1e-10, atol=1e-13)
        np.testing.assert_allclose(d, [0.5, 0.5], rtol=1e-12)
        H_hat, h_hat = _slotine_li(q[1], ARM_HAT)
        f_hat, B_hat = arm2.model_numeric(q, qd)
        c_hat = np.array([-h_hat * (2 * qd[0] * qd[1] + qd[1] ** 2), h_hat * qd[0] ** 2])
        np.testing.assert_allclose(B_hat, np.linalg.inv(H_hat), rtol=1e-12)
        np.testing.assert_allclose(f_hat, -np.linalg.solve(H_hat, c_hat), rtol=1e-10, atol=1e-13)


@pytest.mark.parametrize("example", ["arm2", "arm3"])
def test_model_jacobians_match_central_differences(example, request):
    s = request.getfixturevalue(example)
    n = s.n

    def F(q, qd, u):
        f, B = s.model_numeric(q, qd)
        return f + B @ u

    for q, qd in _points(s, 10):
        u = RNG.uniform(-20, 20, n)
        dq, dqd = s.model_jacobians(q, qd, u)
        for j in range(n):
            e = np.eye(n)[j] * 1e-6
            np.testing.assert_allclose(dq[:, j], (F(q + e, qd, u) - F(q - e, qd, u)) / 2e-6, rtol=1e-6, atol=1e-7)
            np.testing.assert_allclose(dqd[:, j], (F(q, qd + e, u) - F(q, qd - e, u)) / 2e-6, rtol=1e-6, atol=1e-7)


def test_the_numeric_api_is_sympys_evaluation(arm3):
    """plant_numeric = A⁻¹(f, B, d) of the forms, evaluated entry by entry with sympy's evalf."""
    qs, qds = spec.state_symbols(3)
    form = arm3.forms["plant"]
    for q, qd in _points(arm3, 3):
        at = arm3.values("plant") | dict(zip(qs, q)) | dict(zip(qds, qd)) | {spec.T: 0.7}
        A = np.array(form.A.evalf(30, subs=at), dtype=float)
        rhs = np.array((form.f).evalf(30, subs=at), dtype=float).ravel()
        d = np.array(form.d.evalf(30, subs=at), dtype=float).ravel()
        f, B, dd = arm3.plant_numeric(0.7, q, qd)
        np.testing.assert_allclose(f, np.linalg.solve(A, rhs), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(B, np.linalg.inv(A), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(dd, np.linalg.solve(A, d), rtol=1e-12, atol=1e-12)


def test_the_spec_api_of_contract_section_5(arm2, arm3):
    assert (arm2.n, arm2.coordinates) == (2, ("shoulder", "elbow"))
    assert arm3.coordinates == ("shoulder", "elbow", "wrist")
    assert arm2.ranges["q"].shape == (2, 2) and arm2.ranges["u"].shape == (2, 2)
    assert arm2.ranges["q"].tolist() == [[-0.5, 1.0], [-0.5, 0.8]] and arm2.ranges["qd"].tolist() == [[-2, 2]] * 2
    assert arm2.actuator_limits.tolist() == [[-40.0, 40.0]] * 2
    assert arm2.gains["c2"].tolist() == [10.0, 10.0] and arm2.gains["k"].tolist() == [1e5, 1e5]
    assert set(arm2.gains) == {"c1", "c2", "k", "lambda", "P", "D", "m_p"}
    assert arm2.reference["amplitude"] == [0.25, 0.15] and arm2.reference["shape"] == ["sine", "sine"]
    assert arm2.initial == {"q0": [0.0, 0.0], "qd0": [0.0, 0.0]}
    assert arm2.coordinate_units == {"q": ["rad"] * 2, "qd": ["rad/s"] * 2, "u": ["N.m"] * 2}
    duffing = load(EXAMPLES / "duffing.toml")
    assert duffing.n == 1 and duffing.ranges["q"].tolist() == [[-2.0, 2.0]] and duffing.gains == {}


# ------------------------------------------------------------ the 3-link arm: a Lagrangian derivation
def test_arm3_is_the_lagrangian_of_a_three_link_arm(arm3):
    """M = ∂²T/∂q̇², C·q̇ = Ṁq̇ − ∂T/∂q, g = ∂V/∂q from the positions of the centres of mass,
    and C the Christoffel matrix of that M (Ṁ − 2C skew); M symmetric positive definite."""
    th = sympy.symbols("th1:4", real=True)
    w = sympy.symbols("w1:4", real=True)
    v = arm3.values("plant")
    P = {k.name: val for k, val in v.items()}
    absolute = [th[0], th[0] + th[1], th[0] + th[1] + th[2]]
    rates = [w[0], w[0] + w[1], w[0] + w[1] + w[2]]
    lengths, centres = [P["l1"], P["l2"]], [P["lc1"], P["lc2"], P["lc3"]]
    masses, inertias = [P["m1"], P["m2"], P["m3"]], [P["I1"], P["I2"], P["I3"]]
    T, V = 0, 0
    for i in range(3):
        x = sum(lengths[k] * sympy.cos(absolute[k]) for k in range(i)) + centres[i] * sympy.cos(absolute[i])
        y = sum(lengths[k] * sympy.sin(absolute[k]) for k in range(i)) + centres[i] * sympy.sin(absolute[i])
        xd = sum(sympy.diff(x, th[k]) * w[k] for k in range(3))
        yd = sum(sympy.diff(y, th[k]) * w[k] for k in range(3))
        T += masses[i] * (xd ** 2 + yd ** 2) / 2 + inertias[i] * rates[i] ** 2 / 2
        V += masses[i] * P["g"] * y
    M = sympy.hessian(T, w)
    Mdot = sum((sympy.diff(M, th[k]) * w[k] for k in range(3)), sympy.zeros(3, 3))
    cq = Mdot * sympy.Matrix(w) - sympy.Matrix([sympy.diff(T, t) for t in th])
    g = sympy.Matrix([sympy.diff(V, t) for t in th])
    qs, qds = spec.state_symbols(3)
    form = arm3.forms["plant"]
    # the spec's C as written (plant.C[k,j]), over the derivation's symbols; and the Christoffel matrix
    names = {c: th[i] for i, c in enumerate(arm3.coordinates)} | {f"qd_{c}": w[i] for i, c in enumerate(arm3.coordinates)}
    names |= {k: sympy.Float(val) for k, val in P.items()}
    C_spec = sympy.Matrix(3, 3, lambda k, j: expressions.parse(arm3.texts[f"plant.C[{k + 1},{j + 1}]"], names))
    christoffel = sympy.Matrix(3, 3, lambda k, j: sum(
        (sympy.diff(M[k, j], th[i]) + sympy.diff(M[k, i], th[j]) - sympy.diff(M[i, j], th[k])) * w[i] / 2
        for i in range(3)))
    for q, qd in _points(arm3, 5):
        mine = dict(zip(qs, q)) | dict(zip(qds, qd)) | v
        theirs = dict(zip(th, q)) | dict(zip(w, qd))
        M_spec = np.array(form.A.evalf(subs=mine), float)
        np.testing.assert_allclose(M_spec, np.array(M.evalf(subs=theirs), float), rtol=1e-12, atol=1e-14)
        assert np.array_equal(M_spec, M_spec.T) and np.linalg.eigvalsh(M_spec).min() > 0
        minus_cg = np.array(form.f.evalf(subs=mine), float).ravel()
        np.testing.assert_allclose(-minus_cg, np.array((cq + g).evalf(subs=theirs), float).ravel(), rtol=1e-11,
                                   atol=1e-12)
        np.testing.assert_allclose(-minus_cg - np.array(g.evalf(subs=theirs), float).ravel(),
                                   np.array(cq.evalf(subs=theirs), float).ravel(), rtol=1e-10, atol=1e-12)
        C = np.array(C_spec.evalf(subs=theirs), float)
        np.testing.assert_allclose(C, np.array(christoffel.evalf(subs=theirs), float), rtol=1e-11, atol=1e-12)
        Md = np.array(Mdot.evalf(subs=theirs), float)
        np.testing.assert_allclose(Md - 2 * C, -(Md - 2 * C).T, atol=1e-12)


# ------------------------------------------------------------ bad input: exit 2 naming the entry
TWIN = """
name = "Twin"
q = ["x", "y"]
[parameters]
a = 1.0
[plant]
f = ["-a*x", "-a*y - qd_y"]
B = [["1", "0"], ["0", "1"]]
[model]
f = ["-a_hat*x", "-a_hat*y"]
B = [["1", "0"], ["0", "1"]]
[model.parameters]
a_hat = 1.2
[operating_range]
q = [-1.0, 1.0]
qd = [-2.0, 2.0]
"""


def _twin(old=None, new=None):
    text = TWIN if old is None else TWIN.replace(old, new, 1)
    assert old is None or text != TWIN, old
    return text


BAD = [
    ('f = ["-a*x", "-a*y - qd_y"]', 'f = ["-a*x"]', "plant.f: must be a list of 2 expressions"),
    ('B = [["1", "0"], ["0", "1"]]', 'B = [["1", "0", "0"], ["0", "1", "0"]]', "plant.B[1]: must be a row of 2"),
    ('B = [["1", "0"], ["0", "1"]]', 'B = [["1", "0"]]', "plant.B: must be a 2 x 2 matrix"),
    ('f = ["-a_hat*x", "-a_hat*y"]\nB = [["1", "0"], ["0", "1"]]', 'f = ["-a_hat*x", "-a_hat*y"]\nB = [["1", "0"], ["0", "x"]]',
     "model.B: B̂ is singular on the operating range"),
    ('B = [["1", "0"], ["0", "1"]]', 'B = [["1", "1"], ["1", "1"]]', "plant.B: B is singular"),
    ('q = ["x", "y"]', 'q = ["q", "y"]', "q[1]: 'q' is a reserved name"),
    ('q = ["x", "y"]', 'q = ["x", "u"]', "q[2]: 'u' is a reserved name"),
    ('q = ["x", "y"]', 'q = ["x", "qd_y"]', "q[2]: 'qd_y' is a reserved name"),
    ('q = ["x", "y"]', 'q = ["x", "x1"]', "q[2]: 'x1' is a reserved name"),
    ('q = ["x", "y"]', 'q = ["x", "q_1"]', "q[2]: 'q_1' is a reserved name"),
    ('q = ["x", "y"]', 'q = ["x", "x"]', "q: names a coordinate twice"),
    ('q = ["x", "y"]', 'q = ["x", "a"]', "q[2]: 'a' is also a parameter's name"),
    ('q = ["x", "y"]', 'q = []', "q: must be a list of coordinate names"),
    ("a = 1.0", "a = 1.0\nq_2 = 1.0", "parameters.q_2: is not a usable parameter name"),
    ('f = ["-a*x", "-a*y - qd_y"]', 'f = ["-a*x", "-a*z"]', "plant.f[2]: unknown symbol 'z'"),
    ('f = ["-a_hat*x", "-a_hat*y"]', 'f = ["-a_hat*x", "-a_hat*y*t"]', "model.f[2]: unknown symbol 't'"),
    ('f = ["-a*x", "-a*y - qd_y"]', 'f = ["-a*x", "-a*y - qd_y"]\nM = [["1", "0"], ["0", "1"]]',
     "plant.B: unknown key; allowed: C, M, c, d, g, outputs"),
    ("q = [-1.0, 1.0]", "q = [[-1.0, 1.0], [-1.0, 1.0], [-1.0, 1.0]]", "operating_range.q: must be [low, high] or a list of 2"),
    ("q = [-1.0, 1.0]", "q = [[-1.0, 1.0], [1.0, -1.0]]", "operating_range.q[2]: low 1 must be < high -1"),
    ("qd = [-2.0, 2.0]", "qd = [-2.0, 2.0]\nu = [[-5.0, 5.0]]", "operating_range.u: must be [low, high] or a list of 2"),
    ("qd = [-2.0, 2.0]", "qd = [-2.0, 2.0]\n[actuator]\nu_max = [1.0, 2.0, 3.0]",
     "actuator.u_max: must be a scalar or a list of 2 (one per coordinate), got 3 values"),
    ("qd = [-2.0, 2.0]", "qd = [-2.0, 2.0]\n[actuator]\nu_min = [0.0, 3.0]\nu_max = 2.0", "actuator.u_min[2]: 3 must be < "),
    ("qd = [-2.0, 2.0]", "qd = [-2.0, 2.0]\n[reference]\namplitude = [0.1, 0.2, 0.3]", "reference.amplitude: must be a scalar"),
    ("qd = [-2.0, 2.0]", "qd = [-2.0, 2.0]\n[controller]\nc1 = [1e4, nan]", "controller.c1[2]: must be a finite number"),
    ("qd = [-2.0, 2.0]", "qd = [-2.0, 2.0]\n[initial]\nq0 = [0.1]", "initial.q0: must be a scalar or a list of 2"),
    ("qd = [-2.0, 2.0]", "qd = [-2.0, 2.0]\n[units]\nq = [\"m\"]", "units.q: must be a scalar or a list of 2"),
]


@pytest.mark.parametrize("old,new,message", BAD, ids=[m[:40] for *_, m in BAD])
def test_a_bad_vector_spec_names_the_entry(tmp_path, old, new, message):
    path = tmp_path / "twin.toml"
    path.write_text(_twin(old, new))
    with pytest.raises(spec.SpecError) as err:
        load(path)
    text = str(err.value)
    assert text.startswith(f"{path}: ") and message in text and "\n" not in text, text


def test_the_good_twin_loads():
    """The base of the cases above is a valid spec (so each case fails for its own change)."""
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "twin.toml"
        path.write_text(_twin())
        assert load(path).n == 2


def test_manipulator_form_errors(tmp_path):
    text = (EXAMPLES / "arm2.toml").read_text()
    cases = [
        (re.sub(r'\nc = \[', '\nC = [["0", "0"], ["0", "0"]]\nc = [', text, count=1), "model.C: give the Coriolis"),
        (text.replace('"Ie_hat + me_hat*lce_hat**2"]]', '"Ie_hat + me_hat*lce_hat**2 + qd_elbow**2"]]'),
         "model.M: depends on a velocity"),
        (re.sub(r"\[model\]\nM = .*?\nc = ", '[model]\nM = [["1", "0"], ["0", "elbow"]]\nc = ', text, flags=re.S),
         # the grid of elbow: -0.5 + k·1.3/8, k = 3 the last before 0
         "model.M: M̂ is singular on the operating range: det M̂ reaches 0 or changes sign near q = [-0.5, -0.0125]"),
    ]
    for body, message in cases:
        assert body != text
        path = tmp_path / "arm.toml"
        path.write_text(body)
        with pytest.raises(spec.SpecError, match=re.escape(message)):
            load(path)


def test_controller_gains_per_joint_and_a_named_choice_for_all(tmp_path):
    path = tmp_path / "twin.toml"
    path.write_text(TWIN + '[controller]\nc1 = [1e4, 2e4]\nk = 5.0\nsurface = "literal"\n[reference]\nshape = "sine"\n'
                    'amplitude = [0.1, 0.2]\n')
    s = load(path)
    assert s.gains == {"c1": pytest.approx(np.array([1e4, 2e4])), "k": pytest.approx(np.array([5.0, 5.0]))}
    assert s.controller == {"c1": [1e4, 2e4], "k": [5.0, 5.0], "surface": "literal"}
    assert s.reference == {"shape": ["sine", "sine"], "amplitude": [0.1, 0.2]}
    one = tmp_path / "one.toml"
    one.write_text(TWIN.replace('q = ["x", "y"]', 'q = ["x"]').replace('["-a*x", "-a*y - qd_y"]', '["-a*x"]')
                   .replace('["-a_hat*x", "-a_hat*y"]', '["-a_hat*x"]').replace('[["1", "0"], ["0", "1"]]', '[["1"]]')
                   + '[controller]\nc1 = [1e4]\nsurface = "literal"\n')
    assert load(one).controller == {"c1": 1e4, "surface": "literal"}


def test_more_than_twelve_coordinates_is_refused(tmp_path):
    names = [f"j{i}" for i in range(MAX_COORDINATES + 1)]
    path = tmp_path / "big.toml"
    path.write_text(TWIN.replace('q = ["x", "y"]', f"q = {names!r}".replace("'", '"')))
    with pytest.raises(spec.SpecError, match=r"big\.toml: q: 13 coordinates: at most 12 are supported"):
        load(path)


def test_psmc_check_on_a_bad_vector_spec_exits_2_naming_the_entry(tmp_path, capsys):
    from psmc_cosim.cli import main

    path = tmp_path / "twin.toml"
    path.write_text(_twin('f = ["-a*x", "-a*y - qd_y"]', 'f = ["-a*x"]'))
    assert main(["check", "--c1", "1e4", "--c2", "10", "--plant", str(path), "--no-run"]) == 2
    err = capsys.readouterr().err
    assert "twin.toml: plant.f: must be a list of 2 expressions" in err and err.count("\n") == 1


# ------------------------------------------------------------ the generated C, compiled and run
def _stub(n, names):
    """plant_dynamics.h and plant_model.h of contract section 3 over a stub Instance."""
    vrs = "".join(f"#define VR_{name} {i}\n" for i, name in enumerate(names))
    common = (f"#include <math.h>\n#define N_DOF {n}\ntypedef struct {{ double v[{max(len(names), 1)}]; }} Instance;\n"
              f"#define V(name) (inst->v[VR_##name])\n{vrs}")
    plant = common + """typedef struct { double A[N_DOF * N_DOF]; double f[N_DOF]; double B[N_DOF * N_DOF];
    double d[N_DOF]; int A_identity; } PlantDynamics;
void plant_dynamics(const Instance *inst, double t, const double *q, const double *qd, PlantDynamics *out);
void plant_outputs(Instance *inst, double t, const double *q, const double *qd);
void plant_actuator(const double *u, double *applied);
int plant_validate(Instance *inst);
"""
    model = common + """typedef struct {
    double A[N_DOF * N_DOF], dA_dx1[N_DOF][N_DOF * N_DOF];
    double f[N_DOF], df_dx1[N_DOF * N_DOF], df_dx2[N_DOF * N_DOF];
    double b[N_DOF * N_DOF], db_dx1[N_DOF][N_DOF * N_DOF], db_dx2[N_DOF][N_DOF * N_DOF];
    int A_identity; } PlantModel;
void plant_model_eval(const Instance *inst, const double *x1, const double *x2, PlantModel *out);
void plant_model_actuator(const double *u, double *applied);
"""
    return plant, model


def _compile(s, tmp_path):
    names = [*s.parameters, *s.model_parameters, *(o.name for o in s.outputs)]
    plant_h, model_h = _stub(s.n, names)
    (tmp_path / "plant_dynamics.h").write_text(plant_h)
    (tmp_path / "plant_model.h").write_text(model_h)
    (tmp_path / "plant.c").write_text(codegen.plant_dynamics_c(s))
    (tmp_path / "model.c").write_text(codegen.plant_model_c(s))
    lib = tmp_path / f"{s.name}.so"
    cmd = [sys.executable, "-m", "ziglang", "cc", "-std=c99", "-O0", "-shared", "-fPIC", "-ffp-contract=off",
           "-Wall", "-Wextra", "-Werror", f"-I{tmp_path}", "-o", str(lib), str(tmp_path / "plant.c"),
           str(tmp_path / "model.c"), "-lm"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return ctypes.CDLL(str(lib)), names


@pytest.mark.parametrize("example", ["duffing.toml", "arm2.toml"])
def test_generated_c_compiles_and_computes_the_forms(example, tmp_path):
    """n = 1 and n = 2: the C of contract section 3 under -Wall -Wextra -Werror, its A, f, B, d
    and Â, f̂, B̂ and partials equal to the numeric API's (A solved out here with numpy)."""
    s = load(EXAMPLES / example)
    lib, names = _compile(s, tmp_path)
    n = s.n
    values = {**{k: p.value for k, p in s.parameters.items()}, **{k: p.value for k, p in s.model_parameters.items()}}
    inst = (ctypes.c_double * max(len(names), 1))(*[values.get(k, 0.0) for k in names])
    Vec, Mat = ctypes.c_double * n, ctypes.c_double * (n * n)

    class Dyn(ctypes.Structure):
        _fields_ = [("A", Mat), ("f", Vec), ("B", Mat), ("d", Vec), ("A_identity", ctypes.c_int)]

    class Model(ctypes.Structure):
        _fields_ = [("A", Mat), ("dA_dx1", Mat * n), ("f", Vec), ("df_dx1", Mat), ("df_dx2", Mat), ("b", Mat),
                    ("db_dx1", Mat * n), ("db_dx2", Mat * n), ("A_identity", ctypes.c_int)]

    for q, qd in _points(s, 10):
        t = 0.4
        out = Dyn()
        lib.plant_dynamics(inst, ctypes.c_double(t), Vec(*q), Vec(*qd), ctypes.byref(out))
        A, B = np.array(out.A).reshape(n, n), np.array(out.B).reshape(n, n)
        f, Bs, d = s.plant_numeric(t, q, qd)
        assert out.A_identity == (s.forms["plant"].A is None)
        np.testing.assert_allclose(np.linalg.solve(A, np.array(out.f)), f, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(np.linalg.solve(A, B), Bs, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(np.linalg.solve(A, np.array(out.d)), d, rtol=1e-12, atol=1e-14)
        m = Model()
        lib.plant_model_eval(inst, Vec(*q), Vec(*qd), ctypes.byref(m))
        A, b, fh = np.array(m.A).reshape(n, n), np.array(m.b).reshape(n, n), np.array(m.f)
        f_hat, B_hat = s.model_numeric(q, qd)
        np.testing.assert_allclose(np.linalg.solve(A, fh), f_hat, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(np.linalg.solve(A, b), B_hat, rtol=1e-12, atol=1e-14)
        # the partials assemble to the API's Jacobians: ∂F/∂x_j = Â⁻¹(∂f̂/∂x_j + ∂B̂/∂x_j u − ∂Â/∂x_j F)
        u = RNG.uniform(-5, 5, n)
        F = np.linalg.solve(A, fh + b @ u)
        dA = [np.array(m.dA_dx1[j]).reshape(n, n) for j in range(n)]
        db1 = [np.array(m.db_dx1[j]).reshape(n, n) for j in range(n)]
        db2 = [np.array(m.db_dx2[j]).reshape(n, n) for j in range(n)]
        J1 = np.array(m.df_dx1).reshape(n, n) + np.stack([db1[j] @ u - dA[j] @ F for j in range(n)], axis=1)
        J2 = np.array(m.df_dx2).reshape(n, n) + np.stack([db2[j] @ u for j in range(n)], axis=1)
        dq, dqd = s.model_jacobians(q, qd, u)
        np.testing.assert_allclose(np.linalg.solve(A, J1), dq, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(np.linalg.solve(A, J2), dqd, rtol=1e-10, atol=1e-12)
    lo, hi = s.actuator_limits.T
    u = np.where(np.isfinite(hi), hi + 1.0, 7.0)
    applied = Vec()
    lib.plant_actuator(Vec(*u), applied)
    assert list(applied) == [h if math.isfinite(h) else 7.0 for h in hi]


def test_generated_c_of_three_coordinates_compiles(arm3, tmp_path):
    _compile(arm3, tmp_path)
