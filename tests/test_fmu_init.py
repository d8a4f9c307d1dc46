"""The PSMC evaluates its model at the inputs the master connects, not at their zero start values
(issue 29, item 6), and never clips a NaN coupling force into a limit (issue 30).

tests/plants/singular_outside.toml: a unit mass q̈ = u with the model M̂(x) = m_hat·x², singular
only at x = 0, outside the operating range [0.5, 1.5]; the loop starts at x = 0.8. Before, the
PSMC computed its outputs in ExitInitializationMode at q = 0 and `psmc simulate` failed there.
tests/plants/singular_outside2.toml is the 2-DOF case (M̂ singular where x = 0 or y = 0).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from psmc_cosim.building.build import ensure_fmu
from psmc_cosim.building.components import load
from psmc_cosim.cli import main
from psmc_cosim.cosim.results import read_result
from psmc_cosim.cosim.slave import FMUError, Slave
from psmc_cosim.plants import generate

from test_standalone import Fmu, standalone

SPEC = Path(__file__).parent / "plants" / "singular_outside.toml"
SPEC2 = Path(__file__).parent / "plants" / "singular_outside2.toml"
EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "plants"
Q0 = 0.8                                    # the spec's [initial] q0


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """(names, {version: PSMC FMU path}, the build folder) of the spec."""
    _, names = generate.from_file(SPEC)
    out = tmp_path_factory.mktemp("singular")
    return names, {v: ensure_fmu(names["PSMC"], v, out) for v in (2, 3)}, out


def _simulate(tmp_path, monkeypatch, fmu_dir, *args, spec=SPEC):
    monkeypatch.setattr("psmc_cosim.building.build.DEFAULT_BUILD_DIR", fmu_dir)
    out = tmp_path / "run.csv"
    code = main(["simulate", "sine", "--plant", str(spec), "--step", "1e-3", "--stop", "1", "--out", str(out), *args])
    return code, out


@pytest.mark.parametrize("args", [("--fmi", "3"), ("--fmi", "2"), ("--fmi", "3", "--master", "jacobi")])
def test_a_2dof_model_singular_only_outside_the_range_simulates(tmp_path, monkeypatch, args):
    code, out = _simulate(tmp_path, monkeypatch, tmp_path / "fmus", *args, spec=SPEC2)
    assert code == 0
    result = read_result(out)
    assert len(result) == 1001 and np.isfinite(result.to_numpy()).all()
    for i, q0 in ((1, 0.8), (2, 0.85)):
        q, q_d = result[f"plant.q[{i}]"], result[f"reference.q_d[{i}]"]
        assert q.iloc[0] == q0 and q.min() > 0.5 and np.max(np.abs(q - q_d)) < 5e-3
    _, names = generate.from_file(SPEC2)
    assert [v.start for v in load(names["PSMC"]).array("q")] == [0.8, 0.85]


@pytest.mark.parametrize("args", [("--fmi", "3"), ("--fmi", "2"), ("--fmi", "3", "--master", "jacobi"),
                                  ("--fmi", "2", "--master", "jacobi")])
def test_psmc_simulate_runs_a_model_singular_only_outside_the_range(built, tmp_path, monkeypatch, args):
    code, out = _simulate(tmp_path, monkeypatch, built[2], *args)
    assert code == 0
    result = read_result(out)
    assert len(result) == 1001 and np.isfinite(result.to_numpy()).all()
    assert result["plant.q"].iloc[0] == Q0
    assert result["plant.q"].min() > 0.5           # it stays inside the range, far from x = 0
    assert np.max(np.abs(result["plant.q"] - result["reference.q_d"])) < 5e-3


def test_a_loop_started_at_x_0_is_a_clear_error_naming_the_model(built, tmp_path, monkeypatch, capsys):
    """plant.q0 = 0 hands the PSMC the singular point at t = 0: exit 2 and the FMU's message (it
    was "internal error", exit 1, when ExitInitializationMode failed at the inputs' start values)."""
    code, _ = _simulate(tmp_path, monkeypatch, built[2], "--set", "plant.q0=0")
    err = capsys.readouterr().err
    assert code == 2
    assert ("an FMI call failed at t = 0: controller: SingularOutsidePSMC 'controller': the model's mass matrix "
            "A-hat is singular") in err


@pytest.mark.parametrize("version", (2, 3))
def test_at_x_0_the_psmc_fails_with_an_error_naming_the_model(built, version):
    """The model really is singular at 0: inputs set there give fmiError and a message, no crash."""
    names, fmus, _ = built
    psmc = load(names["PSMC"])
    slave = Slave(str(fmus[version]), "controller")
    try:
        slave.initialize()
        slave.call("exitInitializationMode")           # no model evaluation yet: nothing fails here
        slave.call("setFloat64" if version == 3 else "setReal", [psmc.array("q")[0].vr], [0.0])
        with pytest.raises(FMUError, match=r"SingularOutsidePSMC 'controller': the model's mass matrix A-hat is singular"):
            slave.call("getFloat64" if version == 3 else "getReal", [psmc.array("u")[0].vr])
    finally:
        slave.free()


@pytest.mark.parametrize("version", (2, 3))
def test_the_psmc_evaluates_its_model_at_the_inputs_set_after_initialization(built, version):
    """q = 0 (singular) while initializing, then the master connects q = q0 before it reads the
    outputs: ExitInitializationMode must not evaluate the model at q = 0."""
    names, fmus, _ = built
    psmc = load(names["PSMC"])
    q, u = psmc.array("q")[0].vr, psmc.array("u")[0].vr
    set_real, get_real = ("setFloat64", "getFloat64") if version == 3 else ("setReal", "getReal")
    slave = Slave(str(fmus[version]), "controller")
    try:
        slave.call(set_real, [q], [0.0])
        slave.initialize()
        slave.call("exitInitializationMode")
        slave.call(set_real, [q], [Q0])
        assert slave.call(get_real, [u]) == [0.0]      # p0 = q0: no coupling force
        slave.call("doStep", currentCommunicationPoint=0.0, communicationStepSize=1e-3)
        assert np.isfinite(slave.call(get_real, [u])).all()
    finally:
        slave.free()


def test_the_psmc_inputs_start_where_the_loop_starts(built):
    md = read_model_description(str(built[1][3]))
    starts = {v.name: float(v.start) for v in md.modelVariables if v.causality == "input"}
    assert starts == {"q": Q0, "qd": 0.0, "q_d": 0.0, "qd_d": 0.0, "qdd_d": 0.0, "qddd_d": 0.0}


@pytest.mark.parametrize("version", (2, 3))
def test_fmpy_runs_the_psmc_alone_at_its_start_values(built, version):
    """fmpy.simulate_fmu sets nothing: the inputs stay at their start values (the loop's t = 0)."""
    result = simulate_fmu(str(built[1][version]), stop_time=0.01, output_interval=1e-3)
    for name in ("u", "f_smc", "s", "p"):
        column = name if name in result.dtype.names else f"{name}[1]"
        assert np.isfinite(result[column]).all(), name
    column = "u" if "u" in result.dtype.names else "u[1]"
    assert result[column][0] == 0.0      # p0 = q0 and pd0 = qd0 = 0: no coupling force at t = 0


@pytest.mark.parametrize("version", (2, 3))
def test_a_plain_fmpy_master_runs_the_loop_as_psmc_simulate(built, tmp_path, monkeypatch, version):
    code, out = _simulate(tmp_path, monkeypatch, built[2], "--fmi", str(version))
    assert code == 0
    expected = read_result(out)
    names = built[0]
    fmus = {inst: Fmu(ensure_fmu(names[role], version, built[2]), inst, version)
            for inst, role in (("reference", "Reference"), ("controller", "PSMC"), ("plant", "Plant"))}
    got = standalone(fmus, 1e-3, 1000)
    assert np.isfinite(got).all()
    for j, column in ((1, "plant.q"), (2, "controller.u")):
        want = expected[column if column in expected else f"{column}[1]"].to_numpy()
        assert np.max(np.abs(got[:, j] - want)) <= 1e-9 * np.max(np.abs(want)), column


def _nan_force(version, c, out):
    """PSMC ``c`` with u_max = 1 and q = −1e308, qd = 1e308 (p = pd = 0, P = 1e4, D = 10):
    P(p − q) = +inf and D(pd − qd) = −inf, so f_PD = NaN. Returns the FMUError of reading u."""
    slave = Slave(str(ensure_fmu(c.name, version, out)), "psmc")
    try:
        values = {"u_max": 1.0, "D": 10.0}
        slave.set_parameters(c, {v.name: values[v.base] for v in c.variables if v.base in values})
        slave.initialize()
        slave.call("exitInitializationMode")
        for name, x in (("q", -1e308), ("qd", 1e308)):
            elements = c.array(name)
            if version == 3:
                slave.call("setFloat64", [elements[0].vr], [x] * len(elements))
            else:
                slave.call("setReal", [v.vr for v in elements], [x] * len(elements))
        u = c.array("u")
        with pytest.raises(FMUError) as caught:
            if version == 3:
                slave.call("getFloat64", [u[0].vr], nValues=len(u))
            else:
                slave.call("getReal", [v.vr for v in u])
        return str(caught.value)
    finally:
        slave.free()


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("spec", (None, "arm2"))
def test_a_nan_coupling_force_is_an_error_not_the_limit(version, spec, tmp_path):
    """Before, fmax(−u_max, fmin(u_max, NaN)) made u = u_max: a NaN state read as full force.
    The built-in PSMC (n = 1) and the 2-DOF arm's."""
    c = load("PSMC" if spec is None else generate.from_file(EXAMPLES / f"{spec}.toml")[1]["PSMC"])
    message = _nan_force(version, c, tmp_path)
    assert f"{c.name} 'psmc': the coupling force u[1] = P(p - q) + D(pd - qd) is not a number" in message
