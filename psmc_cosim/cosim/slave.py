"""One FMU instance as the master drives it: fmpy's FMU2Slave / FMU3Slave (or FMU2Model /
FMU3Model for a Model Exchange plant) with its log messages collected and every failing call
raised as FMUError carrying the FMU's own message.

Each FMU file is extracted once per process; the log messages are collected by `building.fmu_log`. The master (master.py) calls the
FMI functions of the stepping loop through ``Slave.raw``, without ctypes conversion.
"""
from __future__ import annotations

import atexit
import ctypes
import os
import shutil
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.fmi3 import FMU3Model, FMU3Slave

from ..building import fmu_log
from ..errors import PsmcError
from . import wiring

if TYPE_CHECKING:
    from collections.abc import Callable, Mapping

    from ..building.declared import Component


class FMUError(PsmcError):
    """An FMU returned fmi2Error / fmi3Error (its log message is in the text)."""


class Slave:
    """An instantiated fmpy FMU2Slave / FMU3Slave whose log messages are collected in
    ``messages``; calls that fail raise FMUError with the FMU's own message.

    Args:
        fmu_path: The FMU file (FMI 2 or 3, read from its model description).
        instance_name: The instance's name (in its log messages and errors).
        start: The start time (FMI 2's setupExperiment).
        kind: ``"cs"`` (Co-Simulation) or ``"me"`` (Model Exchange).

    Raises:
        FMUError: instantiating failed.
    """

    def __init__(self, fmu_path: str | os.PathLike, instance_name: str, start: float = 0.0, kind: str = "cs"):
        md = read_model_description(fmu_path)
        self.version = int(md.fmiVersion[0])
        self.name = instance_name
        self.messages = []
        self._unzipdir = _extracted(fmu_path)
        cls = {"cs": (FMU2Slave, FMU3Slave), "me": (FMU2Model, FMU3Model)}[kind][self.version - 2]
        self.fmu = cls(guid=md.guid, unzipDirectory=self._unzipdir, instanceName=instance_name,
                       modelIdentifier=(md.coSimulation if kind == "cs" else md.modelExchange).modelIdentifier)
        if self.version == 2:
            self._callbacks, self._key = fmu_log.fmi2_callbacks(self.messages)
            self.call("instantiate", callbacks=self._callbacks)
            self.call("setupExperiment", startTime=start)
        else:
            self.call("instantiate", logMessage=fmu_log.fmi3_logger(self.messages))

    def call(self, method: str, *args: Any, **kwargs: Any) -> Any:
        """Call fmpy's method ``method``; an error status becomes FMUError.

        Args:
            method: The name of the fmpy FMU2Slave / FMU3Slave method (e.g. ``"doStep"``).
            *args: Its positional arguments.
            **kwargs: Its keyword arguments.

        Returns:
            What the method returns.

        Raises:
            FMUError: the call failed; the text holds the FMU's last log message.
        """
        try:
            return getattr(self.fmu, method)(*args, **kwargs)
        except Exception as exc:  # fmpy raises FMICallException or a plain Exception
            detail = self.messages[-1] if self.messages else str(exc)
            raise FMUError(f"{self.name}: {detail}") from None

    def set_parameters(self, component: Component, params: Mapping[str, float]) -> None:
        """Set ``params``: reals in one call, integers in another; in FMI 3 an array whole (its
        other elements at their start values).

        Args:
            component: The instance's component (its variables' value references).
            params: {element name: value}.
        """
        sets = ([(component.variable(n).vr, [v], component.variable(n).type) for n, v in params.items()]
                if self.version == 2 else wiring.array_values(component, params))
        methods = {"Real": ("setReal", "setFloat64", float), "Integer": ("setInteger", "setInt32", int)}
        for kind, (fmi2, fmi3, cast) in methods.items():
            chosen = [(vr, values) for vr, values, t in sets if t == kind]
            if chosen:
                self.call(fmi2 if self.version == 2 else fmi3, [vr for vr, _ in chosen],
                          [cast(x) for _, values in chosen for x in values])

    def initialize(self, start: float = 0.0) -> None:
        """Enter initialization mode.

        Args:
            start: The start time (FMI 3's call takes it; FMI 2's had it in setupExperiment).
        """
        if self.version == 2:
            self.call("enterInitializationMode")
        else:
            self.call("enterInitializationMode", startTime=start)

    def raw(self, name: str) -> Callable:
        """The FMI function ``name`` without ctypes argument conversion (the fast path:
        every argument is passed as a prepared ctypes object).

        Args:
            name: The C function's name (e.g. ``"fmi2DoStep"``).

        Returns:
            The ctypes function of the FMU's library.
        """
        return getattr(_raw_library(self.fmu.dll._name), name)

    def free(self) -> None:
        """Free the FMU instance (errors ignored) and forget its FMI 2 log messages."""
        try:
            self.fmu.freeInstance()
        except Exception:
            pass
        fmu_log.forget(getattr(self, "_key", None))


_EXTRACTED = {}


def _extracted(fmu_path):
    """Extract each FMU file once per process (keyed by path, size and mtime)."""
    st = Path(fmu_path).stat()
    key = (str(Path(fmu_path).resolve()), st.st_size, st.st_mtime_ns)
    if key not in _EXTRACTED:
        _EXTRACTED[key] = (extract(fmu_path), os.getpid())
    return _EXTRACTED[key][0]


@atexit.register
def _remove_extracted():
    for path, pid in _EXTRACTED.values():
        if pid == os.getpid():  # a forked worker leaves its parent's folders alone
            shutil.rmtree(path, ignore_errors=True)


@cache
def _raw_library(path):
    return ctypes.CDLL(path)
