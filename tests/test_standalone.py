"""The FMUs of a plant spec stand alone (issue 30, item 7): a plain fmpy master written here (not
psmc's), Gauss-Seidel Reference -> controller -> Plant wired by name, sets NO parameter and must
give what `psmc simulate` gives, to 1e-9 relative, for the shipped specs and a URDF arm.

At each communication point t_k the master reads the Plant's measured q and qd, then hands the
Reference's outputs and those to the controller, the controller's u to the Plant, records the
Plant's q and the controller's u, and steps every FMU from t_k to t_k + h.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from psmc_cosim.cli import main
from psmc_cosim.cosim.results import read_result
from psmc_cosim.plants import generate
from psmc_cosim.plants.load import load

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples" / "plants"
ARM3_URDF = Path(__file__).parent / "robots" / "arm3.urdf"
WIRES = [("reference", f"{x}", "controller", f"{x}") for x in ("q_d", "qd_d", "qdd_d", "qddd_d")] + [
    ("plant", "q_meas", "controller", "q"), ("plant", "qd_meas", "controller", "qd"), ("controller", "u", "plant", "u")]


class Fmu:
    """One FMU instance on fmpy's FMU2Slave / FMU3Slave, its variables by name: an FMI 3 array
    whole, an FMI 2 array as its elements ``q[1]`` .. ``q[n]``."""

    def __init__(self, path, instance, version):
        md = read_model_description(str(path))
        self.version, self.vars = version, {v.name: v for v in md.modelVariables}
        cls = FMU2Slave if version == 2 else FMU3Slave
        self.fmu = cls(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=md.coSimulation.modelIdentifier,
                       instanceName=instance)
        self.fmu.instantiate()
        if version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.exitInitializationMode()

    def refs(self, name):
        """(value references, number of values) of variable ``name``."""
        if self.version == 3:
            v = self.vars[name]
            n = math.prod(int(d.start) for d in v.dimensions) if v.dimensions else 1
            return [v.valueReference], n
        names = [name] if name in self.vars else [k for k in self.vars if k.startswith(f"{name}[")]
        return [self.vars[k].valueReference for k in names], len(names)

    def get(self, name):
        vrs, n = self.refs(name)
        return list(self.fmu.getReal(vrs) if self.version == 2 else self.fmu.getFloat64(vrs, nValues=n))

    def set(self, name, values):
        vrs, _ = self.refs(name)
        (self.fmu.setReal if self.version == 2 else self.fmu.setFloat64)(vrs, values)


def standalone(fmus, step, steps):
    """Rows (t, plant q..., controller u...) of the loop ``fmus`` {instance: Fmu}, every point."""
    rows = []
    for k in range(steps + 1):
        t = k * step
        values = {("plant", "q_meas"): fmus["plant"].get("q_meas"), ("plant", "qd_meas"): fmus["plant"].get("qd_meas")}
        for instance in ("reference", "controller", "plant"):
            for src, out, dst, inp in WIRES:
                if dst == instance:
                    fmus[dst].set(inp, values[src, out])
            for name in ("q_d", "qd_d", "qdd_d", "qddd_d") if instance == "reference" else ("u",):
                if instance != "plant":
                    values[instance, name] = fmus[instance].get(name)
        rows.append([t, *fmus["plant"].get("q"), *fmus["controller"].get("u")])
        if k < steps:
            for f in fmus.values():
                f.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
    for f in fmus.values():
        f.fmu.terminate()
        f.fmu.freeInstance()
    return np.array(rows)


@pytest.fixture(scope="module")
def urdf_arm(tmp_path_factory):
    out = tmp_path_factory.mktemp("urdf") / "arm3.toml"
    assert main(["plant", "import", str(ARM3_URDF), "--out", str(out), "--step", "1e-3", "--sampled-k", "--no-premise-run"]) == 0
    return out


CASES = [("arm2", 1e-5, 0.05, 3), ("arm3", 1e-5, 0.05, 3), ("maglev", 1e-5, 0.05, 3), ("duffing", 1e-5, 0.05, 3),
         ("arm2", 1e-5, 0.05, 2), ("maglev", 1e-5, 0.05, 2), ("urdf", 1e-3, 1.0, 3)]


@pytest.mark.parametrize("name, step, stop, version", CASES)
def test_a_plain_fmpy_master_with_no_parameter_set_equals_psmc_simulate(name, step, stop, version, urdf_arm,
                                                                       tmp_path, monkeypatch):
    path = urdf_arm if name == "urdf" else EXAMPLES / f"{name}.toml"
    fmu_dir = tmp_path / "fmus"
    monkeypatch.setattr("psmc_cosim.building.build.DEFAULT_BUILD_DIR", fmu_dir)
    out = tmp_path / "psmc.csv"
    assert main(["simulate", "sine", "--plant", str(path), "--step", f"{step:g}", "--stop", f"{stop:g}",
                 "--fmi", str(version), "--out", str(out)]) == 0
    expected = read_result(out)
    names = generate.names(load(path))
    fmus = {inst: Fmu(fmu_dir / f"fmi{version}" / f"{names[role]}.fmu", inst, version)
            for inst, role in (("reference", "Reference"), ("controller", "PSMC"), ("plant", "Plant"))}
    got = standalone(fmus, step, int(round(stop / step)))
    q = [c for c in expected.columns if c == "plant.q" or c.startswith("plant.q[")]
    u = [c for c in expected.columns if c == "controller.u" or c.startswith("controller.u[")]
    want = np.column_stack([expected.index.to_numpy(), expected[q + u].to_numpy()])
    assert got.shape == want.shape and len(q) == len(u) >= 1
    for j in range(1, want.shape[1]):
        scale = np.max(np.abs(want[:, j]))
        assert scale > 0 and np.max(np.abs(got[:, j] - want[:, j])) <= 1e-9 * scale, (name, j)


def test_build_out_holds_the_fmus_and_nothing_else(tmp_path, monkeypatch):
    """`psmc build --plant SPEC --out DIR` (issue 30, items 2 and 5): DIR holds the spec's seven FMUs,
    each named after the spec, and no lock or stamp; the lock stays in the build cache."""
    cache = tmp_path / "cache"
    monkeypatch.setattr("psmc_cosim.building.build.DEFAULT_BUILD_DIR", cache)
    out = tmp_path / "out"
    assert main(["build", "--plant", str(EXAMPLES / "maglev.toml"), "--out", str(out), "--fmi", "3",
                 "--platforms", "x86_64-linux"]) == 0
    files = sorted(str(p.relative_to(out)) for p in out.rglob("*"))
    roles = ("Plant", "PSMC", "SMC", "Reference", "PID", "Monitor", "Envelope")
    assert files == sorted(["fmi3", *(f"fmi3/Maglev{r}.fmu" for r in roles)])
    assert sorted(p.suffix for p in (cache / "locks").iterdir()) == [".lock"] * 7
