"""A component's C sources built for N_DOF = n with a local config.h, driven through FMI 2 by
ctypes (fmpy's FMU2Slave on the bare library): the n-DOF Monitor's tests until the arrays branch
sizes components itself.

The config.h is the build's own, of the component sized to n (components.sized): a variable with
``dims = ["n"]`` has n consecutive slots (``q[1]`` .. ``q[n]``), ``dims = ["n", "n"]`` n * n
(row-major), and ``VR_<name>`` is its first slot.
"""
from __future__ import annotations

import shutil
import subprocess
import tomllib
from dataclasses import replace
from pathlib import Path

from fmpy import calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)

from psmc_cosim.building import build, toolchain
from psmc_cosim.building.components import load, sized


def dims(name):
    """{variable name: its dims in component.toml} (() for a scalar)."""
    data = tomllib.loads((build.FMUS_DIR / name / "component.toml").read_text(encoding="utf-8"))
    return {d["name"]: tuple(d.get("dims", ())) for d in data["variables"]}


def slots(name, n):
    """[(variable, slot name)] in value-reference order, and {variable name: [its slots]}: the
    component sized to n (components.sized)."""
    c = sized(load(name), n)
    rows = [(v, v.name) for v in c.variables]
    vrs = {}
    for v in c.variables:
        vrs.setdefault(v.base or v.name, []).append(v.vr)
    return rows, vrs


def config_h(name, n, token):
    """The build's config.h of component ``name`` sized to n, with instantiation token ``token``."""
    c = replace(sized(load(name), n), token=token)
    return build.render(c, 2)["sources/config.h"]


def compile_library(name, folder, config):
    """The FMI 2 shared library of ``name`` (this machine's platform, the build's flags) from its
    sources and the given config.h text, in ``folder``."""
    c = load(name)
    src = Path(folder) / "sources"
    src.mkdir(parents=True)
    for path in [*build.FMI_LAYER.glob("*.[ch]"), *c.sources, *c.directory.glob("*.h")]:
        shutil.copyfile(path, src / path.name)
    (src / "config.h").write_text(config, encoding="utf-8")
    platform = toolchain.native_platform()
    command, _ = toolchain.compiler_command(platform)
    out = Path(folder) / f"{name}{toolchain.PLATFORMS[platform].suffix}"
    c_files = [*build.FMI_LAYER_FILES, "fmi2Functions.c", *(p.name for p in c.sources)]
    cmd = [*command, *build.CFLAGS, *toolchain.PLATFORMS[platform].link_flags(name, "zig"), f"-I{toolchain.FMI_HEADERS}",
           f"-I{src}", *(str(src / f) for f in c_files), "-o", str(out), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=toolchain.zig_env())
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
