"""Every FMU carries its licence and FMI-LS-REF reference results (building/reference.py) that a
tool can read and trust:

* the manifest is valid against the FMI-LS-REF schema (vendored in tests/schema/fmi-ls-ref, with the
  two FMI 3 schemas it imports), checked by lxml;
* fmpy.util.read_csv reads each CSV with every column of its header (names quoted, an FMI 3 array
  as its elements) and the experiment covers the whole DefaultExperiment;
* a re-simulation from the manifest alone (its experiment, its inputs file through fmpy's own
  Input class, every parameter at its start value), written here with fmpy's FMU classes,
  reproduces the outputs to the last bit;
* the inputs are the reference loop's: psmc's own master (cosim.master) runs the loop Reference ->
  PSMC -> Plant and gives, at every row, the values the inputs file holds, and the Reference's
  outputs;
* the C driver of the runs (building/reference_driver.c) equals fmpy's Input on rows at uneven
  times, refuses a table of the wrong shape, and names the FMU and the FMI call that failed.
"""
from __future__ import annotations

import csv
import hashlib
import xml.etree.ElementTree as ET
import zipfile
from math import gcd
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.simulation import Input
from fmpy.util import read_csv
from lxml import etree

from psmc_cosim.building import reference_runs
from psmc_cosim.building.build import build_fmu
from psmc_cosim.building.components import COMPONENTS, load
from psmc_cosim.building.toolchain import native_platform
from psmc_cosim.errors import BuildError
from psmc_cosim.cosim.master import simulate
from psmc_cosim.cosim.system import closed_loop, with_monitor
from psmc_cosim.plants import generate
from psmc_cosim.report.measure import CHANNELS, with_envelope

FOLDER = "extra/org.fmi-standard.fmi-ls-ref/"
HS = "{http://modelica.org/HSExperiments1/HSExperiments}"
ROOT = Path(__file__).resolve().parents[1]
LICENSE = ROOT / "LICENSE"
ARM2 = ROOT / "examples" / "plants" / "arm2.toml"
SCHEMAS = Path(__file__).resolve().parent / "schema" / "fmi-ls-ref"
IMPORTED = "https://raw.githubusercontent.com/modelica/fmi-standard/main/schema/"  # the schema's imports
MAX_CSV = 1_000_000  # bytes of one CSV
# re-simulated over the whole experiment (a million steps each): every component once, in one version or the other
REPLAYED = {("Reference", 2), ("PSMC", 3), ("SMC", 2), ("PID", 3), ("Plant", 2), ("Monitor", 3), ("Envelope", 3)}


@pytest.fixture(scope="module")
def schema():
    """The FMI-LS-REF manifest schema, its two imports read from the vendored copies."""
    text = (SCHEMAS / "fmi3LayeredStandardReferenceManifest.xsd").read_text(encoding="utf-8")
    assert text.count(IMPORTED) == 2
    return etree.XMLSchema(etree.fromstring(text.replace(IMPORTED, "").encode(), base_url=f"{SCHEMAS}/"))


@pytest.fixture(scope="module")
def arm2_fmus(tmp_path_factory):
    """The FMI 3 PSMC and Plant of arm2 (arrays of 2), and the folder they are in."""
    _, names = generate.from_file(ARM2)
    out = tmp_path_factory.mktemp("arm2_ref")
    return {role: build_fmu(names[role], 3, out, platforms=[native_platform()]) for role in ("PSMC", "Plant")}, names


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", COMPONENTS)
def test_fmu_carries_the_licence(fmu_paths, name, version):
    with zipfile.ZipFile(fmu_paths[name, version]) as z:
        assert z.read("documentation/licenses/license.txt") == LICENSE.read_bytes()


def test_the_schema_refuses_a_manifest_without_its_description(schema):
    bad = etree.fromstring(b'<fmiReferences xmlns:fmi-ls="http://fmi-standard.org/fmi-ls-manifest" '
                           b'fmi-ls:fmi-ls-name="org.fmi-standard.fmi-ls-ref" fmi-ls:fmi-ls-version="1.0.0-alpha.1"/>')
    assert not schema.validate(bad)


def _read(z, tmp_path, member):
    """fmpy.util.read_csv of ``member`` of the FMU, checked: every name quoted, every column there."""
    data = z.read(FOLDER + member)
    assert len(data) < MAX_CSV, f"{member}: {len(data)} bytes"
    line = data.decode().splitlines()[0]
    header = next(csv.reader([line]))
    assert line == ",".join(f'"{h}"' for h in header), line
    path = tmp_path / Path(member).name
    path.write_bytes(data)
    table = read_csv(str(path))
    assert list(table.dtype.names) == header
    return table


def _load(path, tmp_path, schema):
    """The FMU's reference files, checked against the schema: (experiment, inputs or None, outputs)."""
    with zipfile.ZipFile(path) as z:
        manifest = etree.fromstring(z.read(FOLDER + "fmi-ls-manifest.xml"))
        assert schema.validate(manifest), schema.error_log
        related = {r.get("source"): r.get("role") for r in manifest.iter("Related")}
        assert all(FOLDER + source in z.namelist() for source in related)
        (run,) = ET.fromstring(z.read(FOLDER + "experiments.xml")).iter(f"{HS}TransientExperiment")
        stimuli = run.find(f"{HS}Stimuli")
        inputs = _read(z, tmp_path, stimuli.get("source")) if stimuli is not None else None
        outputs = _read(z, tmp_path, run.find(f"{HS}References").get("source"))
    assert related[run.find(f"{HS}References").get("source")] == "result"
    return {k: float(run.get(k)) for k in ("startTime", "stopTime", "stepSize", "outputInterval")}, inputs, outputs


def _replay(path, experiment, signals, tmp_path, columns):
    """The FMU run alone from its experiment: fmpy's Input sets the inputs at each t_k = start + k h,
    the outputs are read at the rows' times; returns {column: values at the rows}."""
    md = read_model_description(str(path))
    root = extract(str(path), unzipdir=str(tmp_path / "fmu"))
    cls = FMU2Slave if md.fmiVersion.startswith("2") else FMU3Slave
    fmu = cls(guid=md.guid, unzipDirectory=root, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
    start, h = experiment["startTime"], experiment["stepSize"]
    n = round((experiment["stopTime"] - start) / h)
    every = round(experiment["outputInterval"] / h)
    fmu.instantiate()
    if cls is FMU2Slave:
        fmu.setupExperiment(startTime=start)
        fmu.enterInitializationMode()
    else:
        fmu.enterInitializationMode(startTime=start)
    fmu.exitInitializationMode()
    variables = {v.name: v for v in md.modelVariables}
    wanted = {c: [variables[c]] if c in variables else [v for v in md.modelVariables if v.name.startswith(f"{c}[")]
              for c in columns}
    get = fmu.getReal if cls is FMU2Slave else fmu.getFloat64
    size = {c: int(np.prod([int(d.start) for d in vs[0].dimensions])) if cls is FMU3Slave and vs[0].dimensions else 1
            for c, vs in wanted.items()}
    feed = Input(fmu, md, signals) if signals is not None else None
    got = {c: [] for c in columns}
    try:
        for k in range(n + 1):
            t = start + k * h
            if feed is not None:
                feed.apply(t)
            if k % every == 0 or k == n:
                for c, vs in wanted.items():
                    got[c].append(get([v.valueReference for v in vs], nValues=size[c]) if cls is FMU3Slave
                                  else get([v.valueReference for v in vs]))
            if k < n:
                fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    finally:
        fmu.terminate()
        fmu.freeInstance()
    return {c: np.array(v) for c, v in got.items()}


def _check(path, name, tmp_path, schema, replay):
    experiment, inputs, outputs = _load(path, tmp_path, schema)
    e = load(name).default_experiment
    assert (experiment["startTime"], experiment["stopTime"], experiment["stepSize"]) == \
        (e.start_time, e.stop_time, e.step_size), "the whole default experiment"
    assert outputs["time"][0] == e.start_time and outputs["time"][-1] == e.stop_time and len(outputs) > 100
    if inputs is not None:
        np.testing.assert_array_equal(inputs["time"], outputs["time"])
    if not replay:
        return
    columns = [c for c in outputs.dtype.names if c != "time"]
    got = _replay(path, experiment, inputs, tmp_path, columns)
    for c in columns:
        np.testing.assert_array_equal(np.reshape(got[c], (len(outputs), -1)), np.reshape(outputs[c], (len(outputs), -1)),
                                      err_msg=f"{name}: {c}")


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", COMPONENTS)
def test_reference_results_are_valid_read_back_and_reproduced(fmu_paths, name, version, tmp_path, schema):
    _check(fmu_paths[name, version], name, tmp_path, schema, (name, version) in REPLAYED)


@pytest.mark.parametrize("role", ("PSMC", "Plant"))
def test_an_fmi3_array_fmus_reference_results_hold_its_elements(arm2_fmus, role, tmp_path, schema):
    paths, names = arm2_fmus
    _check(paths[role], names[role], tmp_path, schema, True)
    with zipfile.ZipFile(paths[role]) as z:
        header = z.read(f"{FOLDER}{names[role]}_out.csv").decode().splitlines()[:2]
    assert all(len(cell.split(" ")) == 2 for cell in header[1].split(",")[1:3]), header  # q of 2 elements, or u


def _wiring(name):
    """{input element: the loop column feeding it} of built-in ``name`` as psmc's own systems wire it:
    cosim.system.closed_loop (a controller, the Plant), with_monitor, the report's with_envelope."""
    loop = closed_loop()
    if name in ("PSMC", "SMC", "PID", "Plant"):
        target, system = ("plant" if name == "Plant" else "controller"), loop
    elif name == "Monitor":
        target, system = "monitor", with_monitor(loop)
    else:
        target, system = "envelope", with_envelope(loop, CHANNELS)
    return {d.partition(".")[2]: s for s, d in system.connections if d.startswith(f"{target}.")}


@pytest.mark.parametrize("version", [2, 3])
def test_the_inputs_are_the_reference_loop_of_psmcs_master(fmu_paths, fmu_dir, version, tmp_path):
    """Every FMU's inputs file holds, at each of its rows, the values psmc's master gives that input in
    the loop Reference -> PSMC -> Plant (every parameter at its start value), wired as psmc's systems
    wire it (an input they leave unconnected at its start value); the Reference's outputs are the loop's."""
    tables = {}
    for name in COMPONENTS:
        with zipfile.ZipFile(fmu_paths[name, version]) as z:
            member = f"{name}_in.csv" if load(name).of("input") else f"{name}_out.csv"
            (tmp_path / member).write_bytes(z.read(FOLDER + member))
        tables[name] = read_csv(str(tmp_path / member))
    h = load("PSMC").default_experiment.step_size
    steps = [np.rint(t["time"] / h).astype(int) for t in tables.values()]
    every = gcd(*(int(np.gcd.reduce(np.diff(s))) for s in steps))
    run = simulate(closed_loop(), 10.0, h, fmi_version=version, record_every=every, fmu_dir=fmu_dir, q_limit=np.inf)
    at = {round(t / h): i for i, t in enumerate(run.index)}
    for name, table in tables.items():
        rows = [at[round(t / h)] for t in table["time"]]
        component = load(name)
        if not component.of("input"):
            for c in table.dtype.names[1:]:
                np.testing.assert_array_equal(run[f"reference.{c}"].to_numpy()[rows], table[c], err_msg=c)
            continue
        feeds = _wiring(name)
        assert feeds, name
        for v in component.of("input"):
            want = run[feeds[v.name]].to_numpy()[rows] if v.name in feeds else np.full(len(rows), v.start)
            np.testing.assert_array_equal(table[v.name], want, err_msg=f"{name}.{v.name} (FMI {version})")


def test_an_fmus_fingerprint_follows_its_reference_loop_partners(monkeypatch):
    """A Plant's reference results are fed by its family's PSMC: a change of the PSMC's sources alone
    must make the Plant's build stale (its fingerprint changes), and a component with no family keeps
    its own sources' fingerprint."""
    from psmc_cosim.building import build

    before = {n: build.fingerprint(n, 3) for n in ("Plant", "Reference", "PSMC")}
    real = build.source_fingerprint
    monkeypatch.setattr(build, "source_fingerprint", lambda n, v: "changed" if n == "PSMC" else real(n, v))
    after = {n: build.fingerprint(n, 3) for n in ("Plant", "Reference", "PSMC")}
    assert after["Plant"] != before["Plant"] and after["Reference"] != before["Reference"]
    assert after["PSMC"] != before["PSMC"]

    def no_family(name):
        raise build.BuildError(f"{name}: no reference loop")
    monkeypatch.setattr(build.reference_loop, "family", no_family)
    assert build.fingerprint("Plant", 3) == hashlib.sha256(real("Plant", 3).encode()).hexdigest()


def _instance(fmu_paths, name, version, folder):
    root = extract(str(fmu_paths[name, version]), unzipdir=str(folder / "fmu"))
    return reference_runs.Instance(root, load(name), version, name, 0.0)


def test_the_driver_interpolates_uneven_rows_as_fmpys_input(fmu_paths, tmp_path):
    """A PSMC (FMI 2) replayed by the driver from 7 rows at uneven times, the first after the start
    and the last before the end (held outside them), gives the outputs of the same steps run with
    fmpy's Input and fmpy's getReal, to the last bit."""
    component, h, n, every = load("PSMC"), 1e-5, 400, 3
    names = [v.name for v in component.of("input")]
    times = np.array([0.0105, 0.05, 0.0512, 0.13, 0.2, 0.31, 0.37]) * 1e-2
    rng = np.random.default_rng(7)
    table = np.array([[v.start for v in component.of("input")]] * len(times))
    for j, name in enumerate(names):
        if name in ("q", "qd", "q_d", "qd_d", "qdd_d"):
            table[:, j] = rng.uniform(-0.02, 0.02, len(times))
    inst = _instance(fmu_paths, "PSMC", 2, tmp_path)
    try:
        got, failure = reference_runs.replay(inst, 0.0, h, n, every, times, table, tmp_path / "cache")
    finally:
        inst.free()
    assert failure.text(["PSMC"], 2, 0.0, h) == "no failure"
    assert got.shape == (n // every + 2, len(component.of("output")))
    signals = np.zeros(len(times), dtype=[("time", "f8"), *((c, "f8") for c in names)])
    signals["time"] = times
    for j, name in enumerate(names):
        signals[name] = table[:, j]
    outputs = [v.name for v in component.of("output")]
    want = _replay(fmu_paths["PSMC", 2], dict(startTime=0.0, stopTime=n * h, stepSize=h, outputInterval=every * h),
                   signals, tmp_path / "fmpy", outputs)
    np.testing.assert_array_equal(got, np.column_stack([want[c] for c in outputs]))
    assert np.ptp(got[:, outputs.index("u")]) > 0, "the inputs moved the outputs"


def test_the_driver_names_the_fmu_and_the_call_that_failed(fmu_paths, tmp_path):
    """The PSMC refuses a NaN coupling force (fmi3Error): fed q = NaN, the replay ends at its start,
    and the error names the FMU and the FMI 3 call."""
    component = load("PSMC")
    table = np.array([[np.nan if v.name.startswith("q[") or v.name == "q" else v.start for v in component.of("input")]] * 2)
    inst = _instance(fmu_paths, "PSMC", 3, tmp_path)
    try:
        got, failure = reference_runs.replay(inst, 0.0, 1e-3, 10, 1, np.array([0.0, 0.01]), table, tmp_path / "cache")
        assert len(got) == 0
        text = failure.text(["PSMC"], 3, 0.0, 1e-3)
        assert text.startswith(("fmi3GetFloat64 of PSMC returned 3", "fmi3DoStep of PSMC returned 3",
                                "fmi3SetFloat64 of PSMC returned 3")), text
        with pytest.raises(BuildError, match="PSMC: its recorded inputs are not 3 rows"):
            reference_runs.replay(inst, 0.0, 1e-3, 10, 1, np.array([0.0, 0.005, 0.01]), table, tmp_path / "cache")
    finally:
        inst.free()
