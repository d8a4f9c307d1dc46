"""Every FMU carries its licence and FMI-LS-REF reference results (building/reference.py), and
re-simulating it from the manifest alone (the manifest -> its experiments file -> the experiment's
times, stimuli and references) with fmpy gives the reference CSV to the last bit."""
from __future__ import annotations

import io
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest

from psmc_cosim.building.components import COMPONENTS

FOLDER = "extra/org.fmi-standard.fmi-ls-ref/"
LS = "{http://fmi-standard.org/fmi-ls-manifest}"
HS = "{http://modelica.org/HSExperiments1/HSExperiments}"
LICENSE = Path(__file__).resolve().parents[1] / "LICENSE"


def _csv(text):
    return np.genfromtxt(io.StringIO(text), delimiter=",", names=True)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", COMPONENTS)
def test_fmu_carries_the_licence(fmu_paths, name, version):
    with zipfile.ZipFile(fmu_paths[name, version]) as z:
        assert z.read("documentation/licenses/license.txt") == LICENSE.read_bytes()


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", COMPONENTS)
def test_resimulating_from_the_manifest_alone_matches_the_reference(fmu_paths, name, version):
    path = fmu_paths[name, version]
    with zipfile.ZipFile(path) as z:
        manifest = ET.fromstring(z.read(FOLDER + "fmi-ls-manifest.xml"))
        assert manifest.get(f"{LS}fmi-ls-name") == "org.fmi-standard.fmi-ls-ref"
        assert manifest.get(f"{LS}fmi-ls-version") and manifest.get(f"{LS}fmi-ls-description")
        related = {r.get("role"): r.get("source") for r in manifest.iter("Related")}
        experiments = ET.fromstring(z.read(FOLDER + related["experiment/validation"]))
        (run,) = experiments.iter(f"{HS}TransientExperiment")
        start, stop, step = (float(run.get(k)) for k in ("startTime", "stopTime", "stepSize"))
        stimuli = run.find(f"{HS}Stimuli")
        signals = _csv(z.read(FOLDER + stimuli.get("source")).decode()) if stimuli is not None else None
        refs = _csv(z.read(FOLDER + run.find(f"{HS}References").get("source")).decode())
    assert related["result"] == run.find(f"{HS}References").get("source")
    outputs = [n for n in refs.dtype.names if n != "time"]
    result = fmpy.simulate_fmu(str(path), fmi_type="CoSimulation", start_time=start, stop_time=stop, step_size=step,
                               output_interval=step, input=signals, output=outputs)
    assert len(result) == len(refs) > 100
    np.testing.assert_array_equal(result["time"], refs["time"])
    for column in outputs:
        np.testing.assert_array_equal(result[column], refs[column], err_msg=f"{name} FMI {version}: {column}")
