"""Plant specs: safe parsing, derived partials, clear errors naming the file and the key; one
model (`PlantSpec`) for every form."""
import hashlib
import re
from pathlib import Path

import numpy as np
import pytest
import sympy

from psmc_cosim.plants import expressions, spec, symbols
from psmc_cosim.plants import load as load_module
from psmc_cosim.plants.dynamics import Expressions
from psmc_cosim.plants.expressions import ExpressionError
from psmc_cosim.plants.load import load
from psmc_cosim.plants.reader import SpecReader
from psmc_cosim.plants.scalar import ScalarReader
from psmc_cosim.plants.urdf_spec import UrdfReader
from psmc_cosim.plants.vector import VectorReader

ALL_EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples" / "plants").glob("*.toml"))
VECTOR = {"arm2", "arm3"}  # in vector form (named coordinates): tests/test_vector_spec.py
EXAMPLES = [p for p in ALL_EXAMPLES if p.stem not in VECTOR]


def test_every_example_is_there():
    assert {p.stem for p in EXAMPLES} >= {"underwater", "maglev", "duffing"}
    assert {p.stem for p in ALL_EXAMPLES} >= VECTOR
    assert all(load(p).n == 2 + (p.stem == "arm3") for p in ALL_EXAMPLES if p.stem in VECTOR)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_a_scalar_spec_is_the_n_1_case_of_the_vector_api(path):
    """n, coordinates, ranges, actuator limits and the numeric API of contract section 5 for a
    scalar spec: its own ranges and expressions, evaluated with spec.evaluate here."""
    s = load(path)
    assert (s.n, s.coordinates) == (1, ("q",))
    assert s.ranges["q"].tolist() == [list(s.q_range)] and s.ranges["qd"].tolist() == [list(s.qd_range)]
    assert s.actuator_limits.tolist() == [list(s.actuator)]
    rng = np.random.default_rng(3)
    pv, mv = s.values("plant"), s.values("model")
    p = spec.model_partials(s)
    for q, qd, t, u in zip(rng.uniform(*s.q_range, 20), rng.uniform(*s.qd_range, 20), rng.uniform(0, 10, 20),
                           rng.uniform(-5, 5, 20)):
        f, B, d = s.plant_numeric(t, [q], [qd])
        assert (f.shape, B.shape, d.shape) == ((1,), (1, 1), (1,))
        assert f[0] == spec.evaluate(s.f, pv, q, qd, t) and B[0, 0] == spec.evaluate(s.b, pv, q, qd, t)
        assert d[0] == spec.evaluate(s.d, pv, q, qd, t)
        f_hat, B_hat = s.model_numeric([q], [qd])
        assert f_hat[0] == spec.evaluate(s.f_hat, mv, q, qd) and B_hat[0, 0] == spec.evaluate(s.b_hat, mv, q, qd)
        dq, dqd = s.model_jacobians([q], [qd], [u])
        assert dq[0, 0] == spec.evaluate(p["df_dx1"], mv, q, qd) + spec.evaluate(p["db_dx1"], mv, q, qd) * u
        assert dqd[0, 0] == spec.evaluate(p["df_dx2"], mv, q, qd) + spec.evaluate(p["db_dx2"], mv, q, qd) * u


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_partials_match_central_differences_on_the_operating_range(path):
    s = load(path)
    rng = np.random.default_rng(1)
    q = rng.uniform(*s.q_range, 1000)
    qd = rng.uniform(*s.qd_range, 1000)
    hq, hqd = 1e-5 * np.diff(s.q_range)[0], 1e-5 * np.diff(s.qd_range)[0]
    values = s.values("model")
    partials = spec.model_partials(s)
    for name, expr in (("f", s.f_hat), ("b", s.b_hat)):
        def at(x1, x2, e=expr):
            return spec.evaluate(e, values, x1, x2)
        for var, fd in ((1, (at(q + hq, qd) - at(q - hq, qd)) / (2 * hq)),
                        (2, (at(q, qd + hqd) - at(q, qd - hqd)) / (2 * hqd))):
            exact = spec.evaluate(partials[f"d{name}_dx{var}"], values, q, qd)
            scale = max(np.max(np.abs(exact)), np.max(np.abs(at(q, qd))), 1e-300)
            np.testing.assert_allclose(fd, exact, rtol=1e-7, atol=1e-7 * scale,
                                       err_msg=f"{path.stem}: d{name}hat/dx{var}")


MALICIOUS = [
    "__import__('os').system('touch PWNED')",
    "q.__class__.__bases__[0].__subclasses__()",
    "(lambda: __import__('os'))()",
    "eval('1')",
    "open('/etc/passwd')",
    "q**10**10",
    "(q**60)**60",
    "9**99999",
    "[c for c in 'ab']",
    "q if q else 1",
    "'text'",
    "sin(q, key=1)",
]


@pytest.mark.parametrize("text", MALICIOUS)
def test_malicious_expressions_are_refused_before_sympy_sees_them(text, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)

    def must_not_run(*args):
        raise AssertionError("the syntax tree reached sympy")

    monkeypatch.setattr(expressions, "_build", must_not_run)
    with pytest.raises(ExpressionError):
        expressions.parse(text, {"q": spec.Q})
    assert list(tmp_path.iterdir()) == []


def test_a_malicious_spec_file_is_refused_and_runs_nothing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_text(_duffing_with("plant.f", "__import__('os').system('touch PWNED')"))
    with pytest.raises(spec.SpecError, match=r"bad\.toml: plant\.f: calling attribute access is not allowed"):
        load(bad)
    assert not (tmp_path / "PWNED").exists()


def _duffing_with(key, value):
    """duffing.toml with ``key`` ("table.name") removed, then, unless ``value`` is None, set to
    ``value`` (TOML text of a table or list, or an expression string) right after the table's header."""
    table, _, name = key.rpartition(".")
    current, out = "", []
    for line in EXAMPLES_BY_NAME["duffing"].read_text().splitlines():
        header = re.match(r"^\[(.+)\]$", line.strip())
        current = header.group(1) if header else current
        if current == table and re.match(rf"^{re.escape(name)}\s*=", line):
            continue
        out.append(line)
        if header and current == table and value is not None:
            out.append(f"{name} = {value if value.startswith(('{', '[')) else repr_toml(value)}")
    return "\n".join(out) + "\n"


def repr_toml(value):
    return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'


EXAMPLES_BY_NAME = {p.stem: p for p in EXAMPLES}


BAD = [
    ("plant.f", "-delta*qd - alpha*q - beta*q**", "plant.f: syntax error"),
    ("plant.f", "-delta*qd - x*q", "plant.f: unknown symbol 'x'"),
    ("plant.f", "-delta*qd - alpha*q - beta*q**3 - m_hat", "plant.f: unknown symbol 'm_hat'"),
    ("plant.f", "-delta*qd - gamma(q)", "plant.f: function 'gamma' is not allowed"),
    ("plant.f", "-delta*qd - q.real", "plant.f: attribute access is not allowed"),
    ("plant.b", None, "plant.b: missing"),
    ("model.f", "-delta_hat*qd - sin(t)", "model.f: unknown symbol 't'"),
    ("model.b", "q", "model.b: b̂ reaches 0"),
    ("model.b", "1/q", "model.b: not finite"),
    ("parameters.delta", "{ unit = \"1/s\" }", "parameters.delta.value: missing"),
    ("parameters.delta", "{ value = nan }", "parameters.delta.value: must be a finite number"),
    ("parameters.delta", "{ value = inf }", "parameters.delta.value: must be a finite number"),
    ("parameters.delta", "{ value = -1, min = 0 }", "parameters.delta.value: -1 is outside its range"),
    ("parameters.q0", "{ value = 1 }", "parameters.q0: is not a usable parameter name"),
    ("model.parameters.lambda", "{ value = 1 }", "model.parameters.lambda: is not a usable parameter name"),
    ("operating_range.q", "[1, -1]", "operating_range.q: low 1 must be < high -1"),
    ("operating_range.qd", None, "operating_range.qd: must be [low, high]"),
]


@pytest.mark.parametrize("key,value,message", BAD, ids=[f"{k}={v}"[:40] for k, v, _ in BAD])
def test_a_bad_spec_names_the_file_the_key_and_the_problem(tmp_path, key, value, message):
    path = tmp_path / "plant.toml"
    path.write_text(_duffing_with(key, value))
    with pytest.raises(spec.SpecError) as err:
        load(path)
    text = str(err.value)
    assert text.startswith(f"{path}: ") and message in text, text
    assert "\n" not in text


def test_a_missing_or_unreadable_spec_is_one_line_naming_the_file(tmp_path):
    with pytest.raises(spec.SpecError, match=r"^cannot read the plant spec .*nosuch\.toml: no such file$"):
        load(tmp_path / "nosuch.toml")
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"name = \"\xff\"\n")
    with pytest.raises(spec.SpecError, match=r"^cannot read the plant spec .*binary\.toml: not UTF-8 text"):
        load(binary)


def test_toml_syntax_error_names_the_file(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("name = \n")
    with pytest.raises(spec.SpecError, match=r"broken\.toml: TOML syntax error"):
        load(path)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_check_plant_reports_the_plant_conditions(path, capsys):
    import json

    from psmc_cosim.cli import main

    assert main(["check", "--c1", "1e4", "--c2", "10", "--plant", str(path), "--json", "--no-run"]) == 0
    conditions = {c["key"]: c for c in json.loads(capsys.readouterr().out)["plant_conditions"]}
    assert all(c["holds"] and c["status"] == "proved" for c in conditions.values()), conditions
    reaching = conditions["reaching"]   # its value: the proved upper bound of W/k, k the PSMC's 1e5
    assert 0 < reaching["value"] < 1
    # a switching gain far below the proved bound of W (1e-3 of it) fails at a point: exit 1
    k = reaching["value"] * 1e5 * 1e-3
    assert main(["check", "--c1", "1e4", "--c2", "10", "--plant", str(path), "--k", f"{k:g}", "--no-run"]) == 1
    out = capsys.readouterr().out
    assert "FAILS" in out and "reaching" in out.split("FAILS", 1)[1].splitlines()[0]


# ---------------------------------------------------------------- one model of a plant
EXAMPLE_DIR = ALL_EXAMPLES[0].parent


def test_element_is_the_one_name_of_coordinate_i():
    """q for one coordinate, q[2] / q_2 (0-based i = 1) for several: FMI 2 and C styles."""
    assert symbols.element("q", 0, 1) == "q" and symbols.element("k", 0, 1, "c") == "k"
    assert symbols.element("q", 1, 3) == "q[2]" and symbols.element("x1", 2, 3, "c") == "x1_3"
    assert symbols.elements("u", 2, "c") == ["u_1", "u_2"] and symbols.elements("c1", 1) == ["c1"]
    assert symbols.label(0, ("q",)) == "q" and symbols.label(1, ("shoulder", "elbow")) == "q[2] (elbow)"
    assert symbols.state_symbols(1) == ((spec.Q,), (spec.QD,))
    assert [s.name for s in symbols.state_symbols(2)[1]] == ["qd_1", "qd_2"]


def test_load_picks_the_reader_of_the_form():
    assert load_module.reader_for({"plant": {"urdf": "arm.urdf"}, "q": ["a"]}) is UrdfReader
    assert load_module.reader_for({"q": ["a", "b"], "plant": {"f": ["0", "0"]}}) is VectorReader
    assert load_module.reader_for({"plant": {"f": "0"}}) is ScalarReader
    assert all(issubclass(r, SpecReader) for r in (UrdfReader, VectorReader, ScalarReader))


def test_a_scalar_and_a_vector_spec_are_one_type_whose_dynamics_is_a_strategy():
    maglev, arm2 = load(EXAMPLE_DIR / "maglev.toml"), load(EXAMPLE_DIR / "arm2.toml")
    assert type(maglev) is type(arm2) is spec.PlantSpec
    assert isinstance(maglev.dynamics, Expressions) and isinstance(arm2.dynamics, Expressions)
    assert maglev.n == 1 and maglev.coordinates == ("q",) and arm2.n == 2
    assert maglev.units == {"q": ["m"], "qd": ["m/s"], "u": ["A2"]} and maglev.coordinate_units is maglev.units
    assert maglev.sample_time is None and maglev.gains == {}
    # the scalar accessors read the one-coordinate form (maglev.toml: q in [0.005, 0.028], u in [0, 10])
    assert maglev.q_range == (0.005, 0.028) and maglev.qd_range == (-0.5, 0.5) and maglev.u_range == (0.0, 10.0)
    assert maglev.actuator == (0.0, 10.0) and maglev.limited
    assert maglev.b == maglev.forms["plant"].B[0, 0] and maglev.f_hat == maglev.forms["model"].f[0]
    k_m, m, q_m = sympy.symbols("k_m m q_m", real=True)
    assert sympy.simplify(maglev.b - k_m / (m * (q_m - spec.Q) ** 2)) == 0
    # ... and are None for several coordinates
    assert arm2.f is None and arm2.b_hat is None and arm2.q_range is None and arm2.actuator is None


def test_with_scalars_rebuilds_the_one_coordinate_dynamics():
    maglev = load(EXAMPLE_DIR / "maglev.toml")
    twice = maglev.with_scalars(b_hat=2 * maglev.b_hat)
    assert twice.forms["model"].B[0, 0] == 2 * maglev.b_hat and twice.b == maglev.b and twice.f_hat == maglev.f_hat
    q, qd = np.array([0.01]), np.array([0.1])
    once_b, twice_b = maglev.model_numeric(q, qd)[1], twice.model_numeric(q, qd)[1]
    assert twice_b[0, 0] == pytest.approx(2 * once_b[0, 0], rel=1e-12)
    # b̂ = k̂ / (m̂ (q̂m - q)²) at q = 0.01 with maglev.toml's estimates
    assert once_b[0, 0] == pytest.approx(6.0e-5 / (0.07 * (0.03 - 0.01) ** 2))


def test_the_digest_covers_the_spec_and_nothing_else_for_expressions():
    maglev = load(EXAMPLE_DIR / "maglev.toml")
    assert maglev.dynamics.files() == ()
    assert maglev.digest() == hashlib.sha256((EXAMPLE_DIR / "maglev.toml").read_bytes()).hexdigest()
