"""Spec input that used to pass and must not: an asymmetric mass matrix, a [controller] gain
outside the PSMC's declared range, a model singular inside the operating range between the
points the sample check looks at. Each is exit 2 from psmc check and psmc simulate with one
line naming the file and the entry; specs that are fine still load, without a warning."""
import math
import re
from pathlib import Path

import numpy as np
import pytest
import sympy

from psmc_cosim.cli import main
from psmc_cosim.plants import range_checks, range_proofs, spec
from psmc_cosim.plants.load import load

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples" / "plants"
ARM2 = (EXAMPLES / "arm2.toml").read_text()
DUFFING = (EXAMPLES / "duffing.toml").read_text()


def _model_m(rows, text=ARM2):
    """arm2.toml with the model's M replaced by ``rows`` (TOML)."""
    out = re.sub(r"\[model\]\nM = .*?\nc = ", f"[model]\nM = {rows}\nc = ", text, count=1, flags=re.S)
    assert out != text
    return out


def _plant_m(rows, text=ARM2):
    out = re.sub(r"\[plant\]\nM = .*?\nC = ", f"[plant]\nM = {rows}\nC = ", text, count=1, flags=re.S)
    assert out != text
    return out


def _refused(tmp_path, body, name="arm.toml"):
    path = tmp_path / name
    path.write_text(body)
    with pytest.raises(spec.SpecError) as err:
        load(path)
    text = str(err.value)
    assert text.startswith(f"{path}: ") and "\n" not in text, text
    return text


def _number(text, name):
    """The value printed as ``name = X`` in ``text``."""
    return float(re.search(rf"\b{re.escape(name)} = (-?[0-9.e+-]+)", text).group(1))


# ------------------------------------------------------------ symmetry of M and M̂
def test_an_asymmetric_model_mass_matrix_is_refused_with_the_entries_and_a_point(tmp_path):
    text = _refused(tmp_path, _model_m('[["2", "0.1*cos(elbow)"], ["0.1*sin(elbow)", "1"]]'))
    assert "model.M[1,2]: M̂ is not symmetric: model.M[1,2] and model.M[2,1] differ by" in text
    elbow, by = _number(text, "elbow"), float(re.search(r"differ by (-?[0-9.e+-]+)", text).group(1))
    assert -0.5 <= elbow <= 0.8                          # a point of the operating range
    assert by == pytest.approx(0.1 * (math.cos(elbow) - math.sin(elbow)), rel=1e-4)
    assert "shoulder" not in text                         # the entries depend on the elbow only


def test_an_asymmetric_plant_mass_matrix_is_refused(tmp_path):
    text = _refused(tmp_path, _plant_m('[["3", "me"], ["m1", "2"]]'))   # me = 2, m1 = 1: differ by 1
    assert "plant.M[1,2]: M is not symmetric: plant.M[1,2] and plant.M[2,1] differ by 1 " in text


def test_entries_equal_only_at_the_parameters_values_are_refused_as_written(tmp_path):
    # m1_hat = l1_hat = 1: the same number, not the same mass matrix for every parameter value
    text = _refused(tmp_path, _model_m('[["2", "0.1*m1_hat"], ["0.1*l1_hat", "1"]]'))
    assert "model.M[1,2]: M̂ is not symmetric" in text and "as written" in text


def test_entries_that_simplify_to_the_same_expression_are_symmetric(tmp_path):
    path = tmp_path / "arm.toml"
    path.write_text(_model_m('[["2", "0.1*cos(elbow)**2"], ["0.1*(1 - sin(elbow)**2)", "1"]]'))
    assert load(path).n == 2


# ------------------------------------------------------------ [controller] gains
GAINS = [
    ("k = 1e5", "k = [1e5, -5]", "controller.k[2]: must be a finite number >= 0, got -5"),
    ("D = 1.0", "D = 0.0", "controller.D: must be a finite number > 0, got 0"),
    ("P = 1e4", "P = [1e4, -1e4]", "controller.P[2]: must be a finite number > 0, got -10000"),
    ("m_p = 1.0", "m_p = [0.0, 1.0]", "controller.m_p[1]: must be a finite number > 0, got 0"),
    ("lambda = 1.0", "lambda = -0.5", "controller.lambda: must be a finite number >= 0, got -0.5"),
    ("k = 1e5", "k = [1e5, inf]", "controller.k[2]: must be a finite number"),
    ("k = 1e5", "k = nan", "controller.k: must be a finite number"),
    ("m_p = 1.0", "m_p = 1.0\nu_max = -3.0", "controller.u_max: must be a finite number >= 0, got -3"),
    ("m_p = 1.0", "m_p = 1.0\nsurface = 2", "controller.surface: must be a whole number in [0, 1], got 2"),
]


@pytest.mark.parametrize("old,new,message", GAINS, ids=[m[:30] for *_, m in GAINS])
def test_a_gain_outside_the_psmc_range_names_the_file_and_the_entry(tmp_path, old, new, message):
    assert old in ARM2
    assert message in _refused(tmp_path, ARM2.replace(old, new, 1))


def test_a_scalar_spec_gain_is_held_to_the_same_range(tmp_path):
    assert "controller.k: must be a finite number >= 0, got -1" in _refused(tmp_path, DUFFING + "[controller]\nk = -1\n")
    assert "controller.D: must be a finite number > 0, got 0" in _refused(tmp_path, DUFFING + "[controller]\nD = 0\n")


def test_gains_the_psmc_allows_still_load(tmp_path):
    """k = 0 and lambda = 0 are allowed (>= 0); c1, c2 have no declared bound (a negative c1 is a
    verdict of psmc check, not bad input); surface = 1 is a valid choice."""
    path = tmp_path / "arm.toml"
    path.write_text(ARM2.replace("k = 1e5", "k = 0.0\nsurface = 1").replace("lambda = 1.0", "lambda = 0.0")
                    .replace("c1 = 1e4", "c1 = [-1e4, 1e4]"))
    s = load(path)
    assert s.gains["k"].tolist() == [0.0, 0.0] and s.gains["c1"].tolist() == [-1e4, 1e4]


# ------------------------------------------------------------ singular inside the range
def test_a_model_singular_between_the_grid_points_is_refused_with_the_point(tmp_path):
    # det M̂ = (elbow − 0.1)² ≥ 0: 0 at elbow = 0.1, which is not on the 9-value grid of [-0.5, 0.8]
    grid = np.linspace(-0.5, 0.8, range_checks.GRID_2)
    assert np.min(np.abs(grid - 0.1)) > 0.01 and np.all((grid - 0.1) ** 2 > 1e-4)
    text = _refused(tmp_path, _model_m('[["1", "0"], ["0", "(elbow - 0.1)**2"]]'))
    assert "model.M: M̂ is singular inside the operating range: det M̂ <= " in text
    assert _number(text, "elbow") == pytest.approx(0.1, abs=1e-4)


def test_a_model_whose_determinant_dips_below_zero_between_grid_points_is_refused(tmp_path):
    # det M̂ = (elbow − 0.1)(elbow − 0.12) < 0 only on (0.1, 0.12), between the grid's 0.15 and -0.0125
    text = _refused(tmp_path, _model_m('[["1", "0"], ["0", "(elbow - 0.1)*(elbow - 0.12)"]]'))
    elbow = _number(text, "elbow")
    bound = float(re.search(r"det M̂ <= (-?[0-9.e+-]+)", text).group(1))
    assert 0.1 <= elbow <= 0.12 and (elbow - 0.1) * (elbow - 0.12) <= bound + 1e-12 and bound <= 1e-9


def test_a_plant_mass_matrix_singular_in_time_is_refused(tmp_path):
    # 1 + cos t on the sample's t = 0, 2.5, 5, 7.5, 10 is > 0.15; it is 0 at t = π and 3π
    assert all(1 + math.cos(t) > 0.15 for t in np.linspace(0, 10, 5))
    text = _refused(tmp_path, _plant_m('[["1", "0"], ["0", "1 + cos(t)"]]'))
    assert "plant.M: M is singular inside the operating range" in text
    t = _number(text, "t")
    assert min(abs(t - math.pi), abs(t - 3 * math.pi)) < 1e-3


def test_a_scalar_b_hat_zero_between_grid_points_is_refused(tmp_path):
    # b̂ = (q − 0.05)²: 0 at q = 0.05, between the 41-value grid's 0 and 0.1 of [-2, 2]
    body = DUFFING.replace('[model]\nf = "-delta_hat*qd - alpha_hat*q - beta_hat*q**3"\nb = "1"',
                           '[model]\nf = "-delta_hat*qd - alpha_hat*q - beta_hat*q**3"\nb = "(q - 0.05)**2"')
    assert body != DUFFING
    text = _refused(tmp_path, body)
    assert "model.b: b̂ is singular inside the operating range: b̂ <= " in text
    assert _number(text, "q") == pytest.approx(0.05, abs=1e-4) and "qd" not in text


def test_a_general_form_b_hat_singular_between_grid_points_is_refused(tmp_path):
    body = ARM2.replace("[model]\nM = ", "[model]\nB = [[\"1\", \"0\"], [\"0\", \"(qd_elbow - 0.3)**2\"]]\nf = [\"0\", \"0\"]\nXM = ")
    body = re.sub(r"\nXM = .*?\n\[model.parameters\]", "\n[model.parameters]", body, count=1, flags=re.S)
    text = _refused(tmp_path, body)
    assert "model.B: B̂ is singular inside the operating range" in text
    assert _number(text, "qd_elbow") == pytest.approx(0.3, abs=1e-4)


def test_a_model_singular_only_outside_the_range_loads(tmp_path, capsys):
    path = tmp_path / "arm.toml"
    path.write_text(_model_m('[["1", "0"], ["0", "elbow**2"]]').replace("q = [[-0.5, 1.0], [-0.5, 0.8]]",
                                                                        "q = [[-0.5, 1.0], [0.2, 0.8]]"))
    assert load(path).n == 2 and capsys.readouterr().err == ""


def test_not_proved_within_the_budget_is_a_warning_naming_the_gap(tmp_path, capsys, monkeypatch):
    """det M̂ = (elbow − 0.1)² + 1e-8 > 0 is fine, but close to 0: with a tiny budget neither shown."""
    path = tmp_path / "arm.toml"
    path.write_text(_model_m('[["1", "0"], ["0", "(elbow - 0.1)**2 + 1e-8"]]'))
    monkeypatch.setattr(range_proofs, "BUDGET", 1e-3)
    assert load(path).n == 2
    err = capsys.readouterr().err
    assert err.startswith(f"psmc: warning: {path}: model.M: M̂ not proved nonsingular on the operating range")
    assert "gap" in err and err.count("\n") == 1
    monkeypatch.setattr(range_proofs, "BUDGET", 2.0)
    assert load(path).n == 2 and capsys.readouterr().err == ""     # within the default budget: proved


@pytest.mark.parametrize("name", sorted(p.name for p in EXAMPLES.glob("*.toml")))
def test_the_shipped_examples_are_proved_nonsingular(name, capsys):
    s = load(EXAMPLES / name)
    assert capsys.readouterr().err == ""
    for side in ("model", "plant"):
        which = range_proofs.inverted(s, side)
        if which is not None:
            key, label, matrix = which
            assert range_proofs.nonsingular(matrix, range_proofs.axes(s, side), s.values(side), label).status == "proved"


# ------------------------------------------------------------ the proof itself, hand-worked cases
X, Y = sympy.symbols("x y", real=True)


def test_a_proved_bound_is_below_the_true_minimum():
    # det [[2 + cos x, 0], [0, 1 + y²]] = (2 + cos x)(1 + y²) ≥ (2 + cos 1)·1 on [-1, 1]²
    v = range_proofs.nonsingular(sympy.Matrix([[2 + sympy.cos(X), 0], [0, 1 + Y ** 2]]),
                                 [(X, "x", -1.0, 1.0), (Y, "y", -1.0, 1.0)], {}, "A")
    assert v.status == "proved"
    assert float(re.search(r">= (-?[0-9.e+-]+)", v.text).group(1)) <= 2 + math.cos(1.0)


def test_a_change_of_sign_fails_at_a_point_of_the_other_sign():
    # det [[x, 1], [1, 2]] = 2x − 1: positive at the centre x = 0.8, negative below 0.5
    v = range_proofs.nonsingular(sympy.Matrix([[X, 1], [1, 2]]), [(X, "x", 0.1, 1.5)], {}, "A")
    assert v.status == "fails" and 2 * v.point["x"] - 1 <= 0


def test_beyond_det_max_the_least_eigenvalue_and_the_gram_matrix_decide():
    n = range_proofs.DET_MAX + 1
    box = [(X, "x", -1.0, 1.0)]
    fine = sympy.diag(*([2 + sympy.sin(X)] + [1] * (n - 1)))
    assert range_proofs.nonsingular(fine, box, {}, "A").status == "proved"
    touching = sympy.diag(*([(X - 0.3) ** 2] + [1] * (n - 1)))
    v = range_proofs.nonsingular(touching, box, {}, "A")
    assert v.status == "fails" and v.point["x"] == pytest.approx(0.3, abs=1e-4)
    shear = sympy.eye(n)
    shear[0, 1] = 3 + X                                    # not symmetric, det = 1: σ_min > 0
    assert range_proofs.nonsingular(shear, box, {}, "A").status == "proved"
    shear[1, 1] = X - 0.25                                 # now det = x − 0.25 changes sign at 0.25
    assert range_proofs.nonsingular(shear, box, {}, "A").status == "fails"


# ------------------------------------------------------------ the CLI: exit 2, one line
CLI_CASES = [
    (_model_m('[["2", "0.1*cos(elbow)"], ["0.1*sin(elbow)", "1"]]'), "model.M[1,2]: M̂ is not symmetric"),
    (ARM2.replace("k = 1e5", "k = [1e5, -5]"), "controller.k[2]: must be a finite number >= 0, got -5"),
    (_model_m('[["1", "0"], ["0", "(elbow - 0.1)**2"]]'), "model.M: M̂ is singular inside the operating range"),
]


@pytest.mark.parametrize("body,message", CLI_CASES, ids=[m[:24] for _, m in CLI_CASES])
def test_check_and_simulate_exit_2_naming_the_file_and_the_entry(tmp_path, capsys, body, message):
    path = tmp_path / "arm.toml"
    path.write_text(body)
    for argv in (["check", "--plant", str(path), "--no-run"],
                 ["simulate", "sine", "--step", "1e-4", "--stop", "0.01", "--out", str(tmp_path / "x.csv"),
                  "--plant", str(path)]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert f"{path}: {message}" in err and err.count("\n") == 1, err
