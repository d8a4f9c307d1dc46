"""A plant spec's FMUs carry the spec's default scenario as start values (issue 30, items 1-2): the
System that `psmc simulate` makes for the sine on the spec sets nothing beyond them, and a
scenario that changes something sets only that."""
from __future__ import annotations

from pathlib import Path

import pytest

from psmc_cosim.building.components import load
from psmc_cosim.cosim import scenarios
from psmc_cosim.errors import ParameterError
from psmc_cosim.plants import generate

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "plants"


@pytest.mark.parametrize("name", ("arm2", "arm3", "maglev", "duffing"))
def test_the_default_scenario_sets_nothing_the_fmus_do_not_carry(name):
    spec, names = generate.from_file(EXAMPLES / f"{name}.toml")
    system = scenarios.for_plant("sine", spec, names).system()
    assert system.parameters and system.changed() == {}
    assert system.describe_changes() == "sets no parameter: every FMU runs at its start values"
    reference = load(names["Reference"])
    amplitude = spec.reference["amplitude"]
    expected = amplitude if isinstance(amplitude, list) else [amplitude]
    assert [v.start for v in reference.array("amplitude")] == expected


@pytest.mark.parametrize("name", ("arm2", "maglev"))
def test_every_component_is_named_after_the_spec_and_sized_n(name):
    spec, names = generate.from_file(EXAMPLES / f"{name}.toml")
    assert set(names) == {"Reference", "Plant", "PSMC", "PID", "SMC", "Monitor", "Envelope"}
    for base, component in names.items():
        assert component == f"{spec.name}{base}" and load(component).n == spec.n


def test_a_scenario_sets_only_what_it_changes():
    spec, names = generate.from_file(EXAMPLES / "maglev.toml")
    square = scenarios.for_plant("square", spec, names).system({"controller.k": "1"})
    assert square.changed() == {"reference": {"shape": 2}, "controller": {"k": 1.0}}
    assert square.describe_changes() == "sets reference.shape = 2, controller.k = 1"


def test_the_monitor_carries_the_controller_values_a_loop_ties_to_it():
    spec, names = generate.from_file(EXAMPLES / "arm2.toml")
    monitor, psmc = load(names["Monitor"]), load(names["PSMC"])
    for key in ("c2", "m_p", "k", "lambda"):
        assert [v.start for v in monitor.array(key)] == [v.start for v in psmc.array(key)]
    assert [v.start for v in load(names["Plant"]).array("q0")] == spec.initial["q0"]


def test_a_start_value_out_of_range_is_refused_naming_the_parameter():
    from psmc_cosim.building.starts import with_starts

    with pytest.raises(ParameterError, match=r"Reference\.period = -1 is out of range"):
        with_starts(load("Reference"), {"period": -1})


def _xml_starts(fmu, base):
    """The start values of variable ``base`` in a built FMU's modelDescription: an FMI 3 array's
    one start attribute split, an FMI 2 array's elements ``base[i]`` in order, a scalar's one."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    found = [v for v in md.modelVariables if v.name == base or v.name.startswith(f"{base}[")]
    return [float(x) for v in found for x in str(v.start).split()]


@pytest.mark.parametrize("name, expected", [("arm2", [40.0, 40.0]), ("maglev", [10.0])])
@pytest.mark.parametrize("version", (2, 3))
def test_the_built_psmc_starts_at_the_spec_actuator_limit(name, expected, version, tmp_path):
    """issue 30: u_max started at 0 ("no limit") for a spec with limits. arm2's are ±40 N·m;
    maglev's [0, 10] clipped symmetrically is |u| <= 10 (the actuator then makes it [0, 10])."""
    from psmc_cosim.building.build import ensure_fmu

    spec, names = generate.from_file(EXAMPLES / f"{name}.toml")
    assert [v.start for v in load(names["PSMC"]).array("u_max")] == expected
    assert _xml_starts(ensure_fmu(names["PSMC"], version, tmp_path), "u_max") == expected


def test_the_symmetric_limit_of_actuator_limits():
    from psmc_cosim.building.starts import symmetric_limit

    inf = float("inf")
    assert symmetric_limit([(-60.0, 20.0), (0.0, 10.0), (-inf, 5.0), (-3.0, inf), (-inf, inf)]) == [60.0, 10.0, 0.0, 0.0, 0.0]
    with pytest.raises(ParameterError, match=r"coordinate 2 must be numbers"):
        symmetric_limit([(-1.0, 1.0), (float("nan"), 1.0)])


def test_a_spec_u_max_wins_over_the_actuator_limits(tmp_path):
    text = (Path(__file__).parent / "plants" / "pendulum.toml").read_text()
    path = tmp_path / "pendulum.toml"
    path.write_text(text.replace('name = "Pendulum"', 'name = "PendulumUmax"') + "\n[controller]\nu_max = 5.0\n")
    _, names = generate.from_file(path)
    assert [v.start for v in load(names["PSMC"]).array("u_max")] == [5.0]
    _, names = generate.from_file(Path(__file__).parent / "plants" / "pendulum.toml")
    assert [v.start for v in load(names["PSMC"]).array("u_max")] == [20.0]


def test_an_input_start_must_be_an_input_and_finite():
    from psmc_cosim.building.starts import with_input_starts

    psmc = with_input_starts(load("PSMC"), {"q": 0.25})
    assert psmc.variable("q").start == 0.25
    with pytest.raises(ParameterError, match=r"PSMC\.k is not an input \(it is a parameter\)"):
        with_input_starts(load("PSMC"), {"k": 1.0})
    with pytest.raises(ParameterError, match=r"PSMC\.q must be a finite number"):
        with_input_starts(load("PSMC"), {"q": float("inf")})
