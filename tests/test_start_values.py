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
