"""A plant spec's units reach its FMUs (issue 30, item 3): each variable of a coordinate in the
spec's units (FMI 2 per element, an FMI 3 array its elements' common unit, none when they mix),
<UnitDefinitions> with SI base units, and a documentation page that states n and the units."""
from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from psmc_cosim.building import units
from psmc_cosim.building.build import render
from psmc_cosim.building.components import load
from psmc_cosim.plants import generate

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "plants"


@pytest.mark.parametrize("unit, length, force, expected", [
    ("m", "rad", "N.m", "rad"), ("N", "rad", "N.m", "N.m"), ("N.s/m", "rad", "N.m", "N.m.s/rad"),
    ("N/(m.s)", "rad", "N.m", "N.m/(rad.s)"), ("kg", "rad", "N.m", "N.m.s2/rad"), ("m/s3", "rad", "N.m", "rad/s3"),
    ("N/m", "m", "A2", "A2/m"), ("kg", "m", "m/s2", "1"), ("1/s2", "rad", "N.m", "1/s2"), ("N", "m", "N", "N")])
def test_a_declared_unit_is_rewritten_into_the_coordinate_and_force_units(unit, length, force, expected):
    assert units.rewrite(unit, length, force) == expected


def test_base_units_of_composite_units():
    assert units.base_units("N.m.s2/rad") == (1.0, {"kg": 1, "m": 2, "rad": -1})
    assert units.base_units("%") == (0.01, {})
    assert units.base_units("A2/m") == (1.0, {"m": -1, "A": 2})
    assert units.base_units("furlong") is None


def _variables(md, version):
    root = ET.fromstring(md)
    return {v.get("name"): v for v in root.find("ModelVariables")} if version == 3 else \
        {v.get("name"): v[0] for v in root.find("ModelVariables")}


@pytest.mark.parametrize("version", (2, 3))
def test_an_arms_fmus_declare_rad_and_newton_metres(version):
    spec, names = generate.from_file(EXAMPLES / "arm2.toml")
    texts = render(load(names["PSMC"]), version)
    md = _variables(texts["modelDescription.xml"], version)
    q, u = ("q", "u") if version == 3 else ("q[2]", "u[1]")
    assert md[q].get("unit") == "rad" and md[u].get("unit") == "N.m"
    root = ET.fromstring(texts["modelDescription.xml"])
    defined = {u.get("name"): u.find("BaseUnit").attrib for u in root.find("UnitDefinitions")}
    assert defined["N.m"] == {"kg": "1", "m": "2", "s": "-2"} and defined["rad/s"] == {"s": "-1", "rad": "1"}
    reference = _variables(render(load(names["Reference"]), version)["modelDescription.xml"], version)
    assert reference["q_d" if version == 3 else "q_d[1]"].get("unit") == "rad"


def test_the_documentation_states_n_and_the_units():
    _, names = generate.from_file(EXAMPLES / "arm2.toml")
    page = render(load(names["Plant"]), 3)["documentation/index.html"]
    assert "n = 2</dd>" in page and "<code>N.m</code>" in page and "n = 1 for this plant" not in page


def test_mixed_coordinates_keep_their_units_per_element_in_fmi2_and_none_in_fmi3():
    mixed = units.for_coordinates(dataclasses.replace(load("Plant", n=2), name="MixedPlant"),
                                  {"q": ["rad", "m"], "qd": ["rad/s", "m/s"], "u": ["N.m", "N"]})
    fmi2 = _variables(render(mixed, 2)["modelDescription.xml"], 2)
    assert (fmi2["q[1]"].get("unit"), fmi2["q[2]"].get("unit"), fmi2["u[2]"].get("unit")) == ("rad", "m", "N")
    fmi3 = ET.fromstring(render(mixed, 3)["modelDescription.xml"]).find("ModelVariables")
    q = next(v for v in fmi3 if v.get("name") == "q")
    assert q.get("unit") is None and "elements in rad, m" in q.get("description")
