"""The switching set (``[operating_range] switching = true``): the reaching proof over U + M̂(q)·Z holds a
hand-worked supremum (verdicts.switching_set, robot_enclosures), the premise run's membership test
(verdicts.slice_premises) decides samples worked out by hand, and the reader reads and refuses the entry."""
from __future__ import annotations

import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from psmc_cosim.verdicts import proved, robot_enclosures, robot_sets, slice_premises
from psmc_cosim.verdicts.robot_uncertainty import Uncertainty

sys.path.insert(0, str(Path(__file__).parent))
from test_robot_proofs import G, IYY, L, MASS, _one_link  # noqa: E402


def _one_link_case(tmp_path):
    """The one link both tests work by hand (module's first test): the chains, boxes and gains, M, M̂, A = c2 − D/M̂,
    and need(h·k), the supremum of |w| over U + M̂·Z at the corners of α, u and cos q."""
    m_hat = 2.5
    plant, estimate = _one_link(tmp_path, m_hat)
    q_box, qd_box, u_box = np.array([[-0.5, 0.3]]), np.array([[-1.0, 1.0]]), np.array([[-4.0, 9.0]])
    c2, D, h, k = 20.0, 3.0, 1e-3, 4000.0
    M = IYY + MASS * L ** 2
    Mh = M * m_hat / MASS
    A = c2 - D / Mh
    K = G * L * (MASS / M - m_hat / Mh)

    def need(hk):
        return max(abs(A * ((1 / (a * M) - 1 / Mh) * u + K * c)) + hk * abs(A) * abs(Mh / (a * M) - 1)
                   for a in (0.9, 1.1) for u in u_box[0] for c in (np.cos(0.5), 1.0))
    return plant, estimate, q_box, qd_box, u_box, c2, D, h, k, M, Mh, A, need


def test_one_link_reaching_over_the_switching_set_holds_the_hand_worked_supremum(tmp_path, monkeypatch):
    """One link (M = I_yy + m·l², M̂ = M·m̂/m, A = c2 − D/M̂; test_robot_proofs): over u = v + M̂·z, v in the
    u box, |z| <= h·k, w = A·((1/(αM) − 1/M̂)·(v + M̂z) + g·l·cos q·(m/M − m̂/M̂)), so its supremum adds
    h·k·|A|·|M̂/(αM) − 1| to the box's at the same α (both convex in 1/α: a corner of α)."""
    plant, estimate, q_box, qd_box, u_box, c2, D, h, k, M, Mh, A, need = _one_link_case(tmp_path)
    true, box_only = need(h * k), need(0.0)
    assert true > 1.15 * box_only            # the term matters here: the box's bound alone is below it
    for one_program in (False, True):       # the difference of the two chains' enclosures, then the one program
        monkeypatch.setattr(robot_enclosures, "ONE_PROGRAM", one_program)
        enc = robot_sets.from_models(plant, estimate, q_box, qd_box, u_box, Uncertainty(mass=0.1), split=True)
        assert enc.mismatch == one_program
        enc.switching = np.array([h * k])
        (bound,) = robot_sets.reaching_bounds(enc, [c2], [D], budget=4.0, rtol=1e-3)
        assert bound.estimate <= true * (1 + 1e-9) and true * (1 - 1e-12) <= bound.bound <= true * 1.01
        assert bound.estimate >= true * 0.99
    # the spec-level check with the entry, h = 10 ms: Z = |z| <= h·k_check, so W = need(h·k_check) is
    # box_only + c·k_check (the worst α, u, q the same: α = 0.9 both ways); k_check = 1.02·k* (k* = the fixed
    # point box_only/(1 − c)) proves, k_check halfway between box_only and k* (proved without the term) fails
    h = 0.01
    c = (need(1.0) - box_only)
    star = box_only / (1 - h * c)
    enc.spec = SimpleNamespace(coordinates=("swing",), path=None, switching=True)
    for k_check, status in ((1.02 * star, "proved"), (0.5 * (box_only + star), "fails")):
        assert (need(h * k_check) < k_check) == (status == "proved")
        check = proved.reaching(enc, proved.Budget(5.0, 1), [c2], [k_check], [D], step=h)
        assert check.status == status, check.detail
        assert "U + M̂(q)·Z" in check.detail
    enc.spec.switching = False       # without the entry the same k_check between them proves: the box alone
    assert proved.reaching(enc, proved.Budget(5.0, 1), [c2], [0.5 * (box_only + star)], [D], step=h).status == "proved"


def test_without_the_entry_the_bound_is_the_box_alone(tmp_path):
    """The same enclosures without ``switching`` stay those of the u box (the term is not added)."""
    plant, estimate = _one_link(tmp_path, 2.5)
    enc = robot_sets.from_models(plant, estimate, np.array([[-0.5, 0.3]]), np.array([[-1.0, 1.0]]),
                                 np.array([[-4.0, 9.0]]), Uncertainty(mass=0.1), split=True)
    lo, hi = enc.box.lo[None], enc.box.hi[None]
    plain = enc.reaching_terms([20.0], [3.0])[3](lo, hi)
    enc.switching = np.array([0.4])
    widened = enc.reaching_terms([20.0], [3.0])[3](lo, hi)
    assert np.all(widened.hi > plain.hi) and np.all(widened.lo >= plain.lo)


def _slices(u_box):
    """Two slices of a 1 s window, each with the u box ``u_box`` (2, n, 2)."""
    n = u_box.shape[1]
    big = np.zeros((2, n, 2))
    return SimpleNamespace(edges=np.array([0.0, 0.5, 1.0]), window=1.0, count=2, q=big, qd=big, u=np.asarray(u_box, float),
                           index=lambda t: np.clip(np.searchsorted([0.0, 0.5, 1.0], np.mod(t, 1.0), side="right") - 1, 0, 1))


def test_membership_decides_hand_worked_samples():
    """n = 2, M̂ = [[2, 1], [1, 2]], h·k = (0.1, 0.1), U = [0, 1]² in both slices. Then U + M̂Z holds
    u = (1.3, 1.3) (v = (1, 1), z = (0.1, 0.1)); u = (1.25, 0.95): clipped v = (1, 0.95) gives z = M̂⁻¹(0.25, 0)
    = (1/6, −1/12), outside Z, yet v = (1, 0.75), z = (0.1, 0.05) lies in: the LP must find it; u = (1.35, 1.0)
    needs 2z₁ + z₂ >= 0.35, beyond 0.3: outside, joint 1 named (joint 1's reach is 0.3, its excess 0.35)."""
    mass = np.array([[2.0, 1.0], [1.0, 2.0]])
    sw = slice_premises.Switching(np.array([0.1, 0.1]), lambda q: np.broadcast_to(mass, (q.shape[1], 2, 2)))
    slices = _slices(np.array([[[0.0, 1.0], [0.0, 1.0]]] * 2))
    times = np.array([0.0, 0.25, 0.6, 0.7])
    q = np.zeros((2, 4))
    inside = np.array([[0.5, 1.3, 1.25, 0.0], [0.5, 1.3, 0.95, 1.0]])
    assert slice_premises.switching_exit(slices, sw, times, q, inside) is None
    outside = inside.copy()
    outside[:, 3] = (1.35, 1.0)
    found = slice_premises.switching_exit(slices, sw, times, q, outside)
    assert found is not None and found.i == 0 and found.t == 0.7 and found.slice == 1
    assert "slice 2 of 2" in found.text(slices)


def test_the_reader_reads_and_refuses_the_entry(tmp_path):
    """``switching`` must be a boolean, needs slices, and is refused by the sympy form's reader (exit 2)."""
    from psmc_cosim.plants.reader import SpecReader
    from psmc_cosim.plants.spec import SpecError

    def reader(table, supported=True):
        r = SpecReader(tmp_path / "x.toml", {"operating_range": table}, SpecError)
        r.SWITCHING = supported
        return r
    assert reader({"slices": 8, "switching": True}).switching_entry() is True
    assert reader({}).switching_entry() is False
    for table, supported, words in (({"slices": 8, "switching": 1}, True, "true or false"),
                                    ({"switching": True}, True, "needs slices"),
                                    ({"slices": 8, "switching": True}, False, "robot specs")):
        with pytest.raises(SpecError, match="operating_range.switching") as err:
            reader(table, supported).switching_entry()
        assert words in str(err.value)


def test_the_import_writes_the_smooth_box_and_proves_over_the_switching_set(monkeypatch):
    """arm3 at 1 ms: the import's data states switching = true and writes the u box without the step; the box
    floor is 1.25·(the smooth box's need + h·X·k) at the settled k; the proved pass is asked over U + M̂(q)·Z
    with Z of the floor's k, and a proved W above the floor raises k to the fixed point of
    k = 1.25·(max(W, sampled) + h·X·(k − floor)), solved here as a linear system."""
    from psmc_cosim.design import proved_gains, spec_writer, tube_bounds
    from psmc_cosim.plants import tube
    from psmc_cosim.robots import urdf

    arm3 = Path(__file__).parent / "robots" / "arm3.urdf"
    robot = urdf.load(arm3)
    data = spec_writer.spec_data(robot, "arm3.urdf", step=1e-3)
    assert data["operating_range"]["switching"] is True
    limits = {"u": np.stack([data["actuator"]["u_min"], data["actuator"]["u_max"]], axis=1)}
    inputs = spec_writer.tube_inputs(data, robot, robot, tube_bounds.Uncertainty(), tube.Margins(), limits)
    assert inputs.switching
    spec_writer.choose_gains(data, inputs)
    ctrl = data["controller"]
    smooth = spec_writer.u_tube(data, inputs, np.zeros(3))
    np.testing.assert_array_equal(np.asarray(data["operating_range"]["u"]), smooth)
    settled = np.asarray(ctrl["k"], float)
    X = 1e-3 * tube_bounds.sampled_coupling(inputs, ctrl["c2"], ctrl["D"])
    sampled = tube_bounds.sampled_need(inputs, smooth, ctrl["c2"], ctrl["D"]) + X @ settled
    least = np.maximum(settled, 1.25 * sampled)
    fake, seen = np.array([np.inf, 3.0 * sampled[1], 0.5 * sampled[2]]), {}
    monkeypatch.setattr(proved_gains, "proved_reaching_on", lambda *args, **kwargs: (seen.update(kwargs), fake)[1])
    proved_gains.prove_gains(data, inputs, budget=1.0)
    np.testing.assert_allclose(seen["switching"], 1e-3 * least, rtol=1e-12)
    k = np.asarray(ctrl["k"], float)
    assert k[0] == least[0]                              # no bound: the floor
    raised = 1.25 * np.array([sampled[0], 3.0 * sampled[1], sampled[2]])
    expected = np.linalg.solve(np.eye(3) - 1.25 * X, raised - 1.25 * X @ least)
    np.testing.assert_allclose(k[1:], expected[1:], rtol=1e-9)
    assert np.all(k[1:] > raised[1:])                    # the step of the larger k needs more
    np.testing.assert_array_equal(np.asarray(data["operating_range"]["u"]), smooth)


def test_the_u_premise_over_the_switching_set_replaces_the_box_check():
    """With the row's switching exits, u's premise is theirs: held where no sample left U_j + M̂(q)·Z, even
    where u left the smooth box (the box check failed); failed on the named joint with its time and the hint."""
    from psmc_cosim.verdicts.plant_conditions import PlantCheck

    slices = _slices(np.array([[[0.0, 1.0], [0.0, 1.0]]] * 2))
    box = [PlantCheck("premise: u", False, 0.7, "u left [0, 1] at t = 0.7 s", "range_u", 0.7)] * 2
    held = slice_premises.in_slices(box, {"switching_exit_u[1]": None, "switching_exit_u[2]": None}, "u", slices, "widen u")
    assert [c.holds for c in held] == [True, True] and "U_j + M̂(q)·Z" in held[0].detail
    out = slice_premises.SwitchExit(0.7, 1, 1, 1.6, 0.0, 1.0, 0.3)
    failed = slice_premises.in_slices(box, {"switching_exit_u[1]": None, "switching_exit_u[2]": out}, "u", slices, "widen u")
    assert [c.holds for c in failed] == [True, False] and failed[1].at == 0.7
    assert "u[2] = 1.6" in failed[1].detail and "slice 2 of 2" in failed[1].detail and failed[1].detail.endswith("widen u")


# ---------------------------------------------------------------- the sampled check (plant_conditions.reaching)
SWING_SPEC = """name = "Swing"
q = ["swing"]

[plant]
urdf = "pendulum.urdf"

[model]
set = {{ "arm.mass" = 2.5 }}

[operating_range]
slices = 1
switching = {switching}
q = [-0.5, 0.3]
qd = [-1.0, 1.0]
u = [-4.0, 9.0]

[reference]
shape = "sine"
amplitude = 0.2
offset = -0.1
period = 2.0
"""


def _swing(tmp_path, switching):
    from psmc_cosim.plants.load import load
    from test_robot_proofs import ONE_LINK

    (tmp_path / "pendulum.urdf").write_text(ONE_LINK, encoding="utf-8")
    path = tmp_path / f"swing_{switching}.toml"
    path.write_text(SWING_SPEC.format(switching=str(switching).lower()), encoding="utf-8")
    return load(path)


def test_the_sampled_reaching_adds_the_switching_step_by_the_hand_worked_amount(tmp_path):
    """One link (test_robot_proofs), the model's mass and inertia scaled by m̂/m = 1.25 alike: M̂ = 1.25·M, so the
    gravity terms cancel in d (m/M = m̂/M̂) and d = (1/M − 1/M̂)·u, g = c2 − D/M̂ (no Coriolis term); u = v + M̂z,
    |z| <= h·k moves d by (1/M − 1/M̂)·M̂·z = (M̂/M − 1)·z. So sup|g|·sup|d| = |c2 − D/M̂|·(1/M − 1/M̂)·9 over the
    box (u = 9 its corner), and the entry adds |c2 − D/M̂|·(M̂/M − 1)·h·k = 13.51·0.25·0.4 = 1.351: the estimate
    rises by that, and stays below the proved bound W over the same set (one slice: the box)."""
    from psmc_cosim.plants.slices import slices_of
    from psmc_cosim.verdicts import plant_conditions

    c2, D, h, k = 20.0, 3.0, 1e-3, 400.0
    M = IYY + MASS * L ** 2
    Mh = 1.25 * M
    A = c2 - D / Mh
    box_only, rise = A * (1 / M - 1 / Mh) * 9.0, A * (Mh / M - 1) * h * k
    plain, switched = _swing(tmp_path, False), _swing(tmp_path, True)
    before = plant_conditions.reaching(plain, c2, k, D, step=h)
    after = plant_conditions.reaching(switched, c2, k, D, step=h)
    assert before.value == pytest.approx(box_only, rel=1e-12) and "Z" not in before.detail
    assert after.value == pytest.approx(box_only + rise, rel=1e-12)
    assert after.value - before.value == pytest.approx(rise, rel=1e-9) and rise == pytest.approx(1.3514, rel=1e-4)
    assert "U + M̂(q)·Z" in after.detail and "h = 0.001 s" in after.detail
    by_all = {c.key: c for c in plant_conditions.evaluate_all(switched, c2=c2, k=k, D=D, P=1.0, step=h)}
    assert by_all["reaching"].value == after.value                  # evaluate_all passes its step on
    found = {c.key: c for c in proved.prove_all(switched, c2=c2, k=k, D=D, P=1.0, step=h, budget=4.0,
                                                slices=slices_of(switched))}
    assert found["reaching"].status == "proved"
    assert after.value <= found["reaching"].value * k * (1 + 1e-12)        # the proof's sup W/k, times k
    assert found["reaching"].value * k <= (box_only + rise) * 1.01
    with pytest.raises(ValueError, match="step: a spec with .operating_range. switching needs the step h > 0"):
        plant_conditions.reaching(switched, c2, k, D)


def test_a_one_joint_robot_spec_checks(tmp_path, capsys):
    """`psmc check --plant` on a one-joint URDF spec: exit 0, every condition proved (it was an internal error:
    the numeric view took the scalar expressions a robot has not)."""
    from psmc_cosim.cli import main

    path = _swing(tmp_path, True).path
    assert main(["check", "--plant", str(path), "--no-run", "--k", "400", "--D", "3", "--c2", "20", "--P", "1", "--step", "1e-3"]) == 0
    out = capsys.readouterr().out
    assert "every plant condition is proved" in out and "U + M̂(q)·Z" in out


def test_sampled_reach_is_the_worst_vertex_of_z():
    """n = 3, random B, B̂ at 5 points: |d_j(v)| + sampled_reach_j equals the largest |d_j| over the 8 vertices of
    Z with u = v + B̂⁻¹·z and d = a + (B − B̂)·u evaluated directly (a linear function takes its sup at a vertex)."""
    import itertools

    from psmc_cosim.verdicts.switching_set import sampled_reach

    rng = np.random.default_rng(3)
    n, m = 3, 5
    B = rng.normal(size=(n, n, m)) + 3 * np.eye(n)[..., None]
    Bh = rng.normal(size=(n, n, m)) + 3 * np.eye(n)[..., None]
    a, v, hk = rng.normal(size=(n, m)), rng.normal(size=(n, m)), np.array([0.2, 0.05, 0.7])
    reach = sampled_reach(B, Bh, hk)
    for p in range(m):
        Mh, G = np.linalg.inv(Bh[:, :, p]), B[:, :, p] - Bh[:, :, p]
        at = [np.abs(a[:, p] + G @ (v[:, p] + Mh @ (hk * np.array(s)))) for s in itertools.product((-1, 1), repeat=n)]
        np.testing.assert_allclose(np.abs(a[:, p] + G @ v[:, p]) + reach[:, p], np.max(at, axis=0), rtol=1e-12)


def test_one_link_expansion_over_the_switching_set_holds_the_hand_worked_supremum(tmp_path, monkeypatch):
    """The one link of the first test with SCALES = "expand" (α never a box coordinate, `robot_scales`): W over
    U + M̂·Z is the hand-worked need(h·k), 1.15x the box's alone, so a bound without the switching's term
    h·k·|A|·|M̂/(αM) − 1| (at α = 0.9: 0.389·h·k·|A| here) is below it. The expansion's bound holds it and is within 1 %
    plus the box part's remainder ρ²/(1 − ρ)·|A|·9/M; it exceeds the bound without the term by at least the term at
    the centre plant, h·k·|A|·(M̂/M − 1). The spec-level check proves 1.02·k* (k* the fixed point of the first test) and
    fails at 0.9x the box's need: the expansion's lower estimate is W less its remainders' bounds (at h·k = 1.05:
    100.1 against W = 107.8), so k halfway between the box's need and k* (W − 2.5 %) is "not proved" here, not "fails"."""
    monkeypatch.setattr(robot_enclosures, "SCALES", "expand")
    plant, estimate, q_box, qd_box, u_box, c2, D, h, k, M, Mh, A, need = _one_link_case(tmp_path)
    true, box_only = need(h * k), need(0.0)
    slack = abs(A) * 9.0 / M * 0.1 ** 2 / 0.9
    enc = robot_sets.from_models(plant, estimate, q_box, qd_box, u_box, Uncertainty(mass=0.1))
    assert enc.expansion is not None and not enc.box.scales
    (without,) = robot_sets.reaching_bounds(enc, [c2], [D], budget=3.0, rtol=1e-4)
    assert true > 1.15 * box_only and without.bound < true        # the term is needed
    enc.switching = np.array([h * k])
    (bound,) = robot_sets.reaching_bounds(enc, [c2], [D], budget=3.0, rtol=1e-4)
    assert true * (1 - 1e-12) <= bound.bound <= true * 1.01 + 2 * slack
    assert bound.bound - without.bound >= h * k * abs(A) * (Mh / M - 1) * (1 - 1e-9)
    assert bound.estimate <= true * (1 + 1e-9)
    h = 0.01
    c = need(1.0) - box_only
    star = box_only / (1 - h * c)
    enc.spec = SimpleNamespace(coordinates=("swing",), path=None, switching=True)
    for k_check, status in ((1.02 * star, "proved"), (0.9 * box_only, "fails")):
        assert (need(h * k_check) < k_check) == (status == "proved")
        check = proved.reaching(enc, proved.Budget(5.0, 1), [c2], [k_check], [D], step=h)
        assert check.status == status, check.detail
        assert "U + M̂(q)·Z" in check.detail
