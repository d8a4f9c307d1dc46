"""The same System as one fmpy container FMU (``fmpy.container_fmu``): every component
runs inside the container's native loop, the fast path for long runs.

The container steps every component, then applies the connections in their listed
order, each as a get from the source and a set on the destination. Listing the
connections into the controller before the one out of it makes the controller's u
at t_(k+1) see the plant output at t_(k+1): the Gauss–Seidel master's semantics.
The reverse order reads u before its inputs change: the Jacobi master's one-step delay.
Container variables are named ``instance.variable``: every output, and the System's
parameter values as parameters.

The components inside are their FMI 2 builds whatever the container's own version: fmpy's
FMI 3 container formats a log message for every get and set it makes on an FMI 3 component
even with logging off, about 0.2 us each, 14 per step of the closed loop (eight times the
cost of the loop itself); on FMI 2 components it does not (benchmarks/container_fmi3/FINDINGS.md).
The numbers are the same: both builds compile the same model code.
"""
from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import attrs
import fmpy
import numpy as np
from filelock import FileLock
from fmpy import read_model_description, simulate_fmu
from fmpy.container_fmu.cli import create_container_fmu
from fmpy.container_fmu.config import Component, Configuration, Connection
from fmpy.model_description import CoSimulation, DefaultExperiment, ModelDescription, ModelVariable

from .. import __version__
from ..building.build import DEFAULT_BUILD_DIR, ensure_fmu
from ..errors import ParameterError, check_number
from .master import MASTERS
from .slave import FMUError

if TYPE_CHECKING:
    from collections.abc import Iterable

    import pandas as pd

    from .system import System


COMPONENT_FMI_VERSION = 2  # of the FMUs inside a container of either version (module docstring)


def _connection_order(system, master):
    """Connections in the order that gives the master's semantics (module docstring):
    those leaving a direct-feedthrough output (one that depends on inputs) go last for
    Gauss–Seidel, first for Jacobi."""
    feedthrough_out = [c for c in system.connections if system.variable(c[0]).depends]
    into = [c for c in system.connections if c not in feedthrough_out]
    return into + feedthrough_out if master == "gauss-seidel" else feedthrough_out + into


def build_container(system: System, step: float, out: str | os.PathLike, fmi_version: int = 3, master: str = "gauss-seidel",
                    fmu_dir: str | os.PathLike | None = None, platforms: Iterable[str] | None = None) -> Path:
    """Write the System as a container FMU (fmpy's container_fmu).

    Args:
        system: The loop, its parameters the container's (fixed) parameters.
        step: The container's internal communication step (s).
        out: The ``.fmu`` file to write.
        fmi_version: 2 or 3, the container's version (its components are FMI 2).
        master: The internal master's semantics, ``gauss-seidel`` or ``jacobi``.
        fmu_dir: The components' folder (None: the default build folder).
        platforms: The components' binary platforms (None: this machine's).

    Returns:
        The container's path.

    Raises:
        ParameterError: An unknown master.
    """
    if master not in MASTERS:
        raise ParameterError(f"master must be one of {', '.join(MASTERS)}, got {master!r}")
    real = "Real" if fmi_version == 2 else "Float64"
    components, variables_of = {}, {}
    for inst, comp_name in system.instances.items():
        path = ensure_fmu(comp_name, COMPONENT_FMI_VERSION, fmu_dir, platforms)
        md = read_model_description(path)
        variables_of[inst] = {v.name: v for v in md.modelVariables}
        components[inst] = Component(name=inst, filename=Path(path), modelDescription=md)
    container_vars = [ModelVariable(type=real, variability="continuous", causality="independent", name="time")]
    mappings = {}
    for inst in system.instances:
        comp = system.component(inst)
        for name, value in system.parameters.get(inst, {}).items():
            is_real = comp.variable(name).type == "Real"
            cv = ModelVariable(type=real if is_real else ("Integer" if fmi_version == 2 else "Int32"),
                               variability="fixed", causality="parameter", initial="exact", name=f"{inst}.{name}",
                               start=repr(float(value)) if is_real else str(int(value)))
            container_vars.append(cv)
            mappings[cv] = [(components[inst], variables_of[inst][name])]
        for var in comp.of("output"):
            cv = ModelVariable(type=real, variability="continuous", causality="output", initial="calculated", name=f"{inst}.{var.name}")
            container_vars.append(cv)
            mappings[cv] = [(components[inst], variables_of[inst][var.name])]
    def connector(inst, name):  # the container's configuration names FMI 3 types even for FMI 2 components
        v = variables_of[inst][name]
        return attrs.evolve(v, type="Float64") if v.type == "Real" else v
    connections = []
    for src, dst in _connection_order(system, master):
        (s_inst, _, s_var), (d_inst, _, d_var) = src.partition("."), dst.partition(".")
        connections.append(Connection(components[s_inst], [connector(s_inst, s_var)], components[d_inst], [connector(d_inst, d_var)]))
    md = ModelDescription(fmiVersion=f"{fmi_version}.0", modelName="PSMCLoop", instantiationToken="",
                          description="psmc-cosim closed loop as a container FMU", defaultExperiment=DefaultExperiment(stepSize=str(step)),
                          coSimulation=CoSimulation(fixedInternalStepSize=step), modelVariables=container_vars)
    config = Configuration(parallelDoStep=False, modelDescription=md, components=list(components.values()),
                           connections=connections, variableMappings=mappings)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as work:
        create_container_fmu(config, Path(work), out)
    return out


def cached_container(system: System, step: float, fmi_version: int = 3, master: str = "gauss-seidel",
                     fmu_dir: str | os.PathLike | None = None) -> Path:
    """``build_container`` once per content: the container FMU in ``containers/`` beside the
    FMUs, named by the SHA-256 of everything it is made of (the component FMUs' bytes, the
    System, the step, the fmpy and psmc-cosim versions).

    Many processes may ask at once: one builds it (under ``NAME.lock``) while the others
    wait, and it is written under a name unique to the process and renamed into place whole.

    Args:
        system: The loop.
        step: The container's internal step (s).
        fmi_version: The container's FMI version, 2 or 3 (its components are FMI 2 builds).
        master: ``"gauss-seidel"`` or ``"jacobi"``: the order of the connections.
        fmu_dir: The build folder (None: the default, ``build/``).

    Returns:
        The container FMU's path.
    """
    folder = Path(fmu_dir or DEFAULT_BUILD_DIR) / "containers"
    h = hashlib.sha256(json.dumps([system.instances, system.connections, system.parameters, repr(float(step)),
                                   fmi_version, master, fmpy.__version__, __version__], sort_keys=True).encode())
    for name in sorted(set(system.instances.values())):
        h.update(Path(ensure_fmu(name, COMPONENT_FMI_VERSION, fmu_dir)).read_bytes())
    path = folder / f"{h.hexdigest()[:32]}.fmu"
    if path.exists():
        return path
    folder.mkdir(parents=True, exist_ok=True)
    with FileLock(path.with_suffix(".lock")):
        if not path.exists():
            fd, partial = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".partial.fmu", dir=folder)
            os.close(fd)
            try:
                build_container(system, step, partial, fmi_version, master, fmu_dir)
                os.chmod(partial, 0o644)
                os.replace(partial, path)  # whole, or not there
            finally:
                Path(partial).unlink(missing_ok=True)
    return path


def simulate_container(system: System, stop: float, step: float, output_interval: float | None = None,
                       fmi_version: int = 3, master: str = "gauss-seidel",
                       fmu_dir: str | os.PathLike | None = None) -> pd.DataFrame:
    """Run the System as a container FMU through ``fmpy.simulate_fmu``; the same
    DataFrame layout as ``master.simulate`` (one row per ``output_interval``, a whole
    number of steps). There is no divergence check inside the container: an FMU that
    fails (the plant's state becoming non-finite) ends the run with FMUError.

    Args:
        system: The loop.
        stop: The horizon (s), > 0.
        step: The container's internal step (s), > 0.
        output_interval: One row per this interval (s), a whole number of steps (None: every step).
        fmi_version: The container's FMI version, 2 or 3.
        master: ``"gauss-seidel"`` or ``"jacobi"``.
        fmu_dir: The build folder (None: the default).

    Returns:
        One row per output interval, indexed by time, a column per ``instance.variable``.

    Raises:
        ParameterError: a number out of range, or an interval that is no whole number of steps.
        FMUError: an FMU failed during the run.
    """
    step = check_number("step", step, minimum=0.0)
    stop = check_number("stop", stop, minimum=0.0)
    interval = step if output_interval is None else check_number("output_interval", output_interval, minimum=0.0)
    ratio = interval / step
    if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
        raise ParameterError(f"output_interval must be a whole number (>= 1) of steps {step}, got {interval}")
    with tempfile.TemporaryDirectory() as work:
        path = build_container(system, step, Path(work) / "loop.fmu", fmi_version, master, fmu_dir)
        try:
            res = simulate_fmu(str(path), stop_time=stop, step_size=interval, output_interval=interval,
                               fmi_call_logger=None)
        except Exception as exc:  # fmpy raises FMICallException or a plain Exception
            raise FMUError(f"the container run failed: {exc}") from None
    import pandas as pd     # here, not at the top: pandas (~0.5 s) stays out of psmc check
    names = [n for n in res.dtype.names if n != "time"]
    return pd.DataFrame(np.column_stack([res[n] for n in names]) if names else np.empty((len(res), 0)),
                        index=pd.Index(res["time"], name="time"), columns=names)
