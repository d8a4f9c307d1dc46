"""A component's C sources built for N_DOF = n with a local config.h, driven through FMI 2 by
ctypes (fmpy's FMU2Slave on the bare library): the n-DOF Monitor's tests until the arrays branch
sizes components itself.

The local config.h is today's template, per slot: a variable with ``dims = ["n"]`` in
component.toml has n consecutive slots (``q[1]`` .. ``q[n]``), ``dims = ["n", "n"]`` n * n
(row-major), and ``VR_<name>`` is its first slot; with n = 1 it is the build's own config.h
(tests/test_monitor_ndof.py checks that).
"""
from __future__ import annotations

import math
import shutil
import subprocess
import tomllib
from pathlib import Path

from fmpy import calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)

from psmc_cosim.building import build
from psmc_cosim.building.components import load


def dims(name):
    """{variable name: its dims in component.toml} (() for a scalar)."""
    data = tomllib.loads((build.FMUS_DIR / name / "component.toml").read_text(encoding="utf-8"))
    return {d["name"]: tuple(d.get("dims", ())) for d in data["variables"]}


def slots(name, n):
    """[(variable, slot name)] in value-reference order, and {variable name: [its slots]}."""
    shape = dims(name)
    rows, vrs = [], {}
    for v in load(name).variables:
        d = shape.get(v.name, ())
        if n == 1 or not d:
            names = [v.name]
        elif len(d) == 1:
            names = [f"{v.name}[{i}]" for i in range(1, n + 1)]
        else:
            names = [f"{v.name}[{i},{j}]" for i in range(1, n + 1) for j in range(1, n + 1)]
        vrs[v.name] = list(range(len(rows), len(rows) + len(names)))
        rows += [(v, s) for s in names]
    return rows, vrs


def _c(x):
    if x is None:
        return "0.0"
    return ("INFINITY" if x > 0 else "-INFINITY") if math.isinf(x) else repr(float(x))


def config_h(name, n, token):
    """The config.h of component ``name`` sized to n (see the module's docstring)."""
    c = load(name)
    rows, vrs = slots(name, n)
    enum = ",\n".join(f"    VR_{v.name} = {vrs[v.name][0]}" for v in c.variables)
    table = ", \\\n".join(
        f'    {{"{s}", VT_{v.type.upper()}, VC_{v.causality.upper()}, VV_{v.variability.upper()}, {_c(v.start)}, '
        f"{_c(v.min)}, {_c(v.max)}, {int(v.min_exclusive)}, {int(v.max_exclusive)}}}" for v, s in rows)
    return (f'#ifndef PSMC_CONFIG_H\n#define PSMC_CONFIG_H\n\n#define MODEL_NAME "{name}"\n'
            f'#define INSTANTIATION_TOKEN "{token}"\n#define N_DOF {n}\n#define N_VARIABLES {len(rows)}\n'
            f"#define MODEL_MEMORY {c.memory_base + n * c.memory_per_dof}\n\nenum {{\n{enum}\n}};\n\n"
            f"/* name, type, causality, variability, start, min, max, min excluded, max excluded */\n"
            f"#define VARIABLE_TABLE {{ \\\n{table} \\\n}}\n\n#endif\n")


def compile_library(name, folder, config):
    """The FMI 2 shared library of ``name`` (this machine's platform, the build's flags) from its
    sources and the given config.h text, in ``folder``."""
    c = load(name)
    src = Path(folder) / "sources"
    src.mkdir(parents=True)
    for path in [*build.FMI_LAYER.glob("*.[ch]"), *c.sources, *c.directory.glob("*.h")]:
        shutil.copyfile(path, src / path.name)
    (src / "config.h").write_text(config, encoding="utf-8")
    platform = build.native_platform()
    command, _ = build.compiler_command(platform)
    out = Path(folder) / f"{name}{build.PLATFORMS[platform].suffix}"
    c_files = ["instance.c", "fmi2Functions.c", *(p.name for p in c.sources)]
    cmd = [*command, *build.CFLAGS, *build.PLATFORMS[platform].link_flags(name, "zig"), f"-I{build.FMI_HEADERS}",
           f"-I{src}", *(str(src / f) for f in c_files), "-o", str(out), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=build.zig_env())
    assert proc.returncode == 0, proc.stderr
    return out


MESSAGES = []  # every instance's log messages, in order (a test clears it)


def _log(env, instance_name, status, category, message):
    MESSAGES.append(message.decode(errors="replace"))


_LOGGER = fmi2CallbackLoggerTYPE(_log)


class Instance:
    """An FMI 2 co-simulation instance of a library from compile_library; variables by name, each
    an array of its slots."""

    def __init__(self, library, name, token, vrs, instance="x"):
        self.vrs = vrs
        self.fmu = FMU2Slave(guid=token, modelIdentifier=name, unzipDirectory=str(Path(library).parent),
                             libraryPath=str(library), instanceName=instance)
        cb = fmi2CallbackFunctions()
        cb.logger = _LOGGER
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks = cb
        self.fmu.instantiate(callbacks=cb)
        self.fmu.setupExperiment(startTime=0.0)

    def set(self, values):
        """Set {name: value or list of its slots' values}."""
        vrs, xs = [], []
        for name, x in values.items():
            x = [x] if isinstance(x, int | float) else list(x)
            assert len(x) == len(self.vrs[name]), name
            vrs += self.vrs[name]
            xs += [float(e) for e in x]
        self.fmu.setReal(vrs, xs)

    def get(self, names):
        """{name: list of its slots' values}."""
        vrs = [vr for name in names for vr in self.vrs[name]]
        values, out, k = self.fmu.getReal(vrs), {}, 0
        for name in names:
            out[name] = values[k:k + len(self.vrs[name])]
            k += len(self.vrs[name])
        return out

    def initialize(self):
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def free(self):
        self.fmu.freeInstance()
