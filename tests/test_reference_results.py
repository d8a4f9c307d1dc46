"""Every FMU carries its licence and FMI-LS-REF reference results (building/reference.py) that a
tool can read and trust: a manifest as the FMI-LS-REF schema (schema/
fmi3LayeredStandardReferenceManifest.xsd of the fmi-ls-ref repository) constrains it, CSVs that
fmpy.util.read_csv reads with every column of their header (names quoted, an FMI 3 array as its
elements), and outputs that a re-simulation from the manifest alone (fmpy) reproduces to the last
bit and an independent run of the same FMU by psmc's own master to 1e-12 relative."""
from __future__ import annotations

import csv
import re
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.util import read_csv

from psmc_cosim.building.build import build_fmu
from psmc_cosim.building.components import COMPONENTS
from psmc_cosim.building.toolchain import native_platform
from psmc_cosim.cosim.master import simulate
from psmc_cosim.cosim.system import System
from psmc_cosim.plants import generate

FOLDER = "extra/org.fmi-standard.fmi-ls-ref/"
LS = "{http://fmi-standard.org/fmi-ls-manifest}"
HS = "{http://modelica.org/HSExperiments1/HSExperiments}"
LICENSE = Path(__file__).resolve().parents[1] / "LICENSE"
ARM2 = Path(__file__).resolve().parents[1] / "examples" / "plants" / "arm2.toml"
# the XSD's constraints on the manifest: the fixed name and description, and the role's pattern
LS_NAME = "org.fmi-standard.fmi-ls-ref"
LS_DESCRIPTION = "Layered Standard providing information on related files included in an FMU."
ROLE = re.compile(r"(document|requirement|specification|model|parameter|system|testcase|"
                  r"experiment(/(smoke-test|validation|uncertainty-analysis))?|result|method|rationale|report|request|"
                  r"delivery|configuration|signature|serialized-state(/.*)?|meta-data|other)")


@pytest.fixture(scope="module")
def arm2_fmus(tmp_path_factory):
    """The FMI 3 PSMC and Plant of arm2 (arrays of 2), and the folder they are in."""
    _, names = generate.from_file(ARM2)
    out = tmp_path_factory.mktemp("arm2_ref")
    return {role: build_fmu(names[role], 3, out, platforms=[native_platform()]) for role in ("PSMC", "Plant")}, out


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", COMPONENTS)
def test_fmu_carries_the_licence(fmu_paths, name, version):
    with zipfile.ZipFile(fmu_paths[name, version]) as z:
        assert z.read("documentation/licenses/license.txt") == LICENSE.read_bytes()


def _read(z, tmp_path, member):
    """fmpy.util.read_csv of ``member`` of the FMU, and the names its header line holds."""
    text = z.read(FOLDER + member).decode()
    line = text.splitlines()[0]
    header = next(csv.reader([line]))
    assert line == ",".join(f'"{h}"' for h in header), line            # every name quoted
    path = tmp_path / Path(member).name
    path.write_text(text)
    table = read_csv(str(path))
    assert list(table.dtype.names) == header                            # every column present
    return table


def _check_manifest(z):
    manifest = ET.fromstring(z.read(FOLDER + "fmi-ls-manifest.xml"))
    assert manifest.tag == "fmiReferences"
    assert manifest.get(f"{LS}fmi-ls-name") == LS_NAME and manifest.get(f"{LS}fmi-ls-description") == LS_DESCRIPTION
    assert manifest.get(f"{LS}fmi-ls-version")
    assert {child.tag for child in manifest} <= {"Related", "Annotations"}
    for r in manifest.iter("Related"):
        assert ROLE.fullmatch(r.get("role")) and FOLDER + r.get("source") in z.namelist()
        assert set(r.attrib) <= {"type", "source", "role", "description"}
    return {r.get("role"): r.get("source") for r in manifest.iter("Related")}


def _check(path, name, version, tmp_path, fmu_dir):
    with zipfile.ZipFile(path) as z:
        related = _check_manifest(z)
        experiments = ET.fromstring(z.read(FOLDER + related["experiment/smoke-test"]))
        (run,) = experiments.iter(f"{HS}TransientExperiment")
        start, stop, step = (float(run.get(k)) for k in ("startTime", "stopTime", "stepSize"))
        stimuli = run.find(f"{HS}Stimuli")
        signals = _read(z, tmp_path, stimuli.get("source")) if stimuli is not None else None
        refs = _read(z, tmp_path, run.find(f"{HS}References").get("source"))
    assert related["result"] == run.find(f"{HS}References").get("source")
    columns = [n for n in refs.dtype.names if n != "time"]
    assert len(refs) > 100 and columns
    want = np.column_stack([np.reshape(refs[c], (len(refs), -1)) for c in columns])
    again = fmpy.simulate_fmu(str(path), fmi_type="CoSimulation", start_time=start, stop_time=stop, step_size=step,
                              output_interval=step, input=signals, output=columns if version == 3 else None)
    np.testing.assert_array_equal(again["time"], refs["time"])
    got = np.column_stack([np.reshape(_field(again, c), (len(again), -1)) for c in columns])
    np.testing.assert_array_equal(got, want, err_msg=f"{name} FMI {version}")
    alone = simulate(System(instances={"x": name}, connections=[]), stop, step, fmi_version=version, start=start,
                     fmu_dir=fmu_dir, q_limit=np.inf)
    mine = np.column_stack([alone[_elements(alone.columns, c)].to_numpy() for c in columns])
    # psmc's master passes t_k = start + k h to doStep and fmpy its running sum: the Plant's RK4 may differ in the last bit
    scale = np.maximum(np.max(np.abs(want), axis=0), 1e-300)
    assert np.all(np.max(np.abs(mine - want), axis=0) <= 1e-12 * scale), f"{name} FMI {version}: psmc's master"


def _field(result, column):
    """A column of fmpy's result: the field, or (an FMI 2 matrix) its element fields side by side."""
    if column in result.dtype.names:
        return result[column]
    return np.column_stack([result[n] for n in result.dtype.names if n.startswith(f"{column}[")])


def _elements(columns, column):
    """The master's columns of CSV column ``column``: ``x.q`` itself, or ``x.q[1]``, ``x.q[2]``, ..."""
    return [f"x.{column}"] if f"x.{column}" in columns else [c for c in columns if c.startswith(f"x.{column}[")]


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", COMPONENTS)
def test_reference_results_read_back_and_are_reproduced(fmu_paths, fmu_dir, name, version, tmp_path):
    _check(fmu_paths[name, version], name, version, tmp_path, fmu_dir)


@pytest.mark.parametrize("role", ("PSMC", "Plant"))
def test_an_fmi3_array_fmus_reference_results_hold_its_elements(arm2_fmus, role, tmp_path):
    paths, out = arm2_fmus
    _, names = generate.from_file(ARM2)
    _check(paths[role], names[role], 3, tmp_path, out)
