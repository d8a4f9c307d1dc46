"""The premises of ``psmc check --plant`` per coordinate, evaluated on synthetic Monitor rows
(``min_q[2]``, ``sup_s[1]``, ... as the n-DOF Monitor names its outputs: contract section 4),
the sampled bound B and the e1 bound κ‖g‖₁ with expected numbers worked out here (by hand, or
by integrating the impulse response with numpy), and ``psmc check`` for an n-DOF spec: gains
per coordinate, M per coordinate, the overall verdict last. No co-simulation, no FMU build.

benchmarks/mutate_checks.py runs this file for verdicts/premises.py."""
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from psmc_cosim import figures
from psmc_cosim.cli import main
from psmc_cosim.cosim import scenarios
from psmc_cosim.plants.load import load
from psmc_cosim.report import bound_claims
from psmc_cosim.report.records import Outcome
from psmc_cosim.verdicts import gains, overall, plant_conditions, premises

from test_verdicts_ndof import COUPLED, Vec

up, down = (lambda x: math.nextafter(x, math.inf)), (lambda x: math.nextafter(x, -math.inf))
PENDULUM = Path(__file__).resolve().parent / "plants" / "pendulum.toml"


# ---------------------------------------------------------------- scalar bounds, worked out independently
ROW = {"min_q": -0.3, "max_q": 0.3, "min_qd": 0.0, "max_qd": 0.9, "min_u": -0.9, "max_u": 0.9, "box_exit_time": -1.0,
       "box_exit_signal": 0.0, "box_exit_q": -1.0, "box_exit_qd": -1.0, "box_exit_u": -1.0, "s_exit_time": -1.0,
       "reaching_time": 1e-4, "sup_s": 1.0, "sup_gd": 50.0, "sup_g": 6.0, "sup_acc": 1e4,
       "sup_slip": 0.1, "sup_qdd": 10.0, "reason": ""}
PSMC = {"P": 1e4, "D": 1.0, "c1": 1e4, "k": 1e5, "lambda": 1.0, "m_hat": 1.1, "l_hat": 0.5, "g_hat": 9.81}
# By hand: b̂ = 1/(m̂ l̂²) = 1/(1.1·0.25) = 40/11, h = 1e-5, k h = 1, and
#   W = h sup_gd + h²/2 [(P b̂ + g D b̂) sup_acc + g P b̂ sup_slip + (c1 + P b̂) sup_qdd]
#     = 5e-4 + 0.5e-10 (4 002 400 000 + 240 000 + 5 100 000)/11 = 5e-4 + 0.5e-10 · 364 340 000 = 0.018717
#   W < k h, so B = k h + W = 1.018717.
B_PENDULUM = 1.018717


@pytest.mark.parametrize("factor,holds", [(1 - 1e-9, True), (1 + 1e-9, False)])
def test_sampled_bound_of_the_pendulum_row_is_the_hand_computed_b(factor, holds):
    loaded = load(PENDULUM)
    p = premises.sampled_bound_premise(loaded, ROW | {"sup_s": factor * B_PENDULUM}, PSMC, 1e-5)
    assert p.value == pytest.approx(B_PENDULUM, rel=1e-12) and p.holds is holds


def impulse_l1_by_integration(c1, c2, dt=2e-6):
    """‖g‖₁ of g(t) = e^(−σt) sin(ω_d t)/ω_d (σ = c2/2, ω_d = √(c1 − σ²)) on [0, 40/σ] (e^-40 left
    out) by the trapezoid rule: independent of python-control and of analysis/responses.py."""
    sigma = c2 / 2.0
    omega = math.sqrt(c1 - sigma * sigma)
    t = np.arange(0.0, 40.0 / sigma, dt)
    g = np.abs(np.exp(-sigma * t) * np.sin(omega * t) / omega)
    return float(dt * (g.sum() - 0.5 * (g[0] + g[-1])))


@pytest.mark.parametrize("factor,holds", [(1 - 1e-5, True), (1 + 1e-5, False)])
def test_e_bound_row_is_kappa_times_the_integrated_l1_norm(factor, holds):
    """The sine run's surface is the paper's, c1 = 1e4, c2 = 10; κ = 0.01."""
    run = scenarios.Run("sine", "sine", 2.0, 2.0)
    system = run.system()
    assert (system.get("controller.c1"), system.get("controller.c2")) == (1e4, 10.0)
    bound = 0.01 * impulse_l1_by_integration(1e4, 10.0)
    t = np.linspace(0.0, 2.0, 201)
    frame = pd.DataFrame({"plant.q": np.zeros_like(t)}, index=pd.Index(t, name="time"))
    o = Outcome(run, frame, None, monitor=dict(reaching_time=0.1, jumps=0, kappa=0.01, sup_e1_settled=factor * bound))
    with figures.deferring():
        row = bound_claims.e_bound_row(o, False)
    assert row["bound"] == pytest.approx(bound, rel=1e-6) and row["holds"] is holds


# ---------------------------------------------------------------- per-coordinate premises
ARM = Vec(B_hat=lambda q, qd: np.array([[2.0, 0.0], [0.5, 1.0]]), q=(-1.0, 1.0), qd=(-3.0, 3.0), u=(-5.0, 5.0))
PER = {"min_q": -0.5, "max_q": 0.5, "min_qd": -1.0, "max_qd": 1.0, "min_u": -2.0, "max_u": 2.0, "box_exit_q": -1.0,
       "box_exit_qd": -1.0, "box_exit_u": -1.0, "s_exit_time": -1.0, "reaching_time": 0.01, "sup_s": 0.1,
       "sup_gd": 2.0, "sup_g": 3.0, "sup_acc": 10.0, "sup_slip": 1.0, "sup_qdd": 1.0}
ROW2 = {f"{k}[{i}]": v for k, v in PER.items() for i in (1, 2)} | {"box_exit_time": -1.0, "box_exit_signal": 0.0,
                                                                   "reason": ""}
GAINS2 = {f"{k}[{i}]": v for k, v in dict(P=4.0, D=1.0, c1=5.0, k=10.0, **{"lambda": 1.0}).items() for i in (1, 2)}
# By hand, h = 0.01, k h = 0.1, the joints coupled through B̄ = |B̂| = [[2, 0], [0.5, 1]]
# (analysis.bounds.coupled_step_perturbation): W_i = h sup_gd + h²/2 [Σ_j B̄_ij P_j acc_j
# + ḡ_i max_l Σ_j B̄_lj (D_j acc_j + P_j slip_j) + c1_i qdd_i + Σ_j B̄_ij P_j qdd_j], with
# max_l Σ_j B̄_lj (1·10 + 4·1) = max(2, 1.5)·14 = 28:
#   i = 1: W = 0.02 + 0.5e-4 [2·40 + 3·28 + 5 + 2·4] = 0.02 + 0.5e-4·177 = 0.02885, B = 0.12885
#   i = 2: W = 0.02 + 0.5e-4 [1.5·40 + 3·28 + 5 + 1.5·4] = 0.02 + 0.5e-4·155 = 0.02775, B = 0.12775
# (each coordinate's own row sum alone would give i = 2: 0.0267, no bound once joint 1 couples in)
B2 = (0.12885, 0.12775)


def test_needed_names_each_coordinates_metric_once():
    names = premises.needed(2)
    assert "sup_s[1]" in names and "sup_s[2]" in names and "sup_s" not in names
    assert names.count("box_exit_time") == 1 and "box_exit_time[1]" not in names
    assert premises.needed(1) == premises.NEEDED


def test_sampled_bounds_per_coordinate_are_the_hand_computed_ones():
    assert premises.sampled_bounds(ARM, ROW2, GAINS2, 0.01) == [pytest.approx(b, rel=1e-12) for b in B2]


@pytest.mark.parametrize("i", [1, 2])
@pytest.mark.parametrize("factor,holds", [(1 - 1e-9, True), (1 + 1e-9, False)])
def test_sampled_bound_premise_per_coordinate(i, factor, holds):
    row = ROW2 | {f"sup_s[{i}]": factor * B2[i - 1], f"s_exit_time[{i}]": 0.5}
    p = premises.sampled_bound_premise(ARM, row, GAINS2, 0.01)
    assert p.holds is holds and p.key == "sampled_bound"
    assert [c["holds"] for c in p.coordinates] == [holds if j == i else True for j in (1, 2)]
    if not holds:
        assert p.at == 0.5 and p.detail.startswith(f"q[{i}] ({ARM.coordinates[i - 1]}): |s| exceeded B first")


def test_sampled_bound_premise_fails_when_one_coordinate_never_reached_0():
    p = premises.sampled_bound_premise(ARM, ROW2 | {"reaching_time[2]": math.inf}, GAINS2, 0.01)
    assert p.holds is False and "q[2] (elbow): s never reached 0" in p.detail
    assert premises.sampled_bound_premise(ARM, ROW2 | {"reason": "diverged"}, GAINS2, 0.01).holds is None


@pytest.mark.parametrize("signal,low,high", [("q", -1.0, 1.0), ("qd", -3.0, 3.0), ("u", -5.0, 5.0)])
@pytest.mark.parametrize("i", [1, 2])
def test_range_premise_per_coordinate_on_the_face_holds_and_past_it_fails(signal, low, high, i):
    on_face = ROW2 | {f"min_{signal}[{i}]": low, f"max_{signal}[{i}]": high}
    assert premises.range_premise(ARM, on_face, signal).holds is True
    for past in ({f"min_{signal}[{i}]": down(low)}, {f"max_{signal}[{i}]": up(high)}):
        p = premises.range_premise(ARM, on_face | past, signal)
        assert p.holds is False and p.at is None and p.coordinates[i - 1]["holds"] is False
        assert p.coordinates[2 - i]["holds"] is True and p.detail.startswith(f"q[{i}]")


def test_range_premise_names_the_coordinate_that_left_first_and_the_earliest_time():
    # box_exit_signal 4 = 3 (2 - 1) + 1: q of coordinate 2 left its box first (the Monitor's code)
    row = ROW2 | {"box_exit_signal": 4.0, "box_exit_time": 0.3, "box_exit_q[2]": 0.3, "max_q[2]": 1.5,
                  "box_exit_q[1]": 0.4, "min_q[1]": -1.2}
    p = premises.range_premise(ARM, row, "q")
    assert p.holds is False and p.at == p.value == 0.3
    first, second = p.detail.split("; q[")[:2]
    assert first.startswith("q[1] (shoulder): q left [-1, 1] at t = 0.4 s, after q[2] did (at t = 0.3 s)")
    assert second.startswith("2] (elbow): q left [-1, 1] at t = 0.3 s, first")


def test_premise_checks_per_coordinate_and_on_run():
    found = premises.premise_checks(ARM, ROW2, GAINS2, 0.01)
    assert [p.key for p in found] == list(premises.PREMISES) and all(p.holds is True for p in found)
    failed = premises.premise_checks(ARM, ROW2 | {"min_q[1]": math.nan}, GAINS2, 0.01)
    assert [p.holds for p in failed[:4]] == [None] * 4
    conditions = plant_conditions.evaluate_all(ARM, c2=10.0, k=1e3, D=1.0, P=1.0, step=0.01)
    broken = [plant_conditions.PlantCheck(p.name, p.key != "range_qd", None, "", p.key) for p in found]
    held = {c.key: h for c, h, _ in premises.on_run(conditions, broken)}
    assert held == {"sign": False, "b_hat": False, "dfhat1_dx4": False, "conditioning": False, "reaching": False,
                    "sampling": True}
    assert overall.ok(conditions, found) is all(c.holds is not False for c in conditions)


def test_element_gains():
    assert gains.element_gains({"c1": [1.0, 2.0], "k": 5.0, "surface": "literal", "D": np.array([3.0])}, 2) == {
        "c1[1]": 1.0, "c1[2]": 2.0, "k": 5.0, "surface": "literal", "D": 3.0}


# ---------------------------------------------------------------- psmc check for n coordinates
@pytest.fixture
def arm(monkeypatch):
    """``--plant arm.toml`` is the coupled 2-DOF Vec with its own gains (the spec branch's loader stand-in)."""
    spec = Vec(gains={"c1": np.array([1e4, 400.0]), "c2": np.array([10.0, 40.0])}, **COUPLED)
    monkeypatch.setattr("psmc_cosim.cli.check.load_plant", lambda args: (spec, {"PSMC": "PSMC"}))
    return spec


def check(capsys, *argv):
    code = main(["check", "--plant", "arm.toml", "--no-run", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_check_n_dof_uses_the_spec_gains_and_ends_with_the_verdict(arm, capsys):
    # the stand-in spec gives numeric functions only: nothing to enclose, so its conditions are "not proved" (exit 1)
    code, out, err = check(capsys, "--json", "--k", "100")
    data = json.loads(out)
    assert code == 1 and data["n"] == 2
    assert [c["c1"] for c in data["coordinates"]] == [1e4, 400.0]
    assert [c["omega_n"] for c in data["coordinates"]] == [pytest.approx(100.0), pytest.approx(20.0)]
    assert data["overall"]["ok"] is False and {c["status"] for c in data["plant_conditions"]} == {"not proved", "proved"}
    code, out, _ = check(capsys, "--k", "100")
    lines = out.splitlines()
    assert code == 1 and lines[-1].startswith("NOT PROVED: the plant condition")
    assert lines[0].startswith("coordinate q[1] (shoulder): OK: M is Hurwitz")


def test_check_n_dof_flags_per_coordinate_override_the_spec(arm, capsys):
    code, out, _ = check(capsys, "--json", "--c1", "1e4,-1", "--k", "100")
    data = json.loads(out)
    assert code == 1 and [c["hurwitz"] for c in data["coordinates"]] == [True, False]
    assert data["overall"]["verdict"].startswith("FAIL at q[2] (elbow): NOT HURWITZ")
    code, out, _ = check(capsys, "--c2", "7", "--k", "100", "--json")
    assert [c["c2"] for c in json.loads(out)["coordinates"]] == [7.0, 7.0]


@pytest.mark.parametrize("argv,message", [
    (("--c1", "1,2,3"), "--c1 has 3 values, the plant has n = 2 coordinates"),
    (("--k", "1,2,3"), "--k has 3 values, the plant has n = 2 coordinates"),
    (("--D", "1,-2"), "--D must be a finite number > 0, got '-2'"),
    (("--c2", "1,abc"), "--c2 must be a finite number"),
])
def test_check_n_dof_bad_gains_exit_2_naming_the_flag(arm, capsys, argv, message):
    code, out, err = check(capsys, *argv)
    assert code == 2 and out == "" and message in err and err.count("\n") == 1


def test_check_n_dof_reaching_fails_last_line_names_it(arm, capsys):
    code, out, _ = check(capsys, "--k", "4.5,100")
    row = next(line for line in out.splitlines() if "reaching:" in line)
    assert code == 1 and out.splitlines()[-1].startswith("NOT PROVED: the plant condition")   # no enclosure: sampled
    assert row.lstrip().startswith("NOT PROVED") and "q[1] (shoulder)" in row and "FAILS" in row


def test_check_scalar_plant_failure_is_the_last_line_not_ok(capsys):
    """The scalar case: a plant condition fails, exit 1, and the last line says so (not "OK: M is Hurwitz")."""
    code = main(["check", "--c1", "1e4", "--c2", "10", "--plant", str(PENDULUM), "--no-run", "--k", "1"])
    lines = capsys.readouterr().out.splitlines()
    assert code == 1 and lines[-1].startswith("FAIL: the plant condition 'reaching: k > W = sup|(c2 + J2)·d|' fails")
    assert not any(line.startswith("OK:") for line in lines)


def test_check_scalar_plant_takes_the_spec_gains_without_flags(capsys):
    code = main(["check", "--plant", str(PENDULUM), "--no-run", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and data["overall"]["ok"] is True and data["c1"] > 0 and data["c2"] > 0


# ---------------------------------------------------------------- times at t = 0 are times
def test_a_premise_failing_at_t_0_has_its_time():
    row = ROW2 | {"box_exit_signal": 4.0, "box_exit_time": 0.0, "box_exit_q[2]": 0.0}
    p = premises.range_premise(ARM, row, "q")
    assert p.holds is False and p.at == 0.0 and "at t = 0 s, first" in p.detail
    s = premises.sampled_bound_premise(ARM, ROW2 | {"sup_s[1]": 1.0, "s_exit_time[1]": 0.0}, GAINS2, 0.01)
    assert s.holds is False and s.at == 0.0 and s.value == pytest.approx(max(B2), rel=1e-12)
    assert premises.divergence_premise({"reason": "diverged", "diverged_at": 0.0}).at == 0.0
    assert premises.divergence_premise({"reason": "diverged", "diverged_at": -1.0}).at is None
    assert premises.sampled_bound_premise(ARM, ROW2 | {"sup_s[1]": 1.0}, GAINS2, 0.01).at is None


def test_check_without_a_plant_is_one_coordinate(capsys):
    assert main(["check", "--c1", "1e4,1e4", "--c2", "10"]) == 2
    err = capsys.readouterr().err
    assert "--c1 has 2 values, without --plant there is n = 1 coordinate" in err and err.count("\n") == 1
    assert main(["check", "--c2", "10"]) == 2 and "--c1 is required" in capsys.readouterr().err


def test_a_premise_time_is_the_earliest_known_one():
    """q[1] below its range on a sample the Monitor did not flag (no time), q[2] out at 0.3 s."""
    row = ROW2 | {"min_q[1]": -1.5, "box_exit_signal": 1.0, "box_exit_time": 0.3, "box_exit_q[2]": 0.3}
    p = premises.range_premise(ARM, row, "q")
    assert p.holds is False and p.at == 0.3 and [c["holds"] for c in p.coordinates] == [False, False]


@pytest.mark.parametrize("at,holds", [("B", True), ("above", False)])
def test_sampled_bound_premise_holds_at_b_itself(at, holds):
    loaded = load(PENDULUM)
    (B,) = premises.sampled_bounds(loaded, ROW, PSMC, 1e-5)
    assert B == pytest.approx(B_PENDULUM, rel=1e-12)
    p = premises.sampled_bound_premise(loaded, ROW | {"sup_s": B if at == "B" else up(B)}, PSMC, 1e-5)
    assert p.holds is holds
