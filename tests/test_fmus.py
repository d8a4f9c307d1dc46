"""Each FMU, both FMI versions: static validation, packaging, symbols, single-FMU simulation, documentation."""
import html
import re
import subprocess
import zipfile
from html.parser import HTMLParser

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from psmc_cosim.building import components, declaration
from psmc_cosim.building.components import COMPONENTS, format_number, load

from fmi_headers import header_functions as _header_functions

CASES = [(name, v) for name in COMPONENTS for v in (2, 3)]


@pytest.mark.parametrize("name,version", CASES)
def test_fmpy_validation_finds_no_problem(fmu_paths, name, version):
    assert validate_fmu(str(fmu_paths[name, version])) == []


@pytest.mark.parametrize("name,version", CASES)
def test_fmutool_check_finds_no_error(fmu_paths, name, version):
    proc = subprocess.run(["fmutool", "-input", str(fmu_paths[name, version]), "-check"],
                          capture_output=True, text=True)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert f"compliant with FMI-{version}.0" in out, out
    assert "No semantic error" in out, out
    assert not re.search(r"^\s*ERROR", out, re.M), out


@pytest.mark.parametrize("name,version", CASES)
def test_fmu_ships_binary_and_sources(fmu_paths, name, version):
    names = zipfile.ZipFile(fmu_paths[name, version]).namelist()
    platform = "linux64" if version == 2 else "x86_64-linux"
    assert f"binaries/{platform}/{name}.so" in names
    md = read_model_description(str(fmu_paths[name, version]))
    sources = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    assert {"instance.c", "variables.c", "fmu_state.c", f"fmi{version}Functions.c", "model.c"} <= set(sources)
    for f in sources:
        assert f"sources/{f}" in names
    if version == 3:
        assert "sources/buildDescription.xml" in names


@pytest.mark.parametrize("name,version", CASES)
def test_exports_exactly_the_fmi_functions(tmp_path, fmu_paths, name, version):
    platform = "linux64" if version == 2 else "x86_64-linux"
    with zipfile.ZipFile(fmu_paths[name, version]) as zf:
        zf.extract(f"binaries/{platform}/{name}.so", tmp_path)
    nm = subprocess.run(["nm", "-D", "--defined-only", str(tmp_path / "binaries" / platform / f"{name}.so")],
                        capture_output=True, text=True, check=True).stdout
    exported = {line.split()[-1] for line in nm.splitlines() if " T " in line}
    assert exported == _header_functions(version)


@pytest.mark.parametrize("version", (2, 3))
def test_model_description_matches_declaration(fmu_paths, version):
    for name in COMPONENTS:
        md = read_model_description(str(fmu_paths[name, version]))
        decl = load(name)
        assert [(v.name, v.valueReference, v.causality) for v in md.modelVariables] == \
               [(v.name, v.vr, v.causality) for v in decl.variables]
        for v in md.modelVariables:
            d = decl.variable(v.name)
            if d.has_start:
                assert float(v.start) == pytest.approx(d.start, rel=1e-15)
        assert [o.variable.name for o in md.outputs] == [v.name for v in decl.of("output")]


@pytest.mark.parametrize("version", (2, 3))
def test_reference_fmu_alone_gives_the_paper_sine(fmu_paths, version):
    r = simulate_fmu(str(fmu_paths["Reference", version]), stop_time=4.0, step_size=1e-3, output_interval=1e-3)
    t = r["time"]
    expected = 0.015 * np.sin(0.5 * np.pi * (t - 1)) + 0.015
    np.testing.assert_allclose(r["q_d"], expected, atol=1e-12)
    np.testing.assert_allclose(r["qd_d"], 0.015 * 0.5 * np.pi * np.cos(0.5 * np.pi * (t - 1)), atol=1e-12)


@pytest.mark.parametrize("version", (2, 3))
def test_reference_gap_and_square(fmu_paths, version):
    path = str(fmu_paths["Reference", version])
    gap = simulate_fmu(path, stop_time=6.0, step_size=1e-3, output_interval=1e-3, start_values={"shape": 1})
    t = gap["time"]
    far = (np.abs(t - 3.0) > 1e-6) & (np.abs(t - 5.0) > 1e-6)  # communication points off the jumps
    inside = far & (t > 3.0) & (t < 5.0)
    outside = far & ~inside
    assert inside.sum() > 1000 and outside.sum() > 1000
    assert np.all(gap["q_d"][inside] == 0.0)
    sine = 0.015 * np.sin(0.5 * np.pi * (t[outside] - 1)) + 0.015
    assert np.max(np.abs(gap["q_d"][outside] - sine)) < 1e-12
    sq = simulate_fmu(path, stop_time=8.0, step_size=1e-3, output_interval=1e-3,
                      start_values={"shape": 2, "amplitude": 2.0, "offset": 2.0})
    levels = set(np.round(sq["q_d"], 12))
    assert levels == {0.0, 4.0}
    assert np.all(sq["qd_d"] == 0.0)


@pytest.mark.parametrize("version", (2, 3))
def test_plant_fmu_alone_matches_constant_force_integration(fmu_paths, version):
    """With no drag and no disturbance, m = m0 and u = 1: q = t^2 / (2 m0) exactly."""
    r = simulate_fmu(str(fmu_paths["Plant", version]), stop_time=1.0, step_size=1e-2, output_interval=1e-2,
                     start_values={"u": 1.0, "c0": 0.0, "c1": 0.0, "m1": 0.0, "d_amp": 0.0})
    np.testing.assert_allclose(r["q"], r["time"] ** 2 / 6.0, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(r["qdd"], 1.0 / 3.0, rtol=1e-12)


@pytest.mark.parametrize("version", (2, 3))
def test_psmc_fmu_alone_simulates(fmu_paths, version):
    r = simulate_fmu(str(fmu_paths["PSMC", version]), stop_time=0.01, step_size=1e-5, output_interval=1e-3,
                     start_values={"k": 0.0})
    assert np.all(np.isfinite(r["u"])) and np.all(r["u"] == 0.0)  # every input at 0, proxy at rest


DOC_PATH = {2: "documentation/_main.html", 3: "documentation/index.html"}
NONE = "–"  # what the documentation shows for no unit and no start value


class _TableCells(HTMLParser):
    """The text of each cell, row by row, of the HTML table with the given id."""

    def __init__(self, table_id):
        super().__init__()
        self.table_id, self.inside, self.rows, self.cell = table_id, False, [], None

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self.inside = dict(attrs).get("id") == self.table_id
        elif self.inside and tag == "tr":
            self.rows.append([])
        elif self.inside and tag in ("td", "th"):
            self.cell = []

    def handle_endtag(self, tag):
        if tag == "table":
            self.inside = False
        elif self.inside and tag in ("td", "th") and self.cell is not None:
            self.rows[-1].append("".join(self.cell).strip())
            self.cell = None

    def handle_data(self, data):
        if self.cell is not None:
            self.cell.append(data)


def _documentation(fmu_paths, name, version):
    with zipfile.ZipFile(fmu_paths[name, version]) as zf:
        return zf.read(DOC_PATH[version]).decode("utf-8")


def _table(page, table_id):
    """The rows of a table of the page as {column header: cell text}."""
    parser = _TableCells(table_id)
    parser.feed(page)
    assert parser.rows, f"no table {table_id!r}"
    header, *rows = parser.rows
    return [dict(zip(header, row, strict=True)) for row in rows]


@pytest.mark.parametrize("name,version", CASES)
def test_fmu_ships_self_contained_documentation(fmu_paths, name, version):
    names = zipfile.ZipFile(fmu_paths[name, version]).namelist()
    assert DOC_PATH[version] in names and DOC_PATH[5 - version] not in names
    page = _documentation(fmu_paths, name, version)
    assert page.startswith("<!DOCTYPE html>") and f"FMI {version}.0" in page
    assert "<script" not in page.lower() and not re.search(r"\b(src|href)\s*=|url\(|@import", page, re.I)


@pytest.mark.parametrize("name,version", CASES)
def test_documentation_lists_every_variable(fmu_paths, name, version):
    decl = load(name)
    rows = _table(_documentation(fmu_paths, name, version), "variables")
    assert [r["Name"] for r in rows] == [v.name for v in decl.variables]
    for v, row in zip(decl.variables, rows, strict=True):
        assert row["Value reference"] == str(v.vr) and row["Causality"] == v.causality, row
        assert row["Variability"] == v.variability and row["Description"] == v.description, row
        assert row["Type"] == ({"Real": "Float64", "Integer": "Int32"}[v.type] if version == 3 else v.type), row
        assert row["Unit"] == (v.unit or NONE), row
        assert row["Range"] == v.range_text(), row
        assert row["Start"] == (format_number(v.start) if v.has_start else NONE), row


@pytest.mark.parametrize("name,version", CASES)
def test_documentation_shows_equations_and_named_values(fmu_paths, name, version):
    decl = load(name)
    page = _documentation(fmu_paths, name, version)
    text = html.unescape(page)
    assert decl.equations and decl.description in text
    for equation in decl.equations:
        assert f"<li>{equation}</li>" in text
    if decl.choices:
        rows = [(r["Parameter"], int(r["Value"]), r["Name"]) for r in _table(page, "choices")]
        assert rows == [(p, i, label) for p, labels in decl.choices.items() for i, label in enumerate(labels)]
    else:
        assert 'id="choices"' not in page


@pytest.mark.parametrize("name,version", CASES)
def test_model_description_has_the_declared_default_experiment(fmu_paths, name, version):
    declared = load(name).default_experiment
    experiment = read_model_description(str(fmu_paths[name, version])).defaultExperiment
    assert declared is not None and experiment is not None
    assert (float(experiment.startTime), float(experiment.stopTime), float(experiment.stepSize)) == \
           (declared.start_time, declared.stop_time, declared.step_size)


_MINIMAL_DECLARATION = 'name = "X"\nsources = []\n{top}\n[[variables]]\nname = "y"\ncausality = "output"\n{tables}\n'
_EXPERIMENT = "[default_experiment]\nstart_time = 0\nstop_time = 10\nstep_size = {step}\n"


def test_declaration_without_documentation_fields_loads(tmp_path):
    path = tmp_path / "component.toml"
    path.write_text(_MINIMAL_DECLARATION.format(top="", tables=""))
    c = declaration.parse(path)
    assert c.equations == () and c.default_experiment is None
    path.write_text(_MINIMAL_DECLARATION.format(top='equations = ["y = 1"]', tables=_EXPERIMENT.format(step=1e-5)))
    c = declaration.parse(path)
    assert c.equations == ("y = 1",) and c.default_experiment == components.Experiment(0.0, 10.0, 1e-5)


@pytest.mark.parametrize("top,tables,key", [
    ('equations = "y = 1"', "", "equations"),
    ("equations = [1]", "", "equations"),
    ('equations = [""]', "", "equations"),
    ("default_experiment = 3", "", "default_experiment"),
    ("", _EXPERIMENT.format(step='"1e-5"'), "default_experiment.step_size"),
    ("", _EXPERIMENT.format(step="true"), "default_experiment.step_size"),
    ("", _EXPERIMENT.format(step="inf"), "default_experiment.step_size"),
    ("", _EXPERIMENT.format(step=0), "default_experiment"),
    ("", _EXPERIMENT.format(step=20), "default_experiment"),
    ("", "[default_experiment]\nstart_time = 0\nstop_time = 10\n", "default_experiment.step_size"),
    ("", _EXPERIMENT.format(step=1e-5) + "tolerance = 1e-6\n", "default_experiment"),
])
def test_declaration_rejects_bad_documentation_fields(tmp_path, top, tables, key):
    path = tmp_path / "component.toml"
    path.write_text(_MINIMAL_DECLARATION.format(top=top, tables=tables))
    with pytest.raises(ValueError, match=re.escape(f"{path}: {key}")):
        declaration.parse(path)
