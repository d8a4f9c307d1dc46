"""The operating set as the reference's tube (psmc_cosim/plants/tube.py), the import's --margin
and --uncertainty, and the premise run's range-exit message naming the margin to widen. The
expected numbers are worked out by hand here (a sine's span offset ± amplitude, its speed
2π·amplitude/period, its acceleration 4π²·amplitude/period²)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from psmc_cosim.cli import main
from psmc_cosim.plants import tube
from psmc_cosim.design import tube_bounds
from psmc_cosim.verdicts import premises

from test_premise_rows import ARM, ROW2

ARM3 = Path(__file__).parent / "robots" / "arm3.urdf"
SINES = {"shape": "sine", "amplitude": [0.2, 0.5], "offset": [1.0, -0.3], "period": [2.0, 2.0], "phase": [-math.pi / 2, 0.3]}


def test_the_tube_of_two_sines_is_their_span_and_speed_plus_the_margins():
    found = tube.operating_set(SINES, 2, margins=tube.Margins(q=0.05, qd=0.1, u=0.3))
    np.testing.assert_allclose(found["q"], [[0.75, 1.25], [-0.85, 0.25]], rtol=0, atol=1e-14)
    v = [2 * math.pi * 0.2 / 2.0, 2 * math.pi * 0.5 / 2.0]          # 0.2π, 0.5π rad/s
    np.testing.assert_allclose(found["qd"], [[-v[0] - 0.1, v[0] + 0.1], [-v[1] - 0.1, v[1] + 0.1]], rtol=0, atol=1e-14)
    assert found["u"] is None and found["u_ref"] is None


def test_the_u_tube_of_a_mass_and_a_constant_force():
    """u_ref = 2·q̈_d + 3 (a 2 kg mass pushed against 3 N): q̈_d spans ±A·ω² (ω = π), so u_ref
    spans 3 ± 2A·π²; δu = 0.3·(3 + 2Aπ²) + need, and the hold at the start (a point) is kept."""
    def inverse(q, qd, qdd):
        return 2.0 * qdd + 3.0
    found = tube.operating_set(SINES, 2, inverse, tube.Margins(u=0.3), need=[0.5, 0.0])
    peak = 2 * np.array([0.2, 0.5]) * math.pi ** 2
    np.testing.assert_allclose(found["u_ref"], np.stack([3 - peak, 3 + peak], 1), rtol=1e-12)
    delta = 0.3 * (3 + peak) + [0.5, 0.0]
    np.testing.assert_allclose(found["u"], np.stack([3 - peak - delta, 3 + peak + delta], 1), rtol=1e-12)
    held = tube.operating_set(SINES, 2, inverse, tube.Margins(u=0.0), points=[[-20.0], [3.0]])
    assert held["u"][0, 0] == -20.0 and held["u"][1, 0] == pytest.approx(3 - peak[1], rel=1e-12)


def test_square_and_gap_shapes():
    """A square wave has zero derivatives (q̇ = 0 ± δv); a gap's zero (t in [3, 5) s) joins the span."""
    square = tube.operating_set({"shape": "square", "amplitude": 0.4, "offset": 1.0, "period": 2.0}, 1,
                                margins=tube.Margins(q=0.0, qd=0.2))
    np.testing.assert_array_equal(square["q"], [[0.6, 1.4]])
    np.testing.assert_array_equal(square["qd"], [[-0.2, 0.2]])
    gap = tube.operating_set({"shape": "gap", "amplitude": 0.1, "offset": 1.0, "period": 2.0}, 1,
                             margins=tube.Margins(q=0.0, qd=0.0))
    assert gap["q"][0, 0] == 0.0 and gap["q"][0, 1] == pytest.approx(1.1, abs=1e-12)


def test_the_tube_is_intersected_with_the_hard_limits():
    limits = {"q": [[0.8, 1.1], [-np.inf, np.inf]], "qd": [[-0.5, 0.5], [-10.0, 10.0]]}
    found = tube.operating_set(SINES, 2, margins=tube.Margins(q=0.05, qd=0.1), limits=limits)
    np.testing.assert_allclose(found["q"], [[0.8, 1.1], [-0.85, 0.25]], atol=1e-14)
    np.testing.assert_allclose(found["qd"][0], [-0.5, 0.5])
    with pytest.raises(tube.TubeError, match=r"tube of q\[1\] \[0.75, 1.25\] lies outside its limits \[2, 3\]"):
        tube.operating_set(SINES, 2, limits={"q": [[2.0, 3.0], [-1.0, 1.0]]})


@pytest.mark.parametrize("text,expected", [
    ("q=0.1", tube.Margins(q=0.1)), ("q=0.1,qd=0.3,u=0", tube.Margins(0.1, 0.3, 0.0)), ("u = 1", tube.Margins(u=1.0))])
def test_margins_parse(text, expected):
    assert tube.parse_margins(text) == expected
    assert tube.parse_margins(expected.text()) == expected


@pytest.mark.parametrize("text,problem", [
    ("x=1", "'x=1' is not KEY=VALUE"), ("q", "'q' is not KEY=VALUE"), ("q=abc", "q='abc' is not a number"),
    ("q=-1", "q must be a finite number >= 0"), ("qd=inf", "qd must be a finite number >= 0"),
    ("q=1,q=2", "q given twice"), ("", "'' is not KEY=VALUE")])
def test_bad_margins_name_the_flag_and_the_form(text, problem, tmp_path, capsys):
    with pytest.raises(tube.TubeError) as info:
        tube.parse_margins(text)
    assert problem in str(info.value) and "expected --margin q=RAD,qd=RAD_PER_S,u=FRACTION" in str(info.value)
    assert main(["plant", "import", str(ARM3), "--out", str(tmp_path / "a.toml"), "--margin", text]) == 2
    err = capsys.readouterr().err
    assert "--margin" in err and problem in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "a.toml").exists()


@pytest.mark.parametrize("text,problem", [
    ("mass=1.5", "mass must be in [0, 1), got 1.5"), ("mass=-0.1", "mass must be in [0, 1)"),
    ("payload=-1", "payload must be a finite number >= 0"), ("payload=inf", "payload must be"),
    ("mass=x", "mass='x' is not a number"), ("inertia=0.1", "'inertia=0.1' is not KEY=VALUE with KEY one of mass, payload"),
    ("mass=0.1,mass=0.2", "mass given twice")])
def test_bad_uncertainty_exits_2(text, problem, tmp_path, capsys):
    assert main(["plant", "import", str(ARM3), "--out", str(tmp_path / "a.toml"), "--uncertainty", text]) == 2
    err = capsys.readouterr().err
    assert "--uncertainty" in err and problem in err and "mass=FRACTION,payload=KG" in err and "Traceback" not in err


@pytest.mark.parametrize("value,allowed,holds", [
    (0.0, tube.Allowed(), True), (-1e-300, tube.Allowed(), False), (1e308, tube.Allowed(), True),
    (math.inf, tube.Allowed(), False), (math.nan, tube.Allowed(), False),
    (1.0, tube.Allowed(0.0, 1.0), True), (1.0, tube.Allowed(0.0, 1.0, open_hi=True), False),
    (0.999, tube.Allowed(0.0, 1.0, open_hi=True), True), (-0.5, tube.Allowed(-1.0, 1.0), True)])
def test_the_shared_keyed_parser_takes_exactly_the_allowed_range(value, allowed, holds):
    """tube.parse_keyed serves --margin and --uncertainty: a value outside its key's range (ends
    as stated: [lo, hi] or [lo, hi)) is refused naming the flag, the key and the range."""
    text = f"x={value!r}"
    if holds:
        assert tube.parse_keyed(text, "--flag", {"x": allowed}, "FORM") == {"x": value}
        return
    with pytest.raises(tube.TubeError) as info:
        tube.parse_keyed(text, "--flag", {"x": allowed}, "FORM")
    message = str(info.value)
    assert message.startswith(f"--flag {text!r}: x must be ") and message.endswith("; expected FORM")
    assert allowed.text() in message


def test_the_keyed_parser_raises_the_callers_error():
    assert tube.Allowed(0.0, 1.0, open_hi=True).text() == "in [0, 1)" and tube.Allowed(2.0).text() == "a finite number >= 2"
    with pytest.raises(tube_bounds.UncertaintyError, match=r"--uncertainty 'mass=1': mass must be in \[0, 1\), got 1;"):
        tube_bounds.parse_uncertainty("mass=1")
    assert tube_bounds.parse_uncertainty("payload=2") == tube_bounds.Uncertainty(mass=0.1, payload=2.0)


def test_the_stated_margins_are_read_back(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("# a spec\n# " + tube.margins_line(tube.Margins(0.1, 0.4, 0.5)) + "\nname = 'X'\n", encoding="utf-8")
    assert tube.stated_margins(path) == tube.Margins(0.1, 0.4, 0.5)
    assert tube.stated_margins(tmp_path / "none.toml") is None and tube.stated_margins(None) is None


class _Stated:
    """ARM (test_premise_rows's stand-in spec) with a spec file that states its margins."""

    def __init__(self, path):
        self.path, self._arm = path, ARM

    def __getattr__(self, name):
        return getattr(self._arm, name)


def test_the_range_exit_names_the_coordinate_the_time_and_the_margin(tmp_path):
    row = ROW2 | {"box_exit_signal": 5.0, "box_exit_time": 0.06, "box_exit_qd[2]": 0.06, "max_qd[2]": 3.5}
    # box_exit_signal 5 = 3 (2 - 1) + 2: qd of coordinate 2 left first (the Monitor's code)
    hand = premises.range_premise(ARM, row, "qd")
    assert hand.holds is False and hand.at == 0.06
    assert hand.detail.startswith("q[2] (elbow): qd left [-3, 3] at t = 0.06 s, first: widen operating_range.qd;")
    path = tmp_path / "arm.toml"
    path.write_text("# " + tube.margins_line(tube.Margins(qd=0.2)) + "\n", encoding="utf-8")
    stated = premises.range_premise(_Stated(path), row, "qd")
    assert stated.detail.startswith("q[2] (elbow): qd left [-3, 3] at t = 0.06 s, first: "
                                    "widen --margin qd of psmc plant import (now 0.2, absolute);")
    u_row = row | {"box_exit_u[1]": 0.5, "max_u[1]": 6.0}
    assert "u left [-5, 5] at t = 0.5 s, after qd[2] did (at t = 0.06 s): widen --margin u of psmc plant import " \
           "(now 0.3, relative)" in premises.range_premise(_Stated(path), u_row, "u").detail


def test_the_import_writes_the_tube_with_its_margins(tmp_path):
    """arm3's joint 2: limits [-1.5, 1.8], a 0.3 rad sine about 0.15 of period 2 s; with --margin
    q=0.1,qd=0.5 its q range is [-0.25, 0.55] and its qd range ±(0.3π + 0.5); the u range holds
    the model's torque along the reference and the effort limits clip it."""
    out = tmp_path / "arm3.toml"
    assert main(["plant", "import", str(ARM3), "--out", str(out), "--margin", "q=0.1,qd=0.5", "--sampled-k", "--no-premise-run"]) == 0
    from psmc_cosim.plants.load import load

    loaded = load(out)
    np.testing.assert_allclose(loaded.ranges["q"][1], [-0.25, 0.55], atol=1e-12)
    np.testing.assert_allclose(loaded.ranges["qd"][1], [-(0.3 * math.pi + 0.5), 0.3 * math.pi + 0.5], atol=1e-12)
    assert tube.stated_margins(out) == tube.Margins(q=0.1, qd=0.5, u=0.1)     # u: the import's default (ROBOT_MARGINS)
    text = out.read_text(encoding="utf-8")
    assert "# uncertainty: mass=0.1,payload=0" in text and "reference's tube" in text
    par = tube.parameters(loaded.reference, 3)
    t = np.linspace(0, 2, 201)
    q, qd, qdd = tube.evaluate(par, t)
    tau = tube_bounds.inverse(loaded.dynamics.robot_model)(q, qd, qdd)
    assert np.all(loaded.ranges["u"][:, :1] <= tau.min(axis=1, keepdims=True))
    assert np.all(tau.max(axis=1, keepdims=True) <= loaded.ranges["u"][:, 1:])
    assert np.all(loaded.ranges["u"] >= loaded.actuator_limits[:, :1]) and np.all(loaded.ranges["u"] <= loaded.actuator_limits[:, 1:])
    # no --model-set: the stated uncertainty (±10 %) still asks k > 0
    assert np.all(loaded.gains["k"] > 1.0)


def test_reaching_need_matches_the_spec_api_on_its_states(tmp_path):
    """tube_bounds.reaching_need (batched replays, u's extremes analytic) against |(A·d)_i| at the
    u box's corners, A and d from the spec's own numeric API point by point: equal for the nominal
    plant on the same states (the maximum over the corners is the analytic one)."""
    from psmc_cosim.plants.load import load

    out = tmp_path / "arm3.toml"
    assert main(["plant", "import", str(ARM3), "--out", str(out), "--model-set", "link3.mass=1.08", "--sampled-k", "--no-premise-run"]) == 0
    loaded = load(out)
    g = loaded.gains
    q, qd = tube_bounds.tube_states(loaded.ranges["q"], loaded.ranges["qd"], samples=12)
    W = tube_bounds.reaching_need(loaded.dynamics.robot_model, [loaded.dynamics.robot], q, qd, loaded.ranges["u"],
                                  g["c2"], g["D"])
    best = np.zeros(3)
    for j in range(q.shape[1]):
        f, B, _ = loaded.plant_numeric(0.0, q[:, j], qd[:, j])
        f_hat, B_hat = loaded.model_numeric(q[:, j], qd[:, j])
        for corner in np.ndindex(2, 2, 2):
            u = loaded.ranges["u"][np.arange(3), corner]
            A = np.diag(g["c2"]) + loaded.model_jacobians(q[:, j], qd[:, j], u)[1] - B_hat * g["D"][None, :]
            best = np.maximum(best, np.abs(A @ (f + B @ u - f_hat - B_hat @ u)))
    np.testing.assert_allclose(W, best, rtol=1e-9)


def test_the_uncertainty_set_scales_each_body_and_adds_the_payload():
    """plant_set: the nominal first, all bodies ×0.9, all ×1.1 with the payload on the last body,
    then random vertices; inertias scaled as the masses (arm3: 3 bodies)."""
    from psmc_cosim.robots import urdf

    robot = urdf.load(ARM3)
    plants = tube_bounds.plant_set(robot, tube_bounds.Uncertainty(mass=0.1, payload=0.5))
    assert plants[0] is robot and len(plants) == 3 + tube_bounds.SET_SAMPLES
    masses = np.array([j.body.mass for j in robot.joints])
    np.testing.assert_allclose([j.body.mass for j in plants[1].joints], 0.9 * masses, rtol=1e-15)
    np.testing.assert_allclose([j.body.mass for j in plants[2].joints], 1.1 * masses + [0, 0, 0.5], rtol=1e-15)
    last = plants[2].joints[2].body
    np.testing.assert_allclose(last.inertia, robot.joints[2].body.inertia * (1.1 * masses[2] + 0.5) / masses[2], rtol=1e-14)
    for p in plants[3:]:
        ratio = np.array([j.body.mass for j in p.joints[:2]]) / masses[:2]
        assert np.all(np.isclose(ratio, 0.9) | np.isclose(ratio, 1.1))
    assert tube_bounds.plant_set(robot, tube_bounds.Uncertainty(mass=0.0, payload=0.0)) == [robot]
