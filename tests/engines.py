"""Test helper: run an SSP in libcosim (libcosimpy) or Ecos (ecospy), and require an engine.

``require(module)`` imports an engine's Python package. If it is missing, the test is skipped,
except under ``CI=true``, where it fails: CI installs the test extra, so a missing engine there is
a broken setup, not a reason to pass.
"""
from __future__ import annotations

import ctypes
import importlib
import os
import sys
from pathlib import Path

import numpy as np
import pytest


def _preload_tbb():
    """ecospy's libecosc.so needs libtbb.so.12 and does not ship it: load the tbb wheel's (sys.prefix/lib)
    first, so that the dynamic loader finds it already there (same soname)."""
    lib = Path(sys.prefix) / "lib" / "libtbb.so.12"
    if sys.platform.startswith("linux") and lib.is_file():
        ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)


def require(module):
    """The engine package ``module``; skipped when missing, failed when missing under CI=true."""
    if module == "ecospy":
        _preload_tbb()
    try:
        return importlib.import_module(module)
    except (ImportError, OSError) as exc:  # OSError: a shared library of the engine is missing
        why = f"{module} cannot be loaded ({exc}): pip install -e .[test]"
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true runs every engine test: {why}")
        pytest.skip(why)


def run_libcosim(ssp, stop, step_ns, observe):
    """Run ``ssp`` in libcosim with a fixed step of ``step_ns`` nanoseconds; the values of
    ``observe`` ("instance.variable", Real or Integer) after each step: {key: array}, row
    k-1 is t_k = k h."""
    require("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    # FMI Library flags every FMU's "time" (causality independent, no start, as FMI 2.0
    # requires) as an error (fmi-library issue #21); it is harmless: keep the log quiet.
    log_output_level(CosimLogLevel.FATAL)
    execution = CosimExecution.from_ssp_file(str(ssp), step_size=step_ns)
    observer = CosimObserver.create_last_value()
    assert execution.add_observer(observer)
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    refs = {f"{inst}.{v.name.decode()}": (i, v.reference, v.type)
            for inst, i in index.items() for v in execution.slave_variables(i)}
    n = round(stop * 1e9 / step_ns)
    out = {key: np.empty(n) for key in observe}
    for k in range(n):
        assert execution.step(1)
        for key in observe:
            i, vr, vtype = refs[key]
            read = observer.last_real_values if vtype == 0 else observer.last_integer_values
            out[key][k] = read(i, [vr])[0]
    assert execution.status().current_time == n * step_ns
    return out


def run_ecos(ssp, step, n_steps, observe, parameter_set=None):
    """Run ``ssp`` in Ecos (its fixed-step algorithm, step ``step`` s) for ``n_steps`` steps, the named
    ``parameter_set`` applied at initialization; the values of ``observe`` {"instance.variable": "Real" or
    "Integer"} after each step: {key: array}, row k-1 is t_k. Also returns Ecos's final time."""
    ecospy = require("ecospy")
    ecospy.EcosLib.set_log_level("warn")
    sim = ecospy.EcosSimulation(ssp_path=str(ssp), step_size=step)
    try:
        assert sim.init(parameter_set=parameter_set)
        out = {key: np.empty(n_steps) for key in observe}
        readers = {key: (key.replace(".", "::", 1), sim.get_real if kind == "Real" else sim.get_integer)
                   for key, kind in observe.items()}
        for k in range(n_steps):
            sim.step(1)
            for key, (identifier, read) in readers.items():
                out[key][k] = read(identifier)
        t_end = sim.get_time()
        sim.terminate()
    finally:
        sim.free()
    return out, t_end
