"""Each FMU, both FMI versions: static validation, packaging, symbols, single-FMU simulation."""
import re
import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from psmc_cosim.components import COMPONENTS, load

CASES = [(name, v) for name in COMPONENTS for v in (2, 3)]
HEADERS = Path(fmpy.__file__).parent / "c-code"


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
    assert "instance.c" in sources and f"fmi{version}Functions.c" in sources and "model.c" in sources
    for f in sources:
        assert f"sources/{f}" in names
    if version == 3:
        assert "sources/buildDescription.xml" in names


def _header_functions(version):
    text = (HEADERS / f"fmi{version}Functions.h").read_text()
    return set(re.findall(rf"FMI{version}_Export (fmi{version}\w+)TYPE", text))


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
