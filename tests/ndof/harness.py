"""The Plant and PSMC model.c compiled for N_DOF = 2 with the hand-coded arm of arm_*.c and a
bare instance (driver.c), driven through ctypes: the vector law exercised before the shared
layer knew arrays, and kept as a test of the bare model code. Its config.h is the build's own of
the component sized to N = 2 (every array in consecutive slots)."""
from __future__ import annotations

import ctypes
import subprocess
import sys
from pathlib import Path

import numpy as np

from psmc_cosim.building.build import render
from psmc_cosim.building.components import load, sized

HERE = Path(__file__).resolve().parent
FMUS = HERE.parents[1] / "fmus"
N = 2

def declaration(component):
    """[(name, elements)]: the variables of ``component`` sized to N, in slot order after time."""
    sized_ = sized(load(component), N)
    out = {}
    for v in sized_.variables[1:]:
        out[v.base or v.name] = out.get(v.base or v.name, 0) + 1
    return list(out.items())


PLANT, PSMC, SMC = (declaration(name) for name in ("Plant", "PSMC", "SMC"))


def slots(variables):
    """{name: (first slot, elements)}, time at slot 0."""
    out, vr = {}, 1
    for name, size in variables:
        out[name] = (vr, size)
        vr += size
    return out


def config_h(name, variables):
    """The build's own config.h of the component (Plant, PSMC or SMC) sized to N."""
    base = {"ArmPlant": "Plant", "ArmPSMC": "PSMC", "ArmSMC": "SMC"}[name]
    return render(sized(load(base), N, name=name), 2)["sources/config.h"]


def build(name, model_c, plant_c, variables, folder):
    """Compile model_c + plant_c + linalg + driver into folder/name.so; the library path."""
    inc = folder / f"{name}-include"
    inc.mkdir(exist_ok=True)
    (inc / "config.h").write_text(config_h(name, variables))
    out = folder / f"{name}.so"
    cmd = [sys.executable, "-m", "ziglang", "cc", "-std=c99", "-O2", "-shared", "-fPIC", "-g0",
           "-fvisibility=hidden", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror",
           f"-I{inc}", f"-I{FMUS / 'fmi'}", f"-I{FMUS / 'plant_models'}", f"-I{FMUS / 'linalg'}", f"-I{HERE}",
           str(model_c), str(plant_c), str(FMUS / "linalg" / "linalg.c"), str(HERE / "driver.c"), "-o", str(out), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return out


class Model:
    """One bare instance of a compiled model: set/get by name (arrays as numpy views)."""

    def __init__(self, library, variables):
        self.lib = ctypes.CDLL(str(library))
        self.lib.drv_new.restype = ctypes.c_void_p
        self.lib.drv_values.restype = ctypes.POINTER(ctypes.c_double)
        self.lib.drv_values.argtypes = [ctypes.c_void_p]
        for f in ("drv_initialize", "drv_update"):
            getattr(self.lib, f).argtypes = [ctypes.c_void_p]
        self.lib.drv_step.argtypes = [ctypes.c_void_p, ctypes.c_double]
        self.lib.drv_set_time.argtypes = [ctypes.c_void_p, ctypes.c_double]
        self.lib.drv_free.argtypes = [ctypes.c_void_p]
        self.lib.drv_error.restype = ctypes.c_char_p
        self.inst = self.lib.drv_new()
        self.v = np.ctypeslib.as_array(self.lib.drv_values(self.inst), shape=(self.lib.drv_n_variables(),))
        self.slots = slots(variables)

    def __getitem__(self, name):
        vr, size = self.slots[name]
        return self.v[vr:vr + size]

    def __setitem__(self, name, value):
        vr, size = self.slots[name]
        self.v[vr:vr + size] = value

    def _check(self, rc, what):
        if rc:
            raise RuntimeError(f"{what}: {self.lib.drv_error().decode()}")

    def initialize(self):
        self._check(self.lib.drv_initialize(self.inst), "initialize")

    def update(self, t):
        self.lib.drv_set_time(self.inst, t)
        self._check(self.lib.drv_update(self.inst), "update")

    def step(self, t, h):
        self.lib.drv_set_time(self.inst, t)
        self._check(self.lib.drv_step(self.inst, h), "step")
        self.lib.drv_set_time(self.inst, t + h)

    def close(self):
        self.lib.drv_free(self.inst)


def arm_models(folder):
    """(plant, controller): the arm's Plant and PSMC for N_DOF = 2."""
    plant = build("ArmPlant", FMUS / "Plant" / "model.c", HERE / "arm_plant.c", PLANT, folder)
    psmc = build("ArmPSMC", FMUS / "PSMC" / "model.c", HERE / "arm_model.c", PSMC, folder)
    return Model(plant, PLANT), Model(psmc, PSMC)


def arm_smc(folder):
    """The arm's SMC for N_DOF = 2."""
    return Model(build("ArmSMC", FMUS / "SMC" / "model.c", HERE / "arm_model.c", SMC, folder), SMC)


def simulate(plant, ctrl, stop, h, reference, gains):
    """The Gauss-Seidel loop of oracle_ndof.simulate on the compiled models: rows of time, q, qd,
    p, pd, u, s, f_smc, e1, dfhat1_dx2 at t_0..t_N."""
    plant["n_sub"] = 1
    for name, value in gains.items():
        ctrl[name] = value
    plant.initialize()
    ctrl.initialize()
    steps = int(round(stop / h))
    rows = {k: [] for k in ("time", "q", "qd", "p", "pd", "u", "s", "f_smc", "e1", "dfhat1_dx2")}
    for i in range(steps + 1):
        t = i * h
        plant.update(t)
        ctrl["q"], ctrl["qd"] = plant["q_meas"], plant["qd_meas"]
        ctrl["q_d"], ctrl["qd_d"], ctrl["qdd_d"], ctrl["qddd_d"] = reference(t)
        ctrl.update(t)
        for k in rows:
            rows[k].append(t if k == "time" else np.copy((plant if k in ("q", "qd") else ctrl)[k]))
        if i == steps:
            break
        plant["u"] = ctrl["u"]
        plant.step(t, h)
        ctrl.step(t, h)
    return {k: np.array(v) for k, v in rows.items()}
