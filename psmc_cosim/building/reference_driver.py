"""The C driver of the reference runs (reference_driver.c beside this file): built on demand with
zig (the ziglang wheel) for this machine into the build cache (``drivers/``, named by the SHA-256
of its source, zig's version and the flags), loaded with ctypes, and called by reference_runs for
the step loops of `record_loop` and `replay`. The FMU instances stay fmpy's: this module hands the
driver the addresses of their FMI functions, so that a step costs the FMU's own work and no Python.

A run that ends early gives a `Failure`: the instance, the FMI call and its status (or an output
that is not finite) and the step, which `Failure.text` words for an error message.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import tempfile
import threading
from pathlib import Path

import numpy as np
from filelock import FileLock

from ..errors import BuildError
from .toolchain import PLATFORMS, compile_program, native_platform, zig_version

SOURCE = Path(__file__).with_name("reference_driver.c")
# -ffp-contract=off: no fused multiply-add, so that t_k and the interpolated inputs are the doubles
# numpy computes; -fvisibility=hidden: only the two entry points are exported.
FLAGS = ("-shared", "-ffp-contract=off", "-fvisibility=hidden")
CALLS = {1: "get", 2: "set", 3: "step"}
FUNCTIONS = {2: {"get": "fmi2GetReal", "set": "fmi2SetReal", "step": "fmi2DoStep"},
             3: {"get": "fmi3GetFloat64", "set": "fmi3SetFloat64", "step": "fmi3DoStep"}}
NOT_FINITE = 4
_LOCK = threading.Lock()
_LOADED = {}


class Fmu(ctypes.Structure):
    """One FMU instance as the driver sees it (the struct Fmu of reference_driver.c)."""
    _fields_ = [("version", ctypes.c_int32), ("instance", ctypes.c_void_p), ("get", ctypes.c_void_p),
                ("set", ctypes.c_void_p), ("step", ctypes.c_void_p), ("out_vr", ctypes.c_void_p),
                ("n_out_vr", ctypes.c_size_t), ("n_out", ctypes.c_size_t), ("in_vr", ctypes.c_void_p),
                ("n_in_vr", ctypes.c_size_t), ("n_in", ctypes.c_size_t)]


class Failure(ctypes.Structure):
    """Where a run ended early (the struct Failure of reference_driver.c): step, instance, call, status."""
    _fields_ = [("step", ctypes.c_int64), ("instance", ctypes.c_int32), ("call", ctypes.c_int32),
                ("status", ctypes.c_int32)]

    def text(self, names, version, start, h):
        """The failure in words, e.g. ``fmi3DoStep of plant returned 3 at t = 0.5 s``; ``names``:
        the instances' names in the driver's order."""
        t = start + self.step * h
        if self.call == NOT_FINITE:
            return f"an output became non-finite at t = {t!r} s"
        if self.call not in CALLS:
            return "no failure"
        call = FUNCTIONS[version][CALLS[self.call]]
        return f"{call} of {names[self.instance]} returned {self.status} at t = {t!r} s"


def _library_path(cache):
    platform = PLATFORMS[native_platform()]
    h = hashlib.sha256(SOURCE.read_bytes())
    h.update(f"|{zig_version()}|{platform.zig_target}|{' '.join(FLAGS)}".encode())
    return Path(cache) / "drivers" / f"reference-driver-{h.hexdigest()[:16]}{platform.suffix}"


def _compile(target):
    """Compile the driver into ``target``: in a scratch folder (zig puts an import library beside a
    DLL), copied beside ``target`` and renamed into place, so that a reader finds it whole or not at all."""
    target.parent.mkdir(parents=True, exist_ok=True)
    flags = (*FLAGS, "-fPIC") if target.suffix == ".so" else FLAGS
    fd, partial = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=".part", dir=target.parent)
    os.close(fd)
    try:
        with tempfile.TemporaryDirectory(prefix="psmc-driver-") as scratch:
            out = compile_program([SOURCE], Path(scratch) / target.name, native_platform(), "zig", flags)
            shutil.copyfile(out, partial)
        os.chmod(partial, 0o755)
        os.replace(partial, target)
    finally:
        Path(partial).unlink(missing_ok=True)


def load(cache):
    """The driver library (ctypes.CDLL, its two functions typed), built into the build cache
    ``cache`` first if it is not there. BuildError if the source is missing or zig fails."""
    if not SOURCE.is_file():
        raise BuildError(f"the reference runs' C driver {SOURCE} is missing: reinstall psmc-cosim")
    path = _library_path(cache)
    with _LOCK:
        if path in _LOADED:
            return _LOADED[path]
        if not path.is_file():
            path.parent.mkdir(parents=True, exist_ok=True)
            with FileLock(str(path) + ".lock"):
                if not path.is_file():
                    _compile(path)
        lib = ctypes.CDLL(str(path))
        p, i32, i64, d = ctypes.c_void_p, ctypes.c_int32, ctypes.c_int64, ctypes.c_double
        lib.psmc_record_loop.argtypes = [p, i32, p, i32, p, p, p, p, d, d, i64, p, i64, p, p, p]
        lib.psmc_replay.argtypes = [p, d, d, i64, i64, p, i64, p, p, p, p, p]
        lib.psmc_record_loop.restype = lib.psmc_replay.restype = i64
        _LOADED[path] = lib
        return lib


def fmu(inst):
    """The driver's Fmu of a reference_runs.Instance (its buffers of value references kept alive by ``inst``)."""
    dll = inst.fmu.dll
    names = FUNCTIONS[inst.version]
    address = {key: ctypes.cast(getattr(dll, names[key]), ctypes.c_void_p).value for key in names}
    return Fmu(inst.version, inst.c, address["get"], address["set"], address["step"],
               ctypes.addressof(inst.out_vr), len(inst.out_vr), len(inst.outputs),
               ctypes.addressof(inst.in_vr), len(inst.in_vr), len(inst.inputs))


def address(array):
    """The address of a C-contiguous numpy array's data (0 for None)."""
    return 0 if array is None else array.ctypes.data


def doubles(values):
    """``values`` as a C-contiguous float64 array (a copy the driver may write)."""
    return np.ascontiguousarray(values, dtype=np.float64).copy()
