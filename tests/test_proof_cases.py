"""verdicts.proved, enclosures and at_point on more hand-worked cases (held out from the shipped arms).

Each expected number is worked out by hand in the comment (or by a fine numpy grid of a closed form
written here), never read from the code under test. The cases were chosen where
`benchmarks/mutate_checks.py` found a comparison the earlier tests did not pin
(docs/measured/mutations.md):

* PENDULUM: M = 1, c = 0.5·q̇, g = 9.81·sin q; model M̂ = 1.2, ĉ = 0.3·q̇, ĝ = 1.2·9.81·sin q (a 20 %
  mass error), q ∈ [−1, 1], q̇ ∈ [−2, 2], u ∈ [−12, 12]. q̈ = u − 0.5·q̇ − 9.81·sin q and
  f̂1 = u/1.2 − 0.25·q̇ − 9.81·sin q, so d = u/6 − 0.25·q̇ (the gravity terms cancel) and
  sup|d| = 12/6 + 0.25·2 = 2.5 at u = ±12, q̇ = ∓2. J2 = ∂f̂1/∂q̇ − D/M̂ = −0.25 − D/1.2; with c2 = 10,
  D = 1.2: C2 + J2 = 8.75, W = 8.75·2.5 = 21.875, for every q.
* COUPLED: M = [[2, cos a], [cos a, 2]], M̂ = [[2, 0.9·cos a], [0.9·cos a, 2]], a ∈ [0, 1]: the
  eigenvalues are 2 ± cos a and 2 ± 0.9·cos a, so inf λ_min(M) = 1, inf λ_min(M̂) = 1.1 (at a = 0)
  and sup cond(M̂) = 2.9/1.1. M⁻¹ = [[2, −cos a], [−cos a, 2]]/(4 − cos²a): its (1, 1) entry runs
  over [2/(4 − cos²1), 2/3] and its (1, 2) entry over [−1/3, −cos 1/(4 − cos²1)] (both monotone in
  cos a: d/dc c/(4 − c²) = (4 + c²)/(4 − c²)² > 0).
* INDEFINITE: M = diag(1, −1), M̂ = diag(1.25, 2.5), c = 0: λ_min(M) = −1 everywhere (det M = −1, so
  the load's nonsingularity proof passes it); w_i = (c2 − D/m̂_i)·(1/m_i − 1/m̂_i)·u_i:
  W = (9.2·0.2·40, 9.6·1.4·40) = (73.6, 537.6).
* FRESH_U: q̈ = u_1·u (a parameter named u_1 = 10), model q̈ = b̂·u with b̂ = 1 + 0.5·q̇²: J2 = q̇·u − b̂·D
  depends on u, so the prover adds u as a coordinate; the parameter must keep its value. With c2 = 10,
  D = 1: w = (9 + q̇·u − 0.5·q̇²)·(9 − 0.5·q̇²)·u. For fixed q̇ its u-derivative (9 − 0.5q̇²)·(9 − 0.5q̇² +
  2q̇u) > 0 on the box, so |w| is largest at u = ±1: W = max over s = |q̇| in [0, 1] of
  (9 − s²/2)·(9 + s − s²/2) (about 83.2, at s = 0.5). Had u_1 been taken for the input, W would be about 20.
* TWO_INPUTS: B = [[2, −1], [0, 2]], B̂ = diag(b̂1, 1), b̂1 = 1 + 0.5·q̇1², f = f̂ = 0, q̇, u ∈ [−1, 1]²: J2's
  row 1 is (q̇1·u1 − b̂1·D, 0), so with c2 = 10, D = 1, s = q̇1: w1 = (9 + s·u1 − s²/2)·((1 − s²/2)·u1 − u2)
  and w2 = 9·u2. The first factor is > 0, so |w1| is largest at u2 = −sgn u1 and (increasing in |u1|)
  at |u1| = 1, s·u1 = |s|: W1 = max over s in [0, 1] of (9 + s − s²/2)·(2 − s²/2) (about 18.2), W2 = 9. With
  u1 and u2 one symbol, d1 = −(s²/2)·u and W1 would be at most 5.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from psmc_cosim.plants.load import load
from psmc_cosim.verdicts import at_point
from psmc_cosim.verdicts.enclosures import build
from psmc_cosim.verdicts.proved import prove_all

PENDULUM = """name = "Pend"
description = "a pendulum with a 20 % mass error"
q = ["theta"]
[parameters]
[plant]
M = [["1"]]
c = ["0.5*qd_theta"]
g = ["9.81*sin(theta)"]
[model]
M = [["1.2"]]
c = ["0.3*qd_theta"]
g = ["1.2*9.81*sin(theta)"]
[operating_range]
q = [-1.0, 1.0]
qd = [-2.0, 2.0]
u = [-12.0, 12.0]
"""
W_PENDULUM = 8.75 * 2.5

COUPLED = """name = "Cpl"
description = "a coupled 2x2 mass matrix with known eigenvalues"
q = ["a", "b"]
[parameters]
m1 = {value = 2.0}
[plant]
M = [["m1", "cos(a)"], ["cos(a)", "2"]]
c = ["0", "0"]
[model]
M = [["2", "0.9*cos(a)"], ["0.9*cos(a)", "2"]]
c = ["0", "0"]
[operating_range]
q = [[0.0, 1.0], [-1.0, 1.0]]
qd = [-1.0, 1.0]
u = [-10.0, 10.0]
"""

INDEFINITE = """name = "Ind"
description = "a plant mass matrix indefinite everywhere"
q = ["a", "b"]
[parameters]
m1 = {value = 1.0}
[plant]
M = [["m1", "0"], ["0", "-1"]]
c = ["0", "0"]
[model]
M = [["1.25", "0"], ["0", "2.5"]]
c = ["0", "0"]
[operating_range]
q = [-1.0, 1.0]
qd = [-1.0, 1.0]
u = [-40.0, 40.0]
"""

FRESH_U = """name = "Fresh"
description = "a parameter named like the prover's input symbol"
[parameters]
u_1 = {value = 10.0}
[plant]
f = "0"
b = "u_1"
[model]
f = "0"
b = "1 + 0.5*qd**2"
[operating_range]
q = [-1.0, 2.0]
qd = [-1.0, 1.0]
u = [-1.0, 1.0]
"""

TWO_INPUTS = """name = "Two"
description = "two inputs, B-hat depending on a velocity"
q = ["x", "y"]
[parameters]
[plant]
f = ["0", "0"]
B = [["2", "-1"], ["0", "2"]]
[model]
f = ["0", "0"]
B = [["1 + 0.5*qd_x**2", "0"], ["0", "1"]]
[operating_range]
q = [-1.0, 1.0]
qd = [-1.0, 1.0]
u = [-1.0, 1.0]
"""

GENERAL_ASYMMETRIC = """name = "Asym"
description = "a general form whose B (so M = B^-1) is not symmetric"
q = ["x", "y"]
[parameters]
s = {value = 0.5}
[plant]
f = ["0", "0"]
B = [["1", "s"], ["0", "1"]]
[model]
f = ["0", "0"]
B = [["1", "0"], ["0", "1"]]
[operating_range]
q = [-1.0, 1.0]
qd = [-1.0, 1.0]
u = [-4.0, 4.0]
"""


def spec(tmp_path, text, name="p.toml"):
    path = tmp_path / name
    path.write_text(text)
    return load(path)


def proofs(s, k, c2=10.0, D=1.0, budget=5.0):
    n = s.n
    return {c.key: c for c in prove_all(s, c2=np.full(n, c2), k=np.asarray(k, float), D=np.full(n, D),
                                       P=np.full(n, 1e4), step=1e-5, budget=budget)}


def estimates(detail):
    """The "(estimate X at …)" numbers of a proved detail, in order."""
    return [float(part.split(" at ")[0]) for part in detail.split("(estimate ")[1:]]


def test_pendulum_reaching_fails_at_the_hand_worked_corner(tmp_path):
    found = proofs(spec(tmp_path, PENDULUM), [21.5], D=1.2)
    r = found["reaching"]
    assert r.status == "fails" and r.holds is False
    assert abs(r.point["u"][0]) == 12.0 and r.point["qd"][0] == pytest.approx(-2.0 * math.copysign(1, r.point["u"][0]))
    est = float(r.detail.split("W/k = ")[1].split(",")[0])
    assert 1.0 <= est <= W_PENDULUM / 21.5 * (1 + 1e-7)       # a lower estimate of the true W/k (printed to 8 digits)
    assert r.value >= W_PENDULUM / 21.5                        # the rigorous bound holds the true W/k
    assert found["sign"].status == "proved" and 0.0 < found["sign"].value <= 1.0   # inf λ_min(M) = 1


def test_pendulum_reaching_is_proved_just_above_its_supremum(tmp_path):
    """W/k = 21.875/22 = 0.994. The gravity terms of a = M⁻¹(f + d − f̂) + G·f̂ cancel only in exact arithmetic
    (0.2·9.81·sin q − (1/6)·1.2·9.81·sin q): the first-order enclosure keeps ~3.9·|sin q| of excess per box,
    and its sensitivity split (W does not change along q) cuts q last; measured, it stays at 1.07 after 3 s.
    The Taylor form (the excess in the Hessian's width, the cancelled term's 0) with split="excess" proves it."""
    r = proofs(spec(tmp_path, PENDULUM), [22.0], D=1.2, budget=3.0)["reaching"]
    assert r.status == "proved" and W_PENDULUM / 22.0 <= r.value < 1.0
    assert "Taylor form" in r.detail


def test_coupled_mass_matrix_least_eigenvalues_and_condition(tmp_path):
    found = proofs(spec(tmp_path, COUPLED), [1e4, 1e4])
    sign = found["sign"]
    assert sign.status == "proved" and 0.0 < sign.value <= 1.0      # the bound of inf λ_min(M) = 1 (M̂'s is 1.1)
    est_m, est_mh = estimates(sign.detail)
    assert est_m >= 1.0 - 1e-12 and est_mh >= 1.1 - 1e-12           # estimates of an inf are >= it
    cond = found["conditioning"]
    assert cond.status == "proved" and cond.value >= 2.9 / 1.1 - 1e-12
    assert estimates(cond.detail)[0] <= 2.9 / 1.1 + 1e-12
    assert found["dfhat1_dx4"].status == "proved" and 0.0 < found["dfhat1_dx4"].value <= 1.1


@pytest.mark.parametrize("extra", [0, 2])
def test_inverse_of_a_small_mass_matrix_is_the_exact_hull(tmp_path, extra):
    """M⁻¹ over the whole box, for n = 2 and n = 4 (the coupled block and an identity): as adj(M)/det(M)
    it is the exact range of each entry (within rounding); `intervals.inverse_mean_value` is 1.5x wider."""
    text = COUPLED
    if extra:
        text = (text.replace('q = ["a", "b"]', 'q = ["a", "b", "v", "w"]')
                .replace('[["m1", "cos(a)"], ["cos(a)", "2"]]',
                         '[["m1", "cos(a)", "0", "0"], ["cos(a)", "2", "0", "0"], ["0", "0", "1", "0"], ["0", "0", "0", "1"]]')
                .replace('[["2", "0.9*cos(a)"], ["0.9*cos(a)", "2"]]',
                         '[["2", "0.9*cos(a)", "0", "0"], ["0.9*cos(a)", "2", "0", "0"], ["0", "0", "1", "0"], ["0", "0", "0", "1"]]')
                .replace("q = [[0.0, 1.0], [-1.0, 1.0]]", "q = [[0.0, 1.0], [-1.0, 1.0], [-1.0, 1.0], [-1.0, 1.0]]")
                .replace('c = ["0", "0"]', 'c = ["0", "0", "0", "0"]'))
    enc, reason = build(spec(tmp_path, text), 10.0)
    assert reason is None
    inv = enc.inverse("M", enc.box.lo[None], enc.box.hi[None])
    c1 = math.cos(1.0)
    exact = {(0, 0): (2 / (4 - c1 * c1), 2 / 3), (0, 1): (-1 / 3, -c1 / (4 - c1 * c1))}
    for (i, j), (lo, hi) in exact.items():
        assert inv.lo[0, i, j] <= lo and hi <= inv.hi[0, i, j]
        assert inv.hi[0, i, j] - inv.lo[0, i, j] <= 1.02 * (hi - lo)


def test_indefinite_plant_mass_matrix_fails_the_sign_condition(tmp_path):
    found = proofs(spec(tmp_path, INDEFINITE), [80.0, 600.0], budget=4.0)
    sign = found["sign"]
    assert sign.status == "fails" and sign.holds is False and sign.value <= -1.0     # λ_min(M) = −1
    assert "λ_min(M) = -1" in sign.detail and "feeds back positively" not in sign.detail
    r = found["reaching"]
    assert r.status == "proved" and 537.6 / 600.0 <= r.value < 1.0
    assert proofs(spec(tmp_path, INDEFINITE), [80.0, 530.0], budget=4.0)["reaching"].status == "fails"   # W2 = 537.6


def test_a_parameter_named_like_the_fresh_input_keeps_its_value(tmp_path):
    s = np.linspace(0.0, 1.0, 200001)
    true = float(np.max((9 - s * s / 2) * (9 + s - s * s / 2)))
    assert 83.0 < true < 83.5
    fresh = spec(tmp_path, FRESH_U)
    found = proofs(fresh, [1.02 * true])["reaching"]
    assert found.status == "proved" and "u branched on" in found.detail
    assert true / (1.02 * true) <= found.value < 1.0
    failing = proofs(fresh, [0.98 * true])["reaching"]
    assert failing.status == "fails" and abs(failing.point["u"][0]) == pytest.approx(1.0)


def test_two_inputs_branched_on_stay_two(tmp_path):
    s = np.linspace(0.0, 1.0, 200001)
    w1 = float(np.max((9 + s - s * s / 2) * (2 - s * s / 2)))
    assert 18.0 < w1 < 18.5
    two = spec(tmp_path, TWO_INPUTS)
    found = proofs(two, [1.1 * w1, 10.0])["reaching"]
    assert found.status == "proved" and "u branched on" in found.detail
    assert max(1 / 1.1, 0.9) <= found.value < 1.0
    failing = proofs(two, [0.9 * w1, 10.0])["reaching"]
    assert failing.status == "fails"
    u = failing.point["u"]
    assert abs(u[0]) == pytest.approx(1.0) and u[1] == pytest.approx(-math.copysign(1.0, u[0]))


def test_at_point_has_no_least_eigenvalue_for_an_asymmetric_general_form(tmp_path):
    # B = [[1, 0.5], [0, 1]], B̂ = I: M = B⁻¹ is not symmetric, so λ_min(M) is not defined; B·B̂⁻¹ = B has
    # the eigenvalue 1 twice; cond(B̂) = 1 and λ_min(B̂ᵀB̂) = 1; d = (B − B̂)·u = (0.5·u2, 0).
    s = spec(tmp_path, GENERAL_ASYMMETRIC)
    found = at_point.quantities(s, at_point.parse("q=0.5,-0.5,qd=0,0,u=3,-4", 2), 10.0, 1.0)
    assert "λ_min(M)" not in found and "λ_min(M̂)" not in found
    assert found["min Re λ(B·B̂⁻¹)"] == pytest.approx(1.0) and found["cond₂(B̂)"] == pytest.approx(1.0)
    assert found["λ_min(B̂ᵀB̂)"] == pytest.approx(1.0)
    assert found["d"] == pytest.approx([-2.0, 0.0])
    # a symmetric B = [[2, 1], [1, 2]]: M = B⁻¹ = [[2, −1], [−1, 2]]/3, λ_min(M) = 1/3
    sym = spec(tmp_path, GENERAL_ASYMMETRIC.replace('[["1", "s"], ["0", "1"]]', '[["2", "1"], ["1", "2"]]'), "sym.toml")
    found = at_point.quantities(sym, at_point.parse("q=0,0,qd=0,0", 2), 10.0, 1.0)
    assert found["λ_min(M)"] == pytest.approx(1 / 3) and found["λ_min(M̂)"] == pytest.approx(1.0)
