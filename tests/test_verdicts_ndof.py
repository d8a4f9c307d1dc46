"""The per-coordinate verdicts of ``psmc check --plant`` (verdicts/plant_conditions.py, verdicts/premises.py,
cli/check.py), each where it holds and where it fails, at the boundary of its comparison; the
scalar sign check at its boundary; and bounds whose expected numbers are worked out here by hand
or by an independent numerical integration, not by the function the code calls. No
co-simulation: an n-DOF spec is a small class with numpy functions for f, B, d, f̂, B̂ and the
Jacobians (the numeric API of the n-DOF contract, section 5), and the Monitor's per-coordinate
outputs (``min_q[2]``, ``sup_s[1]``, ...) are written out as synthetic rows.

benchmarks/mutate_checks.py runs this file with tests/test_verdicts.py."""
import json
import math

import numpy as np
import pytest
import sympy

from psmc_cosim.plants import spec as plant_spec
from psmc_cosim.plants.load import load
from psmc_cosim.plants.numeric import samples, view
from psmc_cosim.verdicts import plant_conditions, premises

up, down = (lambda x: math.nextafter(x, math.inf)), (lambda x: math.nextafter(x, -math.inf))


class Vec:
    """An n-DOF spec as contract section 5 gives it, from numpy functions of (q, qd) (and t, u):
    plant f, B, d; model f̂, B̂ and ∂F/∂q̇ of F = f̂ + B̂·u (default: f̂ = −A·q̇ with B̂ constant, so
    ∂F/∂q̇ = −A)."""

    def __init__(self, n=2, B=None, B_hat=None, A=None, delta=None, q=(-1.0, 1.0), qd=(-1.0, 1.0), u=(-1.0, 1.0),
                 gains=None):
        self.n, self.coordinates = n, ("shoulder", "elbow", "wrist")[:n]
        self.A = np.zeros((n, n)) if A is None else np.asarray(A, float)
        self.delta = np.zeros(n) if delta is None else np.asarray(delta, float)
        self._B = B or (lambda t, q, qd: np.eye(n))
        self._B_hat = B_hat or (lambda q, qd: np.eye(n))
        rows = lambda r: np.tile(np.asarray(r, float), (n, 1)) if np.ndim(r) == 1 else np.asarray(r, float)  # noqa: E731
        self.ranges = {"q": rows(q), "qd": rows(qd), "u": None if u is None else rows(u)}
        self.actuator_limits = np.tile([-np.inf, np.inf], (n, 1))
        self.gains, self.sample_time = gains or {}, None
        self.controller = {k: [float(x) for x in v] for k, v in self.gains.items()}   # [controller] as written

    def plant_numeric(self, t, q, qd):
        return -self.A @ qd, self._B(t, q, qd), self.delta

    def model_numeric(self, q, qd):
        return -self.A @ qd, self._B_hat(q, qd)

    def model_jacobians(self, q, qd, u):
        return np.zeros((self.n, self.n)), -self.A


# ---------------------------------------------------------------- the sign of b/b̂ (n = 1), at its boundary
TOY = """name = "Toy"
[parameters]
a = { value = 1.0 }
[plant]
f = "-a*qd"
b = "1"
[model]
f = "-a_hat*qd"
b = "1"
[model.parameters]
a_hat = { value = 1.0 }
[operating_range]
q = [0.0, 1.0]
qd = [-1.0, 1.0]
u = [-1.0, 1.0]
"""


def toy(tmp_path, b="1", b_hat="1"):
    path = tmp_path / "toy.toml"
    path.write_text(TOY, encoding="utf-8")
    loaded = load(path)
    return loaded.with_scalars(b=sympy.sympify(b, locals=plant_spec.STATE | {"t": plant_spec.T}),
                               b_hat=sympy.sympify(b_hat, locals=plant_spec.STATE))


@pytest.mark.parametrize("b,lo,holds", [("q", 0.0, False), ("q + 2**-30", 2.0 ** -30, True), ("-q", -1.0, False),
                                        ("1 + q", 1.0, True), ("q - 2**-30", -(2.0 ** -30), False)])
def test_same_sign_fails_where_b_reaches_0_on_the_range(tmp_path, b, lo, holds):
    """q in [0, 1] (q = 0 is on the grid): b = q reaches 0 there, so b/b̂ > 0 does not hold."""
    c = plant_conditions.same_sign(toy(tmp_path, b), 1.0)
    assert c.value == lo and c.holds is holds
    assert ("feeds back positively" in c.detail) is (not holds)


def test_same_sign_with_b_hat_negative(tmp_path):
    assert plant_conditions.same_sign(toy(tmp_path, "-1 - q", "-2"), 1.0).value == 0.5
    assert plant_conditions.same_sign(toy(tmp_path, "q", "-2"), 1.0).holds is False


# ---------------------------------------------------------------- the n-DOF sign check: eigenvalues of B·B̂⁻¹
def triangular(lo):
    """B = [[1, 5], [0, q1]], B̂ = 2I over q1 in [lo, 1]: eigenvalues of B·B̂⁻¹ are 1/2 and q1/2."""
    return Vec(B=lambda t, q, qd: np.array([[1.0, 5.0], [0.0, q[0]]]), B_hat=lambda q, qd: 2.0 * np.eye(2),
               q=[[lo, 1.0], [-1.0, 1.0]])


@pytest.mark.parametrize("lo,value,holds", [(0.0, 0.0, False), (2.0 ** -20, 2.0 ** -21, True),
                                            (-(2.0 ** -20), -(2.0 ** -21), False), (0.5, 0.25, True)])
def test_eigenvalues_of_b_b_hat_inverse_have_positive_real_parts(lo, value, holds):
    c = plant_conditions.same_sign(triangular(lo), 1.0)
    assert c.value == value and c.holds is holds and c.key == "sign"
    if not holds:
        assert "feeds back positively" in c.detail and "q = [" in c.detail


@pytest.mark.parametrize("off,holds", [(0.5, True), (0.999, True), (3.0, False)])
def test_positive_diagonal_but_a_direction_answers_against_the_model(off, holds):
    """B = [[1, b], [b, 1]], B̂ = I: eigenvalues 1 ± b; every diagonal entry is 1 > 0."""
    spec = Vec(B=lambda t, q, qd: np.array([[1.0, off], [off, 1.0]]))
    c = plant_conditions.same_sign(spec, 1.0)
    assert c.holds is holds and c.value == pytest.approx(1.0 - off, abs=1e-15)


def test_a_model_with_one_coordinate_of_the_other_sign_fails():
    c = plant_conditions.same_sign(Vec(B_hat=lambda q, qd: np.diag([1.0, -1.0])), 1.0)
    assert c.holds is False and c.value == -1.0


# ---------------------------------------------------------------- B̂ conditioning, det B̂, J4 = B̂·D
@pytest.mark.parametrize("eps,holds", [(2.0 ** -20, True), (2.0 ** -21, False), (2.0 ** -19, True)])
def test_conditioning_at_its_limit(eps, holds):
    """B̂ = diag(1, eps): cond₂(B̂) = 1/eps, compared with the limit 2^20 (<= holds)."""
    c = plant_conditions.conditioning(Vec(B_hat=lambda q, qd: np.diag([1.0, eps])), limit=2.0 ** 20)
    assert c.value == 1.0 / eps and c.holds is holds


@pytest.mark.parametrize("eps,holds", [(1e-7, True), (1e-9, False), (0.0, False)])
def test_conditioning_default_limit_1e8(eps, holds):
    c = plant_conditions.conditioning(Vec(B_hat=lambda q, qd: np.diag([1.0, eps])))
    assert plant_conditions.COND_LIMIT == 1e8 and c.holds is holds
    assert c.value == (math.inf if eps == 0.0 else pytest.approx(1.0 / eps))
    assert json.loads(json.dumps(c.to_dict(), allow_nan=False))["value"] == (None if eps == 0.0 else c.value)


def test_conditioning_is_the_worst_point_of_the_range():
    """B̂ = [[1, 0], [0, q2]] over q2 in [2^-10, 1]: cond = 1/q2, worst at q2 = 2^-10."""
    c = plant_conditions.conditioning(Vec(B_hat=lambda q, qd: np.diag([1.0, q[1]]), q=[[-1.0, 1.0], [2.0 ** -10, 1.0]]))
    assert c.value == 2.0 ** 10 and "0.000976562" in c.detail


@pytest.mark.parametrize("lo,holds,low", [(0.5, True, 0.5), (0.0, False, 0.0), (-1.0, False, 0.0)])
def test_det_b_hat_away_from_zero_with_one_sign(lo, holds, low):
    c = plant_conditions.b_hat_away_from_zero(Vec(B_hat=lambda q, qd: np.diag([1.0, q[0]]), q=[[lo, 1.0], [-1.0, 1.0]]))
    assert c.holds is holds and c.value == low


@pytest.mark.parametrize("lo,D,holds,low", [(0.5, (1.0, 2.0), True, 1.0), (0.25, (4.0, 2.0), True, 0.5),
                                            (0.0, (1.0, 2.0), False, 0.0)])
def test_j4_invertible_smallest_singular_value(lo, D, holds, low):
    """B̂·D = diag(D1, q1·D2): σ_min = min(D1, lo·D2)."""
    c = plant_conditions.dfhat1_dx4_invertible(Vec(B_hat=lambda q, qd: np.diag([1.0, q[0]]), q=[[lo, 1.0], [-1.0, 1.0]]), D)
    assert c.holds is holds and c.value == low


# ---------------------------------------------------------------- coupled reaching
COUPLED = dict(A=[[1.0, 2.0], [0.5, 1.0]], delta=[0.5, 0.25], q=(-3.0, 3.0), qd=(-3.0, 3.0))
# c2 = 10, D = 1: C2 + J2 = C2 − A − D = [[8, −2], [−0.5, 8]]; d = δ, so by hand
#   need_1 = 8·0.5 + 2·0.25 = 4.5,   need_2 = 0.5·0.5 + 8·0.25 = 2.25   (uncoupled: 4 and 2)


def test_coupled_reaching_needs_the_sum_over_coordinates():
    c = plant_conditions.reaching(Vec(**COUPLED), 10.0, (100.0, 100.0), 1.0)
    assert [r["value"] for r in c.coordinates] == [pytest.approx(4.5, rel=1e-15), pytest.approx(2.25, rel=1e-15)]
    assert c.holds is True


@pytest.mark.parametrize("i", [0, 1])
@pytest.mark.parametrize("where,holds", [("need", False), ("above", True), ("uncoupled", False)])
def test_coupled_reaching_at_its_boundary_per_coordinate(i, where, holds):
    spec = Vec(**COUPLED)
    need = [r["value"] for r in plant_conditions.reaching(spec, 10.0, 100.0, 1.0).coordinates]
    k = [100.0, 100.0]
    k[i] = {"need": need[i], "above": up(need[i]), "uncoupled": (4.25, 2.125)[i]}[where]
    c = plant_conditions.reaching(spec, 10.0, k, 1.0)
    assert c.holds is holds and c.coordinates[i]["holds"] is holds and c.coordinates[1 - i]["holds"] is True
    assert ("FAILS" in c.detail) is (not holds)


def test_coupled_reaching_takes_d_over_the_input_box():
    """B = 1.5 I, B̂ = I: d_j = 0.5 u_j + δ_j, sup over u in [−1, 1]² = (1.0, 0.75):
    need = (8·1 + 2·0.75, 0.5·1 + 8·0.75) = (9.5, 6.5)."""
    spec = Vec(B=lambda t, q, qd: 1.5 * np.eye(2), **COUPLED)
    c = plant_conditions.reaching(spec, 10.0, (9.5, 7.0), 1.0)
    assert [r["value"] for r in c.coordinates] == [pytest.approx(9.5, rel=1e-15), pytest.approx(6.5, rel=1e-15)]
    assert [r["holds"] for r in c.coordinates] == [False, True] and c.holds is False


def test_reaching_unchecked_without_an_input_range():
    assert plant_conditions.reaching(Vec(u=None), 10.0, 1e9, 1.0).holds is None


@pytest.mark.parametrize("step,holds", [(0.5, True), (up(0.5), False), (0.25, True)])
def test_sampling_per_coordinate(step, holds):
    """D/P = (4/4, 4/8) = (1, 0.5): h <= 0.5."""
    assert plant_conditions.sampling(step, (4.0, 8.0), (4.0, 4.0)).holds is holds


def test_evaluate_all_adds_the_conditioning_for_n_above_1(tmp_path):
    keys = [c.key for c in plant_conditions.evaluate_all(Vec(**COUPLED), c2=10.0, k=100.0, D=1.0, P=1.0, step=1e-3)]
    assert keys == ["sign", "b_hat", "dfhat1_dx4", "conditioning", "reaching", "sampling"]
    assert "conditioning" not in [c.key for c in plant_conditions.evaluate_all(toy(tmp_path), c2=10.0, k=100.0, D=1.0, P=1.0,
                                                                     step=1e-3)]
    assert set(premises.CONDITION_PREMISES) >= set(keys)


def test_samples_cover_the_corners_of_the_box():
    pts = samples(view(Vec(n=3, q=(-1.0, 2.0))), 1.0, with_u=True)
    assert pts["q"].shape[0] == 3 and pts["q"].shape[1] <= 4000
    assert pts["q"].min() == -1.0 and pts["q"].max() == 2.0 and sorted(set(pts["u"].ravel())) == [-1.0, 0.0, 1.0]


@pytest.mark.parametrize("b_hat,holds", [("-q", False), ("q", False), ("-1 - q", True), ("1 + q", True)])
def test_b_hat_of_one_strict_sign(tmp_path, b_hat, holds):
    """q in [0, 1]: ±q reaches 0 at q = 0 (on the grid) and is of one sign elsewhere."""
    assert plant_conditions.b_hat_away_from_zero(toy(tmp_path, b_hat=b_hat)).holds is holds
