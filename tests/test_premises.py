"""psmc check --plant's verdicts: the b/b̂ sign check and the premises verified by one run
(verdicts/premises.py), each with a case where it holds and one where it fails; actuator limits
([actuator] of a spec) applied by the Plant FMU. Specs are variants of tests/plants/pendulum.toml."""
import json
import math
import re
from pathlib import Path

import pytest

from psmc_cosim.analysis import bounds
from psmc_cosim.cli import main
from psmc_cosim.plants import generate, spec
from psmc_cosim.verdicts import plant_conditions, premises, visited
from psmc_cosim.plants.load import load as load_spec

PENDULUM = Path(__file__).resolve().parent / "plants" / "pendulum.toml"
EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "plants"
GAINS = {"c1": 1e4, "c2": 10.0}


@pytest.fixture(autouse=True)
def _use_session_fmus(fmu_dir, monkeypatch):
    monkeypatch.setattr("psmc_cosim.building.build.DEFAULT_BUILD_DIR", fmu_dir)


def variant(tmp_path, name, *replacements, text=None):
    """pendulum.toml with each (old, new) replaced (each old must be there) under a new name."""
    text = PENDULUM.read_text() if text is None else text
    for old, new in replacements:
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / f"{name}.toml"
    path.write_text(re.sub(r'(?m)^name = ".*"$', f'name = "{name}"', text, count=1))
    return path


FLIPPED = ('b = "1/(m*l**2)"', 'b = "-1/(m*l**2)"')


def check(capsys, path, *extra):
    code = main(["check", "--c1", "1e4", "--c2", "10", "--plant", str(path), *extra])
    return code, capsys.readouterr()


def by_key(items):
    return {c.key: c for c in items}


# ---------------------------------------------------------------- the sign of b/b̂
def test_sign_check_holds_with_one_sign_and_fails_with_the_other(tmp_path):
    same = plant_conditions.same_sign(load_spec(PENDULUM), 1.0)
    assert same.holds is True and same.value == pytest.approx(1.1)      # b/b̂ = m_hat/m
    flipped = plant_conditions.same_sign(load_spec(variant(tmp_path, "Flipped", FLIPPED)), 1.0)
    assert flipped.holds is False and flipped.value == pytest.approx(-1.1)
    assert "feeds back positively" in flipped.detail


def test_sign_check_samples_t_over_the_horizon(tmp_path):
    """b = cos(t)/(m l^2) keeps its sign on [0, 1] s and changes it before t = 2 s."""
    path = variant(tmp_path, "Turning", ('b = "1/(m*l**2)"', 'b = "cos(t)/(m*l**2)"'))
    loaded = load_spec(path)
    assert plant_conditions.same_sign(loaded, 1.0).holds is True
    assert plant_conditions.same_sign(loaded, 2.0).holds is False


def test_check_exits_1_naming_a_sign_flipped_b(tmp_path, capsys):
    code, out = check(capsys, variant(tmp_path, "Flipped", FLIPPED), "--horizon", "0.2")
    assert code == 1
    assert "FAILS        b and b̂ of one sign" in out.out and "the loop feeds back positively" in out.out


# ---------------------------------------------------------------- the premise run
def test_a_run_inside_its_ranges_exits_0_with_every_premise_held(capsys):
    code, out = check(capsys, PENDULUM, "--horizon", "0.5", "--json")
    data = json.loads(out.out)
    assert code == 0 and data["premise_run"] is True
    assert {p["key"]: p["holds"] for p in data["premises"]} == dict.fromkeys(premises.PREMISES, True)
    assert all(c["premises_held"] is True for c in data["conditions_on_run"])


def test_a_reference_beyond_the_range_exits_1_naming_the_premise_and_the_time(tmp_path, capsys):
    """q_d = 0.8 - 0.3 cos(pi t) crosses q = 1 at t = acos(-2/3)/pi = 0.7323 s: q leaves there."""
    path = variant(tmp_path, "Wide", ("offset = 0.0", "offset = 0.8"), ("q0 = -0.3", "q0 = 0.5"))
    code, out = check(capsys, path, "--horizon", "1.0", "--json")
    assert code == 1
    failed = {p["key"]: p for p in json.loads(out.out)["premises"] if p["holds"] is False}
    assert set(failed) == {"range_q"}
    assert failed["range_q"]["at"] == pytest.approx(math.acos(-2 / 3) / math.pi, abs=0.01)
    code, out = check(capsys, path, "--horizon", "1.0")
    assert "FAILS        premise: q stayed in operating_range.q: q left [-1, 1] at t = 0.73" in out.out
    assert "PREMISE FAILED  reaching" in out.out


def test_qd_and_u_outside_their_ranges_fail_their_premises_each_at_its_time(tmp_path, fmu_dir):
    """q̇_d = 0.3 pi sin(pi t) passes 0.5 rad/s at t = asin(0.5/(0.3 pi))/pi = 0.178 s; u peaks at
    about 0.87 N m, outside [-0.5, 0.5] (u leaves first); q stays in its range."""
    narrow = load_spec(variant(tmp_path, "Narrow", ("qd = [-3.0, 3.0]", "qd = [-0.5, 0.5]"),
                               ("u = [-20.0, 20.0]", "u = [-0.5, 0.5]")))
    found = by_key(premises.verify(narrow, generate.register(narrow), GAINS, 1e-5, 0.3, fmu_dir))
    assert found["range_q"].holds is True
    assert found["range_qd"].holds is False and "after u did" in found["range_qd"].detail
    assert found["range_qd"].at == pytest.approx(math.asin(0.5 / (0.3 * math.pi)) / math.pi, abs=0.005)
    assert found["range_u"].holds is False and 0 < found["range_u"].at < found["range_qd"].at
    assert "first" in found["range_u"].detail


def test_a_sign_flipped_run_diverges_and_fails_the_divergence_premise(tmp_path, fmu_dir):
    flipped = load_spec(variant(tmp_path, "Flipped", FLIPPED))
    found = by_key(premises.verify(flipped, generate.register(flipped), GAINS, 1e-5, 1.0, fmu_dir))
    assert found["no_divergence"].holds is False and "diverged" in found["no_divergence"].detail
    assert 0 < found["no_divergence"].at < 1.0
    assert found["sampled_bound"].holds is None  # not meaningful on a run that stopped


def test_no_run_says_the_premises_were_not_verified(tmp_path, capsys):
    code, out = check(capsys, variant(tmp_path, "Wide", ("offset = 0.0", "offset = 0.8")), "--no-run")
    assert code == 0 and "premise run" not in out.out
    assert out.out.count("\n  not verified ") == len(plant_conditions.evaluate_all(load_spec(PENDULUM), c2=10, k=1e5, D=1, P=1e4,
                                                                    step=1e-5))


# ---------------------------------------------------------------- the premises as functions of a run's row
ROW = {"min_q": -0.3, "max_q": 0.3, "min_qd": 0.0, "max_qd": 0.9, "min_u": -0.9, "max_u": 0.9, "box_exit_time": -1.0,
       "box_exit_signal": 0.0, "box_exit_q": -1.0, "box_exit_qd": -1.0, "box_exit_u": -1.0, "s_exit_time": -1.0,
       "reaching_time": 1e-4, "sup_s": 1.0, "sup_gd": 50.0, "sup_g": 6.0, "sup_acc": 1e4,
       "sup_slip": 0.1, "sup_qdd": 10.0, "reason": ""}
PSMC = {"P": 1e4, "D": 1.0, "c1": 1e4, "k": 1e5, "lambda": 1.0}


def _B(loaded, row, h=1e-5):
    b_hat = visited.sup_b_hat(loaded, {"m_hat": 1.1, "l_hat": 0.5, "g_hat": 9.81} | PSMC, row)
    W = bounds.step_perturbation(h, row["sup_gd"], row["sup_g"], 1e4, 1.0, 1e4, b_hat, row["sup_acc"], row["sup_slip"],
                                 row["sup_qdd"])
    return bounds.sampled_bound(h, 1e5, 1.0, W)


@pytest.mark.parametrize("factor,holds", [(0.99, True), (1.0, True), (1.01, False)])
def test_sampled_bound_premise_compares_sup_s_with_B(factor, holds):
    loaded = load_spec(PENDULUM)
    row = ROW | {"sup_s": factor * _B(loaded, ROW)}
    p = premises.sampled_bound_premise(loaded, row, {"m_hat": 1.1, "l_hat": 0.5, "g_hat": 9.81} | PSMC, 1e-5)
    assert p.holds is holds


def test_sampled_bound_premise_fails_when_s_never_reached_0():
    loaded = load_spec(PENDULUM)
    p = premises.sampled_bound_premise(loaded, ROW | {"reaching_time": math.inf}, PSMC | {"m_hat": 1.1, "l_hat": 0.5,
                                                                                          "g_hat": 9.81}, 1e-5)
    assert p.holds is False and "never reached" in p.detail


@pytest.mark.parametrize("signal,code,low,high", [("q", 1, -1.0, 1.0), ("qd", 2, -3.0, 3.0), ("u", 3, -20.0, 20.0)])
def test_range_premise_on_the_face_holds_and_past_it_fails(signal, code, low, high):
    loaded = load_spec(PENDULUM)
    on_face = ROW | {f"min_{signal}": low, f"max_{signal}": high}
    assert premises.range_premise(loaded, on_face, signal).holds is True
    past = on_face | {f"max_{signal}": high * 1.001, "box_exit_time": 0.25, "box_exit_signal": float(code),
                      f"box_exit_{signal}": 0.25}
    p = premises.range_premise(loaded, past, signal)
    assert p.holds is False and p.value == p.at == 0.25 and "t = 0.25 s, first" in p.detail
    below = on_face | {f"min_{signal}": low * 1.001, "box_exit_time": 0.125, "box_exit_signal": float(code % 3 + 1),
                       f"box_exit_{signal}": 0.5}
    p = premises.range_premise(loaded, below, signal)
    assert p.holds is False and p.at == 0.5 and "after" in p.detail    # after another signal left


def test_divergence_premise():
    assert premises.divergence_premise(ROW).holds is True
    p = premises.divergence_premise(ROW | {"reason": "diverged: |plant.q| > 21 m at t = 0.5 s", "diverged_at": 0.5})
    assert p.holds is False and p.value == 0.5


def test_on_run_names_the_failed_premise_of_each_condition():
    conditions = plant_conditions.evaluate_all(load_spec(PENDULUM), c2=10, k=1e5, D=1, P=1e4, step=1e-5)
    found = [plant_conditions.PlantCheck(f"premise {k}", k != "range_u", 0.1 if k == "range_u" else None, "", k)
             for k in premises.PREMISES]
    held = {c.key: ok for c, ok, _ in premises.on_run(conditions, found)}
    assert held == {"sign": True, "b_hat": True, "dfhat1_dx4": True, "reaching": False, "sampling": True}


# ---------------------------------------------------------------- actuator limits
def test_actuator_limits_are_applied_by_the_plant_and_known_to_the_psmc(tmp_path, fmu_dir):
    """With [actuator] = [-0.5, 0.5] the u the PSMC sends never leaves it and hits both ends
    exactly (it asks for about ±0.87 N m); saturated, the loop no longer tracks and sup|s| leaves
    the sampled bound (the premise run says so); the Plant FMU clips any u it is given."""
    from psmc_cosim.building.build import ensure_fmu
    from psmc_cosim.cosim.slave import Slave

    path = variant(tmp_path, "Limited", ("u_min = -20.0", "u_min = -0.5"), ("u_max = 20.0", "u_max = 0.5"),
                   ("u = [-20.0, 20.0]", "u = [-0.5, 0.5]"))
    loaded = load_spec(path)
    assert loaded.actuator == (-0.5, 0.5)
    names = generate.register(loaded)
    row, psmc = premises.run_premise_loop(loaded, names, GAINS, 1e-5, 1.0, fmu_dir)
    assert (row["min_u"], row["max_u"]) == (-0.5, 0.5)
    found = by_key(premises.premise_checks(loaded, row, psmc, 1e-5))
    assert found["range_u"].holds is True and found["range_q"].holds is True
    assert found["sampled_bound"].holds is False
    # verify() finds when |s| first exceeded B: after the reaching time, before the horizon
    again = by_key(premises.verify(loaded, names, GAINS, 1e-5, 1.0, fmu_dir))["sampled_bound"]
    assert again.holds is False and row["reaching_time"] < again.at < 1.0 and f"first at t = {again.at:.6g} s" in again.detail
    plant = Slave(str(ensure_fmu(names["Plant"], 2, fmu_dir)), "plant")
    try:
        plant.initialize()
        plant.call("exitInitializationMode")
        from psmc_cosim.building.components import load
        vr = {v.name: v.vr for v in load(names["Plant"]).variables}
        for u, applied in ((3.0, 0.5), (-3.0, -0.5), (0.25, 0.25)):
            plant.call("setReal", [vr["u"]], [u])
            assert plant.call("getReal", [vr["u_applied"]]) == [applied]
    finally:
        plant.free()


BAD_LIMITS = [
    ("u_min = -20.0", "u_min = 30.0", "actuator.u_min: 30 must be < actuator.u_max 20"),
    ("u_min = -20.0", "u_min = 20.0", "actuator.u_min: 20 must be < actuator.u_max 20"),
    ("u_min = -20.0", "u_min = nan", "actuator.u_min: must be a finite number"),
    ("u_max = 20.0", "u_max = inf", "actuator.u_max: must be a finite number"),
    ("u_max = 20.0", 'u_max = "big"', "actuator.u_max: must be a finite number"),
    ("u_max = 20.0", "u_top = 20.0", "actuator.u_top: unknown key; allowed: u_max, u_min"),
]


@pytest.mark.parametrize("old,new,message", BAD_LIMITS, ids=[b[1] for b in BAD_LIMITS])
def test_a_bad_actuator_limit_is_one_line_exit_2(tmp_path, capsys, old, new, message):
    path = variant(tmp_path, "Bad", (old, new))
    with pytest.raises(spec.SpecError, match=message):
        load_spec(path)
    code, out = check(capsys, path)
    assert code == 2 and message in out.err and out.err.count("\n") == 1 and "Traceback" not in out.err


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "abc"])
def test_a_bad_horizon_is_one_line_exit_2(capsys, value):
    code, out = check(capsys, PENDULUM, "--horizon", value)
    assert code == 2 and "--horizon must be a finite number > 0" in out.err and out.err.count("\n") == 1


# ---------------------------------------------------------------- the shipped specs
SHIPPED = ("underwater", "maglev", "duffing")


@pytest.mark.parametrize("name", SHIPPED)
def test_each_shipped_spec_verdict_is_what_its_run_shows(name, capsys):
    """Every condition holds and its run (1 s) stays in its ranges: exit 0, every premise held."""
    code, out = check(capsys, EXAMPLES / f"{name}.toml", "--horizon", "1", "--json")
    data = json.loads(out.out)
    held = {p["key"]: p["holds"] for p in data["premises"]}
    assert held == dict.fromkeys(premises.PREMISES, True), data["premises"]
    assert code == 0


@pytest.mark.parametrize("name,undo,signal", [
    ("maglev", (("u_min = 0.0\n", ""), ("q0 = 0.012", "q0 = 0.015")), "range_u"),
    ("duffing", (("q0 = -0.5", "q0 = 0.0"),), "range_qd"),
])
def test_the_shipped_specs_as_they_were_fail_their_premises(tmp_path, capsys, name, undo, signal):
    """The maglev without u_min = 0 and starting off its reference drives u below 0; the duffing
    starting 0.5 m off its reference drives q̇ out of ±3: exit 1 naming the premise."""
    path = variant(tmp_path, f"Old{name.capitalize()}", *undo, text=(EXAMPLES / f"{name}.toml").read_text())
    code, out = check(capsys, path, "--horizon", "0.5", "--json")
    failed = {p["key"] for p in json.loads(out.out)["premises"] if p["holds"] is False}
    assert code == 1 and signal in failed, failed


def test_the_report_premise_table_has_the_check_verdicts(tmp_path, fmu_dir):
    """report/premise_table.rows and its template block: the same verdicts as psmc check --plant."""
    import jinja2

    from psmc_cosim.report import premise_table

    loaded = load_spec(variant(tmp_path, "WideReport", ("offset = 0.0", "offset = 0.8"), ("q0 = -0.3", "q0 = 0.5")))
    table = premise_table.rows(loaded, generate.register(loaded), quick=True, fmu_dir=fmu_dir)
    assert [r["verdict"] for r in table["premises"]] == ["fails", "holds", "holds", "holds", "holds"]
    assert {r["premise"] for r in table["conditions"]} == {"FAILED", "held"}
    env = jinja2.Environment(loader=jinja2.PackageLoader("psmc_cosim", "templates"), autoescape=True)
    env.filters["g"] = lambda x: f"{x:g}"
    html = env.get_template("premises.html.j2").render(premise_table=table)
    assert 'id="premise-run"' in html and html.count('class="fails">fails') == 1


def test_a_sweep_of_a_range_metric_connects_the_monitor_qd():
    """min_qd and box_exit_qd need the Monitor's qd: their group connects plant.qd (else qd = 0)."""
    from psmc_cosim.cosim import scenarios
    from psmc_cosim.cosim.system import with_monitor
    from psmc_cosim.sweep.spec import METRICS, monitor_groups

    assert {"min_q", "max_u", "box_exit_time", "box_exit_signal", "box_exit_qd", "s_exit_time"} <= set(METRICS)
    groups = monitor_groups(["max_e1", "min_qd", "box_exit_qd"])
    assert groups == ("range",)
    system = with_monitor(scenarios.get("sine").system(), groups=groups)
    assert ("plant.qd", "monitor.qd") in system.connections
    assert ("plant.qd", "monitor.qd") not in with_monitor(scenarios.get("sine").system(), groups=()).connections


def test_a_non_finite_value_is_null_in_json():
    """An infinite B (lambda = 0 and W > k h) must not break --json (allow_nan=False)."""
    data = plant_conditions.PlantCheck("premise: sup|s|", False, math.inf, "B = inf", "sampled_bound", 0.5).to_dict()
    assert json.loads(json.dumps(data, allow_nan=False)) == {"name": "premise: sup|s|", "key": "sampled_bound",
                                                             "holds": False, "value": None, "detail": "B = inf",
                                                             "at": 0.5}


def test_an_infinite_sampled_bound_is_not_a_verified_premise():
    loaded = load_spec(PENDULUM)
    estimates = {"m_hat": 1.1, "l_hat": 0.5, "g_hat": 9.81}
    p = premises.sampled_bound_premise(loaded, ROW | {"sup_gd": 1e9}, estimates | PSMC | {"lambda": 0.0}, 1e-5)
    assert p.holds is None and p.value == math.inf and "infinite" in p.detail
