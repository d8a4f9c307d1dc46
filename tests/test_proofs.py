"""verdicts.proved: each condition proved / fails at POINT / not proved, against hand-worked suprema.

The specs are written here (not the shipped arms). Each supremum below is worked out by hand:

* scalar S: q̈ = 1.5·q + 2·u (plant), q̈ = u (model), q ∈ [−1, 2], q̇ ∈ [−1, 1], u ∈ [−3, 3]:
  d = 1.5·q + u, J2 = −b̂·D = −D, so w = (c2 − D)·d and W = |c2 − D|·(1.5·2 + 3) = 9·6 = 54
  (c2 = 10, D = 1), at q = 2, u = 3; b/b̂ = 2; b̂ = 1.
* 2-DOF general G: f = (sin q1, q2), B = [[1, 0.5], [0, 1]]; f̂ = (−q̇2, 0), B̂ = I; q1 ∈ [−1, 1],
  q2 ∈ [−0.5, 0.5], q̇ ∈ [−1, 1]², u ∈ [−4, 4]²: d = (sin q1 + q̇2 + 0.5·u2, q2),
  A = C2 + J2 = [[9, −1], [0, 9]], w1 = 9·(sin q1 + q̇2 + 0.5·u2) − q2, w2 = 9·q2:
  W1 = 9·(sin 1 + 1 + 2) + 0.5 = 35.07324, W2 = 4.5; B·B̂⁻¹ = B (eigenvalues 1).
* 2-DOF manipulator K: M = diag(1, 2), M̂ = diag(1.25, 2.5), c = 0, u ∈ [−40, 40]²:
  w_i = (c2 − D/m̂_i)·(1/m_i − 1/m̂_i)·u_i, W = (9.2·0.2·40, 9.6·0.1·40) = (73.6, 38.4);
  λ_min(M) = 1, λ_min(M̂) = 1.25, cond(M̂) = 2.
* a narrow peak P: G with f = (2·exp(−((q1 − 0.37)/0.01)²), 0), f̂ = 0 and B = B̂: W1 = 9·2 = 18 at q1 = 0.37,
  between the sampled grid's q1 values (−1, −1/3, 1/3, 1), where the peak is below 1e-5.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

from psmc_cosim.cli import main
from psmc_cosim.plants.load import load
from psmc_cosim.verdicts import at_point, plant_conditions
from psmc_cosim.verdicts.proved import at_argument, prove_all

SCALAR = """name = "Lin"
description = "a hand-worked scalar"
[parameters]
a = {value = 1.5}
[plant]
f = "a*q"
b = "2"
[model]
f = "0"
b = "1"
[operating_range]
q = [-1.0, 2.0]
qd = [-1.0, 1.0]
u = [-3.0, 3.0]
"""

GENERAL = """name = "Gen"
description = "a hand-worked 2-DOF general form"
q = ["x", "y"]
[parameters]
s = {value = 0.5}
[plant]
f = ["F1", "y"]
B = [["1", "s"], ["0", "1"]]
[model]
f = ["-qd_y", "0"]
B = [["1", "0"], ["0", "1"]]
[operating_range]
q = [[-1.0, 1.0], [-0.5, 0.5]]
qd = [-1.0, 1.0]
u = [-4.0, 4.0]
"""

MANIPULATOR = """name = "Man"
description = "a hand-worked 2-DOF manipulator form"
q = ["a", "b"]
[parameters]
m1 = {value = 1.0}
[plant]
M = [["m1", "0"], ["0", "2"]]
c = ["0", "0"]
[model]
M = [["1.25", "0"], ["0", "2.5"]]
c = ["0", "0"]
[operating_range]
q = [-1.0, 1.0]
qd = [-1.0, 1.0]
u = [-40.0, 40.0]
"""
W_G = 9 * (math.sin(1.0) + 3.0) + 0.5


def spec_file(tmp_path, text, name="p.toml", **swap):
    for old, new in swap.items():
        text = text.replace(old, new)
    path = tmp_path / name
    path.write_text(text)
    return path


def proofs(path, k, c2=10.0, D=1.0, budget=10.0):
    spec = load(path)
    n = spec.n
    return {c.key: c for c in prove_all(spec, c2=np.full(n, c2), k=np.asarray(k, float), D=np.full(n, D),
                                       P=np.full(n, 1e4), step=1e-5, budget=budget)}


def test_scalar_reaching_contains_the_hand_worked_supremum(tmp_path):
    path = spec_file(tmp_path, SCALAR)
    found = proofs(path, [60.0])
    r = found["reaching"]
    assert r.status == "proved" and r.holds is True
    assert 54.0 / 60.0 <= r.value < 1.0                       # the bound of W/k contains 54/60
    assert found["sign"].status == "proved" and found["sign"].value <= 2.0
    assert found["b_hat"].status == "proved" and 0.0 < found["b_hat"].value <= 1.0
    failing = proofs(path, [50.0])["reaching"]
    assert failing.status == "fails" and failing.holds is False
    assert failing.point["q"] == pytest.approx([2.0], abs=1e-6) and failing.point["u"] == pytest.approx([3.0])
    est = float(failing.detail.split("W/k = ")[1].split(",")[0])
    assert 1.0 <= est <= 54.0 / 50.0 + 1e-12                  # the lower estimate is <= the true sup


def test_general_2dof_one_supremum_and_sign(tmp_path):
    path = spec_file(tmp_path, GENERAL, F1="sin(x)")
    found = proofs(path, [36.0, 5.0])
    assert found["reaching"].status == "proved"
    assert W_G / 36.0 <= found["reaching"].value < 1.0
    assert "one supremum, u taken exactly" in found["reaching"].detail
    assert found["sign"].status == "proved" and found["sign"].value <= 1.0 + 1e-9
    assert found["b_hat"].status == "proved" and found["b_hat"].value <= 1.0 + 1e-9
    assert found["conditioning"].status == "proved"
    failing = proofs(path, [34.0, 5.0])["reaching"]
    assert failing.status == "fails"
    p = failing.point
    assert abs(p["q"][0]) == pytest.approx(1.0, abs=1e-3) and abs(p["qd"][1]) == pytest.approx(1.0, abs=1e-3)
    assert abs(p["u"][1]) == pytest.approx(4.0)
    assert W_G / 34.0 >= float(failing.detail.split("W_i/k_i = ")[1].split(",")[0]) >= 1.0


def test_manipulator_definiteness_and_reaching(tmp_path):
    path = spec_file(tmp_path, MANIPULATOR)
    found = proofs(path, [80.0, 40.0])
    assert "b_hat" not in found                                # det B̂ = 1/det M̂: the vacuous check is dropped
    assert found["sign"].status == "proved" and 0 < found["sign"].value <= 1.0 + 1e-9   # λ_min(M) = 1
    assert found["conditioning"].status == "proved" and found["conditioning"].value >= 2.0 - 1e-9
    assert found["reaching"].status == "proved" and max(73.6 / 80, 38.4 / 40) <= found["reaching"].value < 1.0
    assert proofs(path, [80.0, 38.0])["reaching"].status == "fails"       # W2 = 38.4 > 38


def test_reaching_with_u_in_j2_branches_on_u(tmp_path):
    # b̂ = 1 + 0.5·q̇²: J2 = q̇·u − b̂·D depends on u, w = (c2 + q̇u − b̂D)·(2 − b̂)·u is quadratic in u
    path = spec_file(tmp_path, SCALAR, **{'f = "a*q"': 'f = "0"', '[model]\nf = "0"\nb = "1"': '[model]\nf = "0"\nb = "1 + 0.5*qd**2"'})
    qd, u = np.meshgrid(np.linspace(-1, 1, 2001), np.linspace(-3, 3, 2001))
    b_hat = 1 + 0.5 * qd**2
    true = np.max(np.abs((10 + qd * u - b_hat) * (2 - b_hat) * u))      # 27 at q̇ = 0, u = ±3, or above
    found = proofs(path, [1.05 * true])["reaching"]
    assert found.status == "proved" and "u branched on" in found.detail
    assert true / (1.05 * true) <= found.value < 1.0
    failing = proofs(path, [0.95 * true])["reaching"]
    assert failing.status == "fails" and abs(failing.point["u"][0]) <= 3.0


def test_sign_change_fails_at_a_point(tmp_path):
    path = spec_file(tmp_path, SCALAR, **{'b = "2"': 'b = "2 - q**2"'})      # b/b̂ < 0 where q > √2
    found = proofs(path, [80.0], budget=5.0)
    assert found["sign"].status == "fails" and found["sign"].point["q"][0] > math.sqrt(2)


def test_narrow_peak_between_grid_points_is_not_proved(tmp_path):
    path = spec_file(tmp_path, GENERAL, F1="2*exp(-((x - 0.37)/0.01)**2)",
                     **{'["1", "s"]': '["1", "0"]', '["F1", "y"]': '["F1", "0"]', '["-qd_y", "0"]': '["0", "0"]'})
    spec = load(path)
    sampled = plant_conditions.reaching(spec, np.full(2, 10.0), np.array([5.0, 5.0]), np.ones(2))
    assert sampled.holds is True                               # the grid misses the peak: the old verdict is false
    found = proofs(path, [5.0, 5.0], budget=6.0)["reaching"]
    assert found.status != "proved"
    if found.status == "fails":
        assert found.point["q"][0] == pytest.approx(0.37, abs=0.02)


def test_budget_is_respected(tmp_path):
    path = spec_file(tmp_path, GENERAL, F1="2*exp(-((x - 0.37)/0.01)**2)")
    spec = load(path)
    t = time.thread_time()                                     # the budget's clock: this thread's CPU seconds
    prove_all(spec, c2=np.full(2, 10.0), k=np.array([18.0, 5.0]), D=np.ones(2), P=np.full(2, 1e4), step=1e-5, budget=2.0)
    assert time.thread_time() - t < 2.0 + 3.0                 # one round of boxes past the deadline at most


def test_cli_exit_codes_and_at_reproduces_the_failure(tmp_path, capsys):
    path = spec_file(tmp_path, SCALAR)
    base = ["check", "--plant", str(path), "--c1", "1e4", "--c2", "10", "--D", "1", "--P", "1e4", "--no-run",
            "--budget", "5"]
    assert main([*base, "--k", "60"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[-1].startswith("OK") and "every plant condition is proved" in out[-1]
    assert main([*base, "--k", "50"]) == 1
    out = capsys.readouterr().out
    last = out.splitlines()[-1]
    assert last.startswith("FAIL: the plant condition 'reaching")
    spec = load(path)
    point = next(c for c in prove_all(spec, c2=10.0, k=50.0, D=1.0, P=1e4, step=1e-5, budget=5) if c.key == "reaching").point
    assert main(["check", "--plant", str(path), "--c1", "1e4", "--c2", "10", "--D", "1", "--k", "50",
                 "--at", at_argument(point)]) == 0
    at_out = capsys.readouterr().out
    w = float(at_out.split("w = (C2 + J2)·d")[1].split()[0].strip("[]"))
    assert abs(w) >= 50.0 and abs(w) == pytest.approx(54.0, rel=1e-6)


def test_at_parse_and_bad_input(tmp_path, capsys):
    assert at_point.parse("q=1,2,qd=0,0,u=3,-4,t=2", 2)["u"].tolist() == [3.0, -4.0]
    path = spec_file(tmp_path, SCALAR)
    for bad in ("q=1", "q=a,qd=0", "x=1,q=1,qd=1", "q=1,2,qd=0"):
        assert main(["check", "--plant", str(path), "--c1", "1e4", "--c2", "10", "--at", bad]) == 2
        assert "--at" in capsys.readouterr().err
    assert main(["check", "--c1", "1e4", "--c2", "10", "--budget", "3"]) == 2
    assert main(["check", "--plant", str(path), "--c1", "1e4", "--c2", "10", "--budget", "0", "--no-run"]) == 2


def test_point_text_and_the_failing_coordinate_is_named(tmp_path):
    from psmc_cosim.verdicts.proved import format_point
    assert format_point({"q": [1.0], "qd": [0.5, -2.0], "t": 3.0}) == "q = 1, qd = (0.5, -2), t = 3"
    failing = proofs(spec_file(tmp_path, GENERAL, F1="sin(x)"), [34.0, 5.0])["reaching"]
    first = failing.detail.split(";")[0]
    assert first.startswith("q[1] (x): W_1 >= ") and first.endswith("vs k = 34 FAILS") and "q[2]" not in first


def test_scalar_rows_and_nonpositive_gains(tmp_path):
    path = spec_file(tmp_path, SCALAR)
    assert list(proofs(path, [60.0])) == ["sign", "b_hat", "dfhat1_dx4", "reaching", "sampling"]   # no conditioning for n = 1
    from psmc_cosim.verdicts.proved import invertible
    model = proofs(path, [60.0])["b_hat"]
    zero_d = invertible(model, 0.0, "general")       # (a CLI D must be > 0 already; the condition does not rely on it)
    assert zero_d.status == "fails" and "is not > 0" in zero_d.detail
    assert invertible(model, 1.0, "general").status == "proved"
    zero_k = proofs(path, [0.0])["reaching"]
    assert zero_k.status == "fails" and "is not > 0" in zero_k.detail


def test_a_spec_without_sympy_forms_is_sampled_and_not_proved():
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).parent))
    from test_verdicts_ndof import COUPLED, Vec

    spec = Vec(gains={}, **COUPLED)
    found = {c.key: c for c in prove_all(spec, c2=np.full(2, 10.0), k=np.full(2, 4.5), D=np.ones(2), P=np.ones(2),
                                         step=1e-5, budget=1.0)}
    assert found["sign"].status == "not proved" and found["sign"].holds is None       # the sample held: no proof
    assert found["reaching"].status == "not proved" and "FAILS" in found["reaching"].detail   # a sum is no witness
    assert found["sampling"].status == "proved"


def test_at_point_quantities_and_the_range(tmp_path):
    spec = load(spec_file(tmp_path, MANIPULATOR))
    point = at_point.parse("q=0.5,-0.5,qd=0,0,u=40,-40", 2)
    found = at_point.quantities(spec, point, 10.0, 1.0)
    assert found["λ_min(M)"] == pytest.approx(1.0) and found["λ_min(M̂)"] == pytest.approx(1.25)
    assert found["w = (C2 + J2)·d"] == pytest.approx([73.6, -38.4])           # the hand-worked W at u's corner
    assert at_point.inside(spec, point) == []                                  # u = ±40 on the faces is inside
    assert at_point.inside(spec, at_point.parse("q=1.5,-1,qd=0,0", 2)) == ["q[1]"]
    assert at_point.inside(spec, at_point.parse("q=0,-1.5,qd=0,0,u=0,41", 2)) == ["q[2]", "u[2]"]
