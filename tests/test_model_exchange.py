"""The Plant's Model Exchange interface (issue 23): both checkers on both interfaces, fmpy's CVode
run driven by a co-simulation run's u reproduces its q, the master's RK4 Model Exchange loop
equals the co-simulation bit for bit (n = 1, FMI 2 and 3; the arm2 spec, n = 2), and every ME
call in every state of the state machine (and with wrong sizes) is refused with a message."""
from __future__ import annotations

import ctypes
import subprocess
import sys
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Model
from fmpy.validation import validate_fmu

from psmc_cosim.building.build import ensure_fmu
from psmc_cosim.building.components import load
from psmc_cosim.cosim import exchange, scenarios
from psmc_cosim.cosim.master import simulate
from psmc_cosim.plants import generate

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "plants"
STEP, STOP = 1e-4, 0.05
RTOL = 1e-12  # CVode: relative tolerance, and absolute = RTOL times the nominal (1)


@pytest.fixture(scope="module")
def me_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("me_fmus")


@pytest.fixture(scope="module")
def plant(me_dir):
    return {v: ensure_fmu("Plant", v, me_dir) for v in (2, 3)}


@pytest.mark.parametrize("version", [2, 3])
def test_both_interfaces_pass_both_checkers(plant, version):
    md = fmpy.read_model_description(str(plant[version]))
    assert md.modelExchange is not None and md.coSimulation is not None
    assert len(md.derivatives) == 2
    assert (md.numberOfEventIndicators if version == 2 else len(md.eventIndicators)) == 6
    assert validate_fmu(str(plant[version])) == []
    fmutool = str(Path(sys.executable).parent / "fmutool")
    proc = subprocess.run([fmutool, "-input", str(plant[version]), "-check"], capture_output=True, text=True)
    assert proc.returncode == 0 and "ERROR" not in proc.stdout + proc.stderr


@pytest.mark.parametrize("version", [2, 3])
def test_a_plant_spec_plant_of_two_coordinates_has_both_interfaces(me_dir, version):
    loaded, names = generate.from_file(EXAMPLES / "arm2.toml")
    path = ensure_fmu(names["Plant"], version, me_dir)
    md = fmpy.read_model_description(str(path))
    assert md.modelExchange is not None and md.coSimulation is not None
    # x = (q1, q2, qd1, qd2): FMI 2 one derivative per element, FMI 3 one per array
    assert len(md.derivatives) == (4 if version == 2 else 2)
    assert validate_fmu(str(path)) == []
    fmutool = str(Path(sys.executable).parent / "fmutool")
    proc = subprocess.run([fmutool, "-input", str(path), "-check"], capture_output=True, text=True)
    assert proc.returncode == 0 and "ERROR" not in proc.stdout + proc.stderr


@pytest.mark.parametrize("name", ["PSMC", "SMC", "PID", "Reference", "Monitor", "Envelope"])
def test_the_sampled_data_components_stay_co_simulation_only(name):
    assert load(name).interfaces == ("cs",)


def _co_simulation(version, me_dir, plant_options=None, system=None):
    system = system or scenarios.get("sine").system({})
    return simulate(system, STOP, STEP, fmi_version=version, fmu_dir=me_dir, plant=plant_options)


@pytest.mark.parametrize("version", [2, 3])
def test_master_rk4_model_exchange_equals_co_simulation_bit_for_bit(me_dir, version):
    cs = _co_simulation(version, me_dir)
    me = _co_simulation(version, me_dir, exchange.options("model-exchange", "rk4"))
    assert list(cs.columns) == list(me.columns)
    assert np.array_equal(cs.to_numpy(), me.to_numpy())  # every column, every row, to the last bit


@pytest.mark.parametrize("overrides", [
    {"plant.loss_start": 0.01, "plant.loss_end": 0.02},  # edges on communication points
    {"plant.n_sub": 4, "plant.loss_start": 0.01005, "plant.loss_end": 0.020075},  # edges inside a step
])
def test_master_rk4_equals_co_simulation_through_an_actuator_loss(me_dir, overrides):
    system = scenarios.get("sine").system(overrides)
    cs = _co_simulation(3, me_dir, system=system)
    me = _co_simulation(3, me_dir, exchange.options("model-exchange"), system=system)
    assert (cs["plant.u_applied"] == 0).sum() > 50  # the loss window is there
    assert np.array_equal(cs.to_numpy(), me.to_numpy())


def test_master_rk4_model_exchange_equals_co_simulation_for_arm2(me_dir):
    loaded, names = generate.from_file(EXAMPLES / "arm2.toml")
    system = scenarios.for_plant("sine", loaded, generate.names(loaded)).system({})
    cs = simulate(system, 0.01, 1e-4, fmi_version=3, fmu_dir=me_dir)
    me = simulate(system, 0.01, 1e-4, fmi_version=3, fmu_dir=me_dir, plant=exchange.options("model-exchange"))
    assert np.array_equal(cs.to_numpy(), me.to_numpy())
    assert np.abs(cs["plant.q[2]"]).max() > 0  # the second coordinate moves


def test_master_cvode_is_close_to_co_simulation(me_dir):
    cs = _co_simulation(3, me_dir)
    me = _co_simulation(3, me_dir, exchange.options("model-exchange", "cvode"))
    scale = np.abs(cs["plant.q"]).max()
    print(f"master CVode: max |dq| = {np.abs(cs['plant.q'] - me['plant.q']).max():.3g}, max |q| = {scale:.3g}")
    assert np.abs(cs["plant.q"] - me["plant.q"]).max() <= 1e-4 * scale  # measured 5e-6 (docs/guides/fmus.md)


@pytest.mark.parametrize("version", [2, 3])
def test_fmpy_cvode_driven_by_recorded_u_reproduces_q(plant, me_dir, version):
    cs = _co_simulation(version, me_dir)
    # the u the plant received: its u_applied (no actuator loss here)
    t, u, q = cs.index.to_numpy(), cs["plant.u_applied"].to_numpy(), cs["plant.q"].to_numpy()
    # u is held over [t_k, t_k + h): a step at every t_k, two rows with the same time
    times = np.repeat(t, 2)[1:]
    values = np.repeat(u, 2)[:-1]
    signal = np.array(list(zip(times, values)), dtype=[("time", float), ("u", float)])
    result = fmpy.simulate_fmu(str(plant[version]), fmi_type="ModelExchange", solver="CVode", stop_time=t[-1],
                               relative_tolerance=RTOL, output_interval=STEP, input=signal, output=["q"])
    q_me = np.interp(t, result["time"], result["q"])
    scale = np.abs(q).max()
    assert scale > 1e-6
    print(f"FMI {version}: max |q_ME - q_CS| = {np.abs(q_me - q).max():.3g}, max |q| = {scale:.3g}")
    assert np.abs(q_me - q).max() <= 1e-6 * scale  # measured: docs/guides/fmus.md, Model Exchange


# ---------------------------------------------------------------- the state machine
STATES = ("instantiated", "initialization", "event", "continuous", "terminated", "error")
NX, NZ = 2, 6
# allowed states of each ME call (instance.h / exchange.c)
ALLOWED = {
    "fmi2EnterEventMode": {"event", "continuous"},
    "fmi2NewDiscreteStates": {"event"},
    "fmi2EnterContinuousTimeMode": {"event"},
    "fmi2CompletedIntegratorStep": {"continuous"},
    "fmi2SetTime": {"event", "continuous"},
    "fmi2SetContinuousStates": {"continuous"},
    "fmi2GetDerivatives": {"initialization", "event", "continuous", "terminated", "error"},
    "fmi2GetEventIndicators": {"initialization", "event", "continuous", "terminated", "error"},
    "fmi2GetContinuousStates": {"initialization", "event", "continuous", "terminated", "error"},
    "fmi2GetNominalsOfContinuousStates": {"instantiated", "event", "continuous", "terminated", "error"},
}


def _instance(path, state, messages, kind=fmpy.fmi2.fmi2ModelExchange):
    md = fmpy.read_model_description(str(path))
    fmu = FMU2Model(guid=md.guid, unzipDirectory=fmpy.extract(str(path)), modelIdentifier="Plant", instanceName="p")
    cb = fmpy.fmi2.fmi2CallbackFunctions()
    cb.logger = fmpy.fmi2.fmi2CallbackLoggerTYPE(lambda env, name, status, cat, msg: messages.append(msg))
    cb.allocateMemory = fmpy.fmi2.fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    cb.freeMemory = fmpy.fmi2.fmi2CallbackFreeMemoryTYPE(fmpy.free)
    fmu._keep = cb
    fmu.component = fmu.fmi2Instantiate(b"p", kind, md.guid.encode(), b"", ctypes.byref(cb), 0, 0)
    assert fmu.component
    c, dll = fmu.component, fmu.dll
    steps = {"initialization": ["fmi2EnterInitializationMode"],
             "event": ["fmi2EnterInitializationMode", "fmi2ExitInitializationMode"],
             "continuous": ["fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "ncd", "fmi2EnterContinuousTimeMode"],
             "terminated": ["fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate"]}
    steps["error"] = steps["continuous"]
    for f in steps.get(state, []):
        if f == "ncd":
            assert dll.fmi2NewDiscreteStates(c, ctypes.byref(fmpy.fmi2.fmi2EventInfo())) == 0
        else:
            assert getattr(dll, f)(c) == 0, f
    if state == "error":
        assert dll.fmi2SetContinuousStates(c, (ctypes.c_double * 1)(), 1) == 3  # a wrong nx: Error
    return fmu


def _call(fmu, name, nx=NX, nz=NZ):
    c, dll = fmu.component, fmu.dll
    x = (ctypes.c_double * 12)(*([0.1] * 12))
    b1, b2 = ctypes.c_int(), ctypes.c_int()
    calls = {
        "fmi2EnterEventMode": lambda: dll.fmi2EnterEventMode(c),
        "fmi2NewDiscreteStates": lambda: dll.fmi2NewDiscreteStates(c, ctypes.byref(fmpy.fmi2.fmi2EventInfo())),
        "fmi2EnterContinuousTimeMode": lambda: dll.fmi2EnterContinuousTimeMode(c),
        "fmi2CompletedIntegratorStep": lambda: dll.fmi2CompletedIntegratorStep(c, 1, ctypes.byref(b1), ctypes.byref(b2)),
        "fmi2SetTime": lambda: dll.fmi2SetTime(c, 0.0),
        "fmi2SetContinuousStates": lambda: dll.fmi2SetContinuousStates(c, x, nx),
        "fmi2GetDerivatives": lambda: dll.fmi2GetDerivatives(c, x, nx),
        "fmi2GetEventIndicators": lambda: dll.fmi2GetEventIndicators(c, x, nz),
        "fmi2GetContinuousStates": lambda: dll.fmi2GetContinuousStates(c, x, nx),
        "fmi2GetNominalsOfContinuousStates": lambda: dll.fmi2GetNominalsOfContinuousStates(c, x, nx),
    }
    return calls[name]()


@pytest.mark.parametrize("state", STATES)
@pytest.mark.parametrize("name", sorted(ALLOWED))
def test_every_me_call_in_every_state(plant, name, state):
    messages = []
    fmu = _instance(plant[2], state, messages)
    before = len(messages)
    status = _call(fmu, name)
    if state in ALLOWED[name]:
        assert status == 0, messages[before:]
    else:
        assert status == 3 and len(messages) > before
    fmu.fmi2FreeInstance(fmu.component)


@pytest.mark.parametrize("name", ["fmi2SetContinuousStates", "fmi2GetDerivatives", "fmi2GetContinuousStates",
                                  "fmi2GetNominalsOfContinuousStates", "fmi2GetEventIndicators"])
@pytest.mark.parametrize("wrong", [0, 1, 3, 12])
def test_wrong_sizes_are_an_error_with_a_message(plant, name, wrong):
    messages = []
    fmu = _instance(plant[2], "continuous", messages)
    status = _call(fmu, name, nx=wrong, nz=wrong if wrong != NZ else 5)
    assert status == 3 and any(b"has" in m for m in messages)
    fmu.fmi2FreeInstance(fmu.component)


def test_me_calls_on_a_co_simulation_instance_are_refused(plant):
    messages = []
    fmu = _instance(plant[2], "instantiated", messages, kind=fmpy.fmi2.fmi2CoSimulation)
    assert _call(fmu, "fmi2GetNominalsOfContinuousStates") == 3
    assert any(b"co-simulation" in m for m in messages)
    fmu.fmi2FreeInstance(fmu.component)


def test_non_finite_states_are_refused(plant):
    messages = []
    fmu = _instance(plant[2], "continuous", messages)
    x = (ctypes.c_double * 2)(0.0, float("nan"))
    assert fmu.dll.fmi2SetContinuousStates(fmu.component, x, 2) == 3
    assert any(b"not finite" in m for m in messages)
    fmu.fmi2FreeInstance(fmu.component)


def test_cli_simulate_with_a_model_exchange_plant(tmp_path, me_dir, monkeypatch):
    from psmc_cosim import cli

    monkeypatch.setenv("PSMC_BUILD_DIR", str(me_dir))
    out = tmp_path / "me.csv"
    code = cli.main(["simulate", "sine", "--stop", "0.01", "--step", "1e-4", "--plant-interface", "model-exchange",
                     "--solver", "rk4", "--out", str(out)])
    assert code == 0 and out.is_file()
