"""FMI 3.0 Model Exchange state machine of the Plant (issue 30): every ME call in every state, with the
allowed states of FMI 3.0 (sections 2.3 and 3.2) where they differ from FMI 2 (tests/test_model_exchange.py):
fmi3EnterEventMode only from Continuous-Time Mode (refused in Event Mode, as the Reference FMUs do),
fmi3GetNominalsOfContinuousStates from Initialization Mode on, not in Instantiated. And the Plant's
message when no acceleration can be computed names the model, the instance, what is not finite and
the state (it read "the mass matrix A is singular" for any huge state)."""
from __future__ import annotations

import ctypes
from pathlib import Path

import fmpy
import pytest
from fmpy import fmi3
from fmpy.fmi3 import FMU3Model

from psmc_cosim.building.build import ensure_fmu
from psmc_cosim.cosim.slave import FMUError, Slave
from psmc_cosim.plants import generate

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "plants"
STATES = ("instantiated", "initialization", "event", "continuous", "terminated", "error")
NX, NZ = 2, 6
GETTERS = {"initialization", "event", "continuous", "terminated", "error"}  # error: FMI 3's Terminated after an error
ALLOWED = {
    "fmi3EnterInitializationMode": {"instantiated"},
    "fmi3ExitInitializationMode": {"initialization"},
    "fmi3EnterEventMode": {"continuous"},  # FMI 2 also allows Event Mode; FMI 3.0 does not
    "fmi3UpdateDiscreteStates": {"event"},
    "fmi3EnterContinuousTimeMode": {"event"},
    "fmi3CompletedIntegratorStep": {"continuous"},
    "fmi3SetTime": {"event", "continuous"},  # as the Reference FMUs (the standard lists Continuous-Time Mode)
    "fmi3SetContinuousStates": {"continuous"},
    "fmi3GetContinuousStateDerivatives": GETTERS,
    "fmi3GetEventIndicators": GETTERS,
    "fmi3GetContinuousStates": GETTERS,
    "fmi3GetNominalsOfContinuousStates": GETTERS,  # FMI 2: Instantiated too, not Initialization Mode
    "fmi3GetNumberOfContinuousStates": set(STATES),
    "fmi3GetNumberOfEventIndicators": set(STATES),
    "fmi3Terminate": {"event", "continuous"},
    "fmi3EnterStepMode": set(),  # co-simulation with Event Mode only: not supported
    "fmi3Reset": set(STATES),
}


@pytest.fixture(scope="module")
def fmu_dir3(tmp_path_factory):
    return tmp_path_factory.mktemp("fmi3_states")


@pytest.fixture(scope="module")
def plant3(fmu_dir3):
    return ensure_fmu("Plant", 3, fmu_dir3)


@pytest.fixture(scope="module")
def arm2_plant(fmu_dir3):
    loaded, names = generate.from_file(EXAMPLES / "arm2.toml")
    return {v: ensure_fmu(names["Plant"], v, fmu_dir3) for v in (2, 3)}


class Instance3:
    """An FMI 3 Model Exchange (or co-simulation) instance of ``path`` driven by raw calls, its log in ``messages``."""

    def __init__(self, path, name="plant", model_exchange=True):
        md = fmpy.read_model_description(str(path))
        self.fmu = FMU3Model(guid=md.guid, unzipDirectory=fmpy.extract(str(path)),
                             modelIdentifier=md.modelExchange.modelIdentifier, instanceName=name)
        self.messages = []
        self._cb = fmi3.fmi3LogMessageCallback(lambda env, status, cat, msg: self.messages.append(msg.decode()))
        dll = self.dll = self.fmu.dll
        if model_exchange:
            self.c = dll.fmi3InstantiateModelExchange(name.encode(), md.guid.encode(), None, 0, 0, None, self._cb)
        else:
            self.c = dll.fmi3InstantiateCoSimulation(name.encode(), md.guid.encode(), None, 0, 0, 0, 0, None, 0, None,
                                                     self._cb, fmi3.fmi3IntermediateUpdateCallback())
        assert self.c

    def go(self, state):
        """From Instantiated to ``state`` (every call must succeed)."""
        path = {"initialization": ["init"], "event": ["init", "exit"], "continuous": ["init", "exit", "uds", "ctm"],
                "terminated": ["init", "exit", "term"], "error": ["init", "exit", "uds", "ctm"]}.get(state, [])
        for step in path:
            assert self.call({"init": "fmi3EnterInitializationMode", "exit": "fmi3ExitInitializationMode",
                              "uds": "fmi3UpdateDiscreteStates", "ctm": "fmi3EnterContinuousTimeMode",
                              "term": "fmi3Terminate"}[step]) == 0, (step, self.messages)
        if state == "error":
            assert self.dll.fmi3SetContinuousStates(self.c, (ctypes.c_double * 1)(), 1) == 3  # a wrong nx: Error
        return self

    def call(self, name, nx=NX, nz=NZ):
        c, dll = self.c, self.dll
        x = (ctypes.c_double * 12)(*([0.1] * 12))
        b = [fmi3.fmi3Boolean() for _ in range(5)]
        t, n = fmi3.fmi3Float64(), ctypes.c_size_t()
        ref = ctypes.byref
        calls = {
            "fmi3EnterInitializationMode": lambda: dll.fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0),
            "fmi3ExitInitializationMode": lambda: dll.fmi3ExitInitializationMode(c),
            "fmi3EnterEventMode": lambda: dll.fmi3EnterEventMode(c),
            "fmi3UpdateDiscreteStates": lambda: dll.fmi3UpdateDiscreteStates(c, *map(ref, b), ref(t)),
            "fmi3EnterContinuousTimeMode": lambda: dll.fmi3EnterContinuousTimeMode(c),
            "fmi3CompletedIntegratorStep": lambda: dll.fmi3CompletedIntegratorStep(c, 1, ref(b[0]), ref(b[1])),
            "fmi3SetTime": lambda: dll.fmi3SetTime(c, 0.0),
            "fmi3SetContinuousStates": lambda: dll.fmi3SetContinuousStates(c, x, nx),
            "fmi3GetContinuousStateDerivatives": lambda: dll.fmi3GetContinuousStateDerivatives(c, x, nx),
            "fmi3GetEventIndicators": lambda: dll.fmi3GetEventIndicators(c, x, nz),
            "fmi3GetContinuousStates": lambda: dll.fmi3GetContinuousStates(c, x, nx),
            "fmi3GetNominalsOfContinuousStates": lambda: dll.fmi3GetNominalsOfContinuousStates(c, x, nx),
            "fmi3GetNumberOfContinuousStates": lambda: dll.fmi3GetNumberOfContinuousStates(c, ref(n)),
            "fmi3GetNumberOfEventIndicators": lambda: dll.fmi3GetNumberOfEventIndicators(c, ref(n)),
            "fmi3Terminate": lambda: dll.fmi3Terminate(c),
            "fmi3EnterStepMode": lambda: dll.fmi3EnterStepMode(c),
            "fmi3Reset": lambda: dll.fmi3Reset(c),
        }
        return calls[name]()

    def free(self):
        self.dll.fmi3FreeInstance(self.c)


@pytest.mark.parametrize("state", STATES)
@pytest.mark.parametrize("name", sorted(ALLOWED))
def test_every_fmi3_me_call_in_every_state(plant3, name, state):
    inst = Instance3(plant3).go(state)
    before = len(inst.messages)
    status = inst.call(name)
    if state in ALLOWED[name]:
        assert status == 0, inst.messages[before:]
    else:
        assert status == 3 and len(inst.messages) > before, (status, inst.messages[before:])
    inst.free()


def test_enter_event_mode_in_event_mode_is_an_error_that_names_the_state(plant3):
    inst = Instance3(plant3).go("event")
    assert inst.call("fmi3EnterEventMode") == 3
    assert inst.messages[-1] == "fmi3EnterEventMode must not be called in state Event Mode."
    # the refusal is an error: FMI 3 leaves only the getters, fmi3Reset and fmi3FreeInstance
    assert inst.call("fmi3EnterContinuousTimeMode") == 3
    assert inst.call("fmi3Reset") == 0 and inst.call("fmi3EnterInitializationMode") == 0
    inst.free()


def test_the_event_loop_of_an_fmi3_importer_runs(plant3):
    """Continuous-Time Mode -> fmi3EnterEventMode -> fmi3UpdateDiscreteStates -> back, twice."""
    inst = Instance3(plant3).go("continuous")
    for _ in range(2):
        for name in ("fmi3EnterEventMode", "fmi3SetTime", "fmi3UpdateDiscreteStates", "fmi3EnterContinuousTimeMode",
                     "fmi3SetContinuousStates", "fmi3GetContinuousStateDerivatives", "fmi3CompletedIntegratorStep"):
            assert inst.call(name) == 0, (name, inst.messages)
    inst.free()


def test_enter_event_mode_on_a_co_simulation_instance_is_refused(plant3):
    inst = Instance3(plant3, model_exchange=False)
    assert inst.call("fmi3EnterInitializationMode") == 0 and inst.call("fmi3ExitInitializationMode") == 0
    assert inst.call("fmi3EnterEventMode") == 3  # Step Mode, but eventModeUsed is false (hasEventMode=false)
    assert "co-simulation" in inst.messages[-1]
    inst.free()


# ---------------------------------------------------------------- the Plant's message
def _values(version, vr, name, values):
    """(value references, values) of the array ``name``: FMI 2 one per element, FMI 3 the array."""
    return ([vr[f"{name}[{i + 1}]"] for i in range(len(values))] if version == 2 else [vr[name]]), values


@pytest.mark.parametrize("version", [2, 3])
def test_a_huge_velocity_is_reported_as_such_naming_the_model(arm2_plant, version):
    """qd = 1e160: the arm's Coriolis forces (~ qd^2) overflow. The message names the model and the
    instance, says that f is not finite, and gives t, q and qd; it does not blame the mass matrix."""
    slave = Slave(arm2_plant[version], "arm", kind="me")
    slave.initialize(0.0)
    slave.call("exitInitializationMode")
    slave.call("newDiscreteStates" if version == 2 else "updateDiscreteStates")
    slave.call("enterContinuousTimeMode")
    slave.call("setContinuousStates", (ctypes.c_double * 4)(0.1, 0.2, 1e160, 1e160), 4)
    with pytest.raises(FMUError) as err:
        slave.call("getDerivatives" if version == 2 else "getContinuousStateDerivatives", (ctypes.c_double * 4)(), 4)
    assert str(err.value) == ("arm: Arm2Plant 'arm': f of A qdd = f + B u + d is not finite (the state is too large) "
                              "at t = 0, q = [0.1, 0.2], qd = [1e+160, 1e+160].")
    assert "singular" not in str(err.value)
    slave.free()


@pytest.mark.parametrize("version", [2, 3])
def test_a_co_simulation_plant_started_at_a_huge_state_says_so(arm2_plant, version):
    """qd0 = (1e160, -1e160): the outputs at t = 0 (computed when first read, after Initialization
    Mode, from the inputs as then set) fail."""
    slave = Slave(arm2_plant[version], "plant2")
    vr = {v.name: v.valueReference for v in fmpy.read_model_description(str(arm2_plant[version])).modelVariables}
    slave.call("setReal" if version == 2 else "setFloat64", *_values(version, vr, "qd0", [1e160, -1e160]))
    slave.initialize(0.0)
    slave.call("exitInitializationMode")
    with pytest.raises(FMUError) as err:
        if version == 2:
            slave.call("getReal", [vr["qdd[1]"]])
        else:
            slave.call("getFloat64", [vr["qdd"]], nValues=2)
    assert "Arm2Plant 'plant2': f of A qdd = f + B u + d is not finite" in str(err.value)
    assert "at t = 0, q = [0, 0], qd = [1e+160, -1e+160]." in str(err.value)
    slave.free()


@pytest.mark.parametrize("version", [2, 3])
def test_a_step_that_overflows_names_the_rk4_stage(arm2_plant, version):
    """qd0 = (1e100, 0): f ~ qd^2 = 1e200 is finite at t = 0, so the outputs are; the second RK4 stage of
    doStep (at t + dt/2, qd ~ dt/2 * 1e200) overflows, and the message gives that stage's time and state."""
    slave = Slave(arm2_plant[version], "plant2")
    vr = {v.name: v.valueReference for v in fmpy.read_model_description(str(arm2_plant[version])).modelVariables}
    slave.call("setReal" if version == 2 else "setFloat64", *_values(version, vr, "qd0", [1e100, 0.0]))
    slave.call("setInteger" if version == 2 else "setInt32", [vr["n_sub"]], [1])
    slave.initialize(0.0)
    slave.call("exitInitializationMode")
    with pytest.raises(FMUError) as err:
        slave.call("doStep", 0.0, 1e-3)
    assert "Arm2Plant 'plant2': f of A qdd = f + B u + d is not finite (the state is too large) at t = 0.0005, q = [" \
        in str(err.value)
    slave.free()
