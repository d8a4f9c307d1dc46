"""Compile a chain's generated C (codegen_c) with stub headers for N_DOF = n and call it
through ctypes: the stub headers are the contract's section 3 structs, nothing else."""
from __future__ import annotations

import ctypes
import subprocess
import sys
from pathlib import Path

import numpy as np

from psmc_cosim.robots import codegen_c

INSTANCE_H = """#ifndef INSTANCE_H
#define INSTANCE_H
#include "config.h"
typedef struct Instance { int unused; } Instance;
#endif
"""
DYNAMICS_H = """#include "instance.h"
typedef struct {
    double A[N_DOF * N_DOF];
    double f[N_DOF];
    double B[N_DOF * N_DOF];
    double d[N_DOF];
    int A_identity;
} PlantDynamics;
void plant_dynamics(const Instance *inst, double t, const double *q, const double *qd, PlantDynamics *out);
void plant_outputs(Instance *inst, double t, const double *q, const double *qd);
void plant_actuator(const double *u, double *applied);
int plant_validate(Instance *inst);
"""
MODEL_H = """#include "instance.h"
typedef struct {
    double A[N_DOF * N_DOF], dA_dx1[N_DOF][N_DOF * N_DOF];
    double f[N_DOF], df_dx1[N_DOF * N_DOF], df_dx2[N_DOF * N_DOF];
    double b[N_DOF * N_DOF], db_dx1[N_DOF][N_DOF * N_DOF], db_dx2[N_DOF][N_DOF * N_DOF];
    int A_identity;
} PlantModel;
void plant_model_eval(const Instance *inst, const double *x1, const double *x2, PlantModel *out);
void plant_model_actuator(const double *u, double *applied);
"""
FLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-fPIC"]


def write_sources(folder, plant, model=None, method="straight"):
    """config.h, the stub headers and the two generated files in ``folder``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "config.h").write_text(f"#define N_DOF {plant.n}\n")
    (folder / "instance.h").write_text(INSTANCE_H)
    (folder / "plant_dynamics.h").write_text(DYNAMICS_H)
    (folder / "plant_model.h").write_text(MODEL_H)
    (folder / "plant.c").write_text(codegen_c.plant_dynamics_c(plant, method=method))
    (folder / "model.c").write_text(codegen_c.plant_model_c(model or plant, method=method))
    return [folder / "plant.c", folder / "model.c"]


def compile_shared(folder, plant, model=None, method="straight"):
    sources = write_sources(folder, plant, model, method)
    out = Path(folder) / "robot.so"
    subprocess.run([sys.executable, "-m", "ziglang", "cc", "-shared", *FLAGS, f"-I{folder}", *map(str, sources),
                    "-o", str(out), "-lm"], check=True, capture_output=True, text=True)
    return Robot(ctypes.CDLL(str(out)), plant.n)


def structs(n):
    arr = ctypes.c_double * (n * n)

    class PlantDynamics(ctypes.Structure):
        _fields_ = [("A", arr), ("f", ctypes.c_double * n), ("B", arr), ("d", ctypes.c_double * n),
                    ("A_identity", ctypes.c_int)]

    class PlantModel(ctypes.Structure):
        _fields_ = [("A", arr), ("dA_dx1", arr * n), ("f", ctypes.c_double * n), ("df_dx1", arr), ("df_dx2", arr),
                    ("b", arr), ("db_dx1", arr * n), ("db_dx2", arr * n), ("A_identity", ctypes.c_int)]

    return PlantDynamics, PlantModel


class Robot:
    """The compiled plant and model of one chain."""

    def __init__(self, lib, n):
        self.lib, self.n = lib, n
        self.PlantDynamics, self.PlantModel = structs(n)
        vec = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
        lib.plant_dynamics.argtypes = [ctypes.c_void_p, ctypes.c_double, vec, vec, ctypes.POINTER(self.PlantDynamics)]
        lib.plant_model_eval.argtypes = [ctypes.c_void_p, vec, vec, ctypes.POINTER(self.PlantModel)]
        lib.plant_actuator.argtypes = [vec, vec]
        lib.plant_model_actuator.argtypes = [vec, vec]

    def dynamics(self, q, qd):
        out = self.PlantDynamics()
        self.lib.plant_dynamics(None, 0.0, np.ascontiguousarray(q, float), np.ascontiguousarray(qd, float), ctypes.byref(out))
        n = self.n
        return dict(A=np.array(out.A).reshape(n, n), f=np.array(out.f), B=np.array(out.B).reshape(n, n),
                    d=np.array(out.d), A_identity=out.A_identity)

    def model(self, q, qd):
        out = self.PlantModel()
        self.lib.plant_model_eval(None, np.ascontiguousarray(q, float), np.ascontiguousarray(qd, float), ctypes.byref(out))
        n = self.n
        return dict(A=np.array(out.A).reshape(n, n), dA_dx1=np.array(out.dA_dx1).reshape(n, n, n),
                    f=np.array(out.f), df_dx1=np.array(out.df_dx1).reshape(n, n), df_dx2=np.array(out.df_dx2).reshape(n, n),
                    b=np.array(out.b).reshape(n, n), db_dx1=np.array(out.db_dx1).reshape(n, n, n),
                    db_dx2=np.array(out.db_dx2).reshape(n, n, n), A_identity=out.A_identity)

    def actuator(self, u, model=False):
        out = np.zeros(self.n)
        (self.lib.plant_model_actuator if model else self.lib.plant_actuator)(np.ascontiguousarray(u, float), out)
        return out
