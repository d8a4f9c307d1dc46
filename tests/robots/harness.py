"""Compile a chain's generated C (codegen_c) against the FMUs' own headers (fmus/plant_models/,
fmus/fmi/instance.h) for N_DOF = n and call it through ctypes, with the ctypes structures read
from those headers' typedefs."""
from __future__ import annotations

import ctypes
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from psmc_cosim.robots import codegen_c

FMUS = Path(__file__).resolve().parents[2] / "fmus"
HEADERS = (FMUS / "plant_models" / "plant_dynamics.h", FMUS / "plant_models" / "plant_model.h", FMUS / "fmi" / "instance.h")
FLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-fPIC"]
CTYPES = {"double": ctypes.c_double, "int": ctypes.c_int}


def write_sources(folder, plant, model=None):
    """config.h, the FMUs' headers and the two generated files in ``folder``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "config.h").write_text(f"#define N_DOF {plant.n}\n#define N_VARIABLES 1\n")
    for header in HEADERS:
        shutil.copyfile(header, folder / header.name)
    (folder / "plant.c").write_text(codegen_c.plant_dynamics_c(plant))
    (folder / "model.c").write_text(codegen_c.plant_model_c(model or plant))
    return [folder / "plant.c", folder / "model.c"]


def compile_shared(folder, plant, model=None):
    sources = write_sources(folder, plant, model)
    out = Path(folder) / "robot.so"
    subprocess.run([sys.executable, "-m", "ziglang", "cc", "-shared", *FLAGS, f"-I{folder}", *map(str, sources),
                    "-o", str(out), "-lm"], check=True, capture_output=True, text=True)
    return Robot(ctypes.CDLL(str(out)), plant.n)


def struct(header, name, n):
    """The ctypes Structure of ``typedef struct { ... } name;`` in ``header`` with N_DOF = n: each
    declaration ``type a[dim]..., b;``, a dim a product of integers and N_DOF. Its ``matrices``
    are the fields whose last dimension is N_DOF * N_DOF (row-major n x n)."""
    text = re.sub(r"/\*.*?\*/", "", Path(header).read_text(), flags=re.S)
    body = re.search(r"typedef struct\s*\{([^}]*)\}\s*" + name + r"\s*;", text).group(1)
    fields, matrices = [], set()
    for declaration in filter(None, (d.strip() for d in body.split(";"))):
        kind, rest = declaration.split(None, 1)
        for declarator in rest.split(","):
            field, brackets = re.fullmatch(r"\s*(\w+)((?:\[[^\]]*\])*)\s*", declarator).groups()
            dims = [[f.strip() for f in d.split("*")] for d in re.findall(r"\[([^\]]*)\]", brackets)]
            ctype = CTYPES[kind]
            for factors in reversed(dims):
                ctype = ctype * math.prod(n if f == "N_DOF" else int(f) for f in factors)
            fields.append((field, ctype))
            if dims and dims[-1] == ["N_DOF", "N_DOF"]:
                matrices.add(field)
    return type(name, (ctypes.Structure,), {"_fields_": fields, "matrices": frozenset(matrices)})


class Robot:
    """The compiled plant and model of one chain."""

    def __init__(self, lib, n):
        self.lib, self.n = lib, n
        self.PlantDynamics = struct(HEADERS[0], "PlantDynamics", n)
        self.PlantModel = struct(HEADERS[1], "PlantModel", n)
        vec = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
        lib.plant_dynamics.argtypes = [ctypes.c_void_p, ctypes.c_double, vec, vec, ctypes.POINTER(self.PlantDynamics)]
        lib.plant_model_eval.argtypes = [ctypes.c_void_p, vec, vec, ctypes.POINTER(self.PlantModel)]
        lib.plant_actuator.argtypes = [vec, vec]
        lib.plant_model_actuator.argtypes = [vec, vec]

    @staticmethod
    def _fields(out, n):
        """{field: array, or the int} of a filled structure, its matrices shaped (..., n, n)."""
        values = {}
        for field, _ in out._fields_:
            value = getattr(out, field)
            if not isinstance(value, int):
                value = np.array(value)
                value = value.reshape(value.shape[:-1] + (n, n)) if field in out.matrices else value
            values[field] = value
        return values

    def dynamics(self, q, qd):
        out = self.PlantDynamics()
        self.lib.plant_dynamics(None, 0.0, np.ascontiguousarray(q, float), np.ascontiguousarray(qd, float), ctypes.byref(out))
        return self._fields(out, self.n)

    def model(self, q, qd):
        out = self.PlantModel()
        self.lib.plant_model_eval(None, np.ascontiguousarray(q, float), np.ascontiguousarray(qd, float), ctypes.byref(out))
        return self._fields(out, self.n)

    def actuator(self, u, model=False):
        out = np.zeros(self.n)
        (self.lib.plant_model_actuator if model else self.lib.plant_actuator)(np.ascontiguousarray(u, float), out)
        return out
