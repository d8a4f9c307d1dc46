"""Fixed-step co-simulation master on fmpy's FMU2Slave / FMU3Slave.

At each communication point t_k = t0 + k h:

* Gauss–Seidel (default): the instances are visited in the System's order
  (reference -> controller -> plant); each gets its inputs from the newest outputs
  of the others, then its outputs are read. So the controller's u on [t_k, t_k + h)
  is computed from the plant output at t_k.
* Jacobi: every output is read first, then every input is set; a direct-feedthrough
  output therefore reaches its consumer one step late.

Then every instance steps from t_k to t_k + h. The recorded row at t_k holds each
instance's outputs as read in the exchange. The loop calls the FMI functions that
fmpy loaded, with ctypes buffers preallocated once.
"""
from __future__ import annotations

import ctypes
import math
import shutil
from dataclasses import dataclass

import numpy as np
import pandas as pd
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.logging import addLoggerProxy
from fmpy.fmi3 import FMU3Slave

from .build import ensure_fmu
from .errors import DivergenceError, ParameterError, PsmcError

MASTERS = ("gauss-seidel", "jacobi")
_c_double_p = ctypes.POINTER(ctypes.c_double)


class FMUError(PsmcError):
    """An FMU returned fmi2Error / fmi3Error (its log message is in the text)."""


class Slave:
    """An instantiated fmpy FMU2Slave / FMU3Slave whose log messages are collected in
    ``messages``; calls that fail raise FMUError with the FMU's own message."""

    def __init__(self, fmu_path, instance_name, start=0.0):
        md = read_model_description(fmu_path)
        self.version = int(md.fmiVersion[0])
        self.name = instance_name
        self.messages = []
        self._unzipdir = extract(fmu_path)
        cls = FMU2Slave if self.version == 2 else FMU3Slave
        self.fmu = cls(guid=md.guid, unzipDirectory=self._unzipdir,
                       modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)
        if self.version == 2:
            cb = fmi2CallbackFunctions()
            cb.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, cat, msg: self._log(msg))
            cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            addLoggerProxy(ctypes.byref(cb))  # fmpy's C proxy formats the variadic message
            self._callbacks = cb
            self.call("instantiate", callbacks=cb)
            self.call("setupExperiment", startTime=start)
        else:
            self.call("instantiate", logMessage=lambda env, status, cat, msg: self._log(msg))

    def _log(self, message):
        self.messages.append(message.decode(errors="replace"))

    def call(self, method, *args, **kwargs):
        """Call fmpy's method ``method``; an error status becomes FMUError."""
        try:
            return getattr(self.fmu, method)(*args, **kwargs)
        except Exception as exc:  # fmpy raises FMICallException or a plain Exception
            detail = self.messages[-1] if self.messages else str(exc)
            raise FMUError(f"{self.name}: {detail}") from None

    def set_parameters(self, component, params):
        reals = [(component.variable(n).vr, float(v)) for n, v in params.items()
                 if component.variable(n).type == "Real"]
        ints = [(component.variable(n).vr, int(v)) for n, v in params.items()
                if component.variable(n).type == "Integer"]
        if reals:
            self.call("setReal" if self.version == 2 else "setFloat64", [r[0] for r in reals], [r[1] for r in reals])
        if ints:
            self.call("setInteger" if self.version == 2 else "setInt32", [i[0] for i in ints], [i[1] for i in ints])

    def initialize(self, start=0.0):
        if self.version == 2:
            self.call("enterInitializationMode")
        else:
            self.call("enterInitializationMode", startTime=start)

    def free(self):
        try:
            self.fmu.freeInstance()
        except Exception:
            pass
        shutil.rmtree(self._unzipdir, ignore_errors=True)


@dataclass
class _Port:
    """One instance in the loop: its slave and the preallocated exchange buffers."""
    name: str
    slave: Slave
    out_vr: ctypes.Array
    out_buf: ctypes.Array
    in_vr: ctypes.Array
    in_buf: ctypes.Array
    copies: list          # (input index, source port index, source output index)


def _vr_array(vrs):
    return (ctypes.c_uint32 * len(vrs))(*vrs)


def _open_ports(system, fmi_version, fmu_dir, start):
    names = list(system.instances)
    out_names = {inst: [v.name for v in system.component(inst).of("output")] for inst in names}
    ports = []
    try:
        for inst in names:
            comp = system.component(inst)
            slave = Slave(ensure_fmu(comp.name, fmi_version, fmu_dir), inst, start)
            ports.append(None)  # so that free() sees it even if set_parameters fails
            inputs = [(dst.partition(".")[2], src) for src, dst in system.connections if dst.partition(".")[0] == inst]
            copies = []
            for i, (_, src) in enumerate(inputs):
                s_inst, _, s_var = src.partition(".")
                copies.append((i, names.index(s_inst), out_names[s_inst].index(s_var)))
            outs = comp.of("output")
            ports[-1] = _Port(name=inst, slave=slave,
                              out_vr=_vr_array([v.vr for v in outs]), out_buf=(ctypes.c_double * len(outs))(),
                              in_vr=_vr_array([comp.variable(n).vr for n, _ in inputs]),
                              in_buf=(ctypes.c_double * len(inputs))(), copies=copies)
            slave.set_parameters(comp, system.parameters.get(inst, {}))
        for port in ports:
            port.slave.initialize(start)
        for port in ports:
            port.slave.call("exitInitializationMode")
    except BaseException:
        for port in ports:
            if port is not None:
                port.slave.free()
        raise
    return ports


def simulate(system, stop, step, fmi_version=3, master="gauss-seidel", record_every=1, q_limit=1e3,
             start=0.0, fmu_dir=None):
    """Co-simulate ``system`` from ``start`` to ``stop`` with communication step ``step``.

    Returns a DataFrame indexed by time, one column ``instance.output`` per output of
    every instance, one row every ``record_every`` steps (and the last one). Raises
    DivergenceError (with the DataFrame of what ran) when a recorded value becomes
    non-finite or |plant.q| exceeds ``q_limit``.
    """
    step, stop, start = _positive("step", step), _finite("stop", stop), _finite("start", start)
    if stop <= start:
        raise ParameterError(f"stop must be > start ({start}), got {stop}")
    if fmi_version not in (2, 3):
        raise ParameterError(f"fmi version must be 2 or 3, got {fmi_version!r}")
    if master not in MASTERS:
        raise ParameterError(f"master must be one of {', '.join(MASTERS)}, got {master!r}")
    if not (isinstance(record_every, int) and record_every >= 1):
        raise ParameterError(f"record_every must be an integer >= 1, got {record_every!r}")
    n = int(round((stop - start) / step))
    if n < 1 or abs(start + n * step - stop) > 1e-9 * max(1.0, abs(stop)):
        raise ParameterError(f"stop - start = {stop - start} must be a whole number (>= 1) of steps {step}")

    ports = _open_ports(system, fmi_version, fmu_dir, start)
    try:
        return _run(ports, system, start, step, n, master, record_every, q_limit)
    finally:
        for port in ports:
            port.slave.free()


def _run(ports, system, start, step, n, master, record_every, q_limit):
    columns = [f"{p.name}.{v.name}" for p in ports for v in system.component(p.name).of("output")]
    n_rows = n // record_every + 1 + (1 if n % record_every else 0)
    rec = np.empty((n_rows, len(columns)))
    times = np.empty(n_rows)
    offsets = np.cumsum([0] + [len(p.out_buf) for p in ports])
    views = [np.frombuffer(p.out_buf, dtype=np.float64) for p in ports]
    q_port = next((i for i, p in enumerate(ports) if p.name == "plant"), None)
    q_index = [v.name for v in system.component("plant").of("output")].index("q") if q_port is not None else None

    fmi2 = ports[0].slave.version == 2
    get = [p.slave.fmu._functions["fmi2GetReal" if fmi2 else "fmi3GetFloat64"] for p in ports]
    set_ = [p.slave.fmu._functions["fmi2SetReal" if fmi2 else "fmi3SetFloat64"] for p in ports]
    do = [p.slave.fmu._functions["fmi2DoStep" if fmi2 else "fmi3DoStep"] for p in ports]
    comps = [p.slave.fmu.component for p in ports]
    outs = [p.out_buf for p in ports]
    flags = [ctypes.c_bool() for _ in range(3)]
    last = ctypes.c_double()
    step_extra = () if fmi2 else (ctypes.byref(flags[0]), ctypes.byref(flags[1]), ctypes.byref(flags[2]),
                                  ctypes.byref(last))
    gs = master == "gauss-seidel"
    plan = [(i, p, comps[i], get[i], set_[i], p.out_vr, len(p.out_vr), p.out_buf, p.in_vr, len(p.in_vr), p.in_buf,
             [(d, outs[s], j) for d, s, j in p.copies]) for i, p in enumerate(ports)]

    # Gauss-Seidel: outputs of an instance that feeds an earlier one (the plant) are read
    # first, at t_k, before the ordered pass (they must not depend on that later input).
    feeds_earlier = {src for dst, port in enumerate(ports) for _, src, _ in port.copies if src > dst}
    backward = [plan[i] for i in sorted(feeds_earlier)]

    def fail(what, t, port):
        detail = port.slave.messages[-1] if port.slave.messages else "no message from the FMU"
        raise FMUError(f"{what} at t = {t:.6g}: {detail}")

    row = 0
    t = start
    for k in range(n + 1):
        t = start + k * step
        if gs:
            for i, p, c, g, s, ovr, no, ob, ivr, ni, ib, cps in backward:
                if (g(c, ovr, no, ob) if fmi2 else g(c, ovr, no, ob, no)) > 1:
                    fail(f"{p.name}: getting outputs failed", t, p)
            for i, p, c, g, s, ovr, no, ob, ivr, ni, ib, cps in plan:
                if ni:
                    for d, src, j in cps:
                        ib[d] = src[j]
                    if s(c, ivr, ni, ib) if fmi2 else s(c, ivr, ni, ib, ni):
                        fail(f"{p.name}: setting inputs failed", t, p)
                if (g(c, ovr, no, ob) if fmi2 else g(c, ovr, no, ob, no)) > 1:
                    fail(f"{p.name}: getting outputs failed", t, p)
        else:
            for i, p, c, g, s, ovr, no, ob, ivr, ni, ib, cps in plan:
                if (g(c, ovr, no, ob) if fmi2 else g(c, ovr, no, ob, no)) > 1:
                    fail(f"{p.name}: getting outputs failed", t, p)
            for i, p, c, g, s, ovr, no, ob, ivr, ni, ib, cps in plan:
                if ni:
                    for d, src, j in cps:
                        ib[d] = src[j]
                    if s(c, ivr, ni, ib) if fmi2 else s(c, ivr, ni, ib, ni):
                        fail(f"{p.name}: setting inputs failed", t, p)
        if k % record_every == 0 or k == n:
            for i in range(len(ports)):
                rec[row, offsets[i]:offsets[i + 1]] = views[i]
            times[row] = t
            row += 1
        if q_port is not None:
            q = outs[q_port][q_index]
            if not (-q_limit <= q <= q_limit):
                _diverged(rec, times, row, columns, t, f"plant.q = {q:.6g} left [-{q_limit:g}, {q_limit:g}]")
        if k == n:
            break
        for i in range(len(ports)):
            if do[i](comps[i], t, step, 1, *step_extra) > 1:
                msgs = ports[i].slave.messages
                detail = msgs[-1] if msgs else "no message from the FMU"
                _diverged(rec, times, row, columns, t, f"{ports[i].name}.doStep failed: {detail}")
    if not np.isfinite(rec[:row]).all():
        bad = np.argwhere(~np.isfinite(rec[:row]))[0]
        _diverged(rec, times, bad[0], columns, times[bad[0]], f"{columns[bad[1]]} became non-finite")
    return _frame(rec, times, row, columns)


def _frame(rec, times, rows, columns):
    return pd.DataFrame(rec[:rows], index=pd.Index(times[:rows], name="time"), columns=columns)


def _diverged(rec, times, rows, columns, t, where):
    raise DivergenceError(f"run diverged at t = {t:.6g} s: {where}", time=t, where=where,
                          result=_frame(rec, times, rows, columns))


def _finite(name, x):
    try:
        x = float(x)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {x!r}") from None
    if not math.isfinite(x):
        raise ParameterError(f"{name} must be a finite number, got {x}")
    return x


def _positive(name, x):
    x = _finite(name, x)
    if x <= 0:
        raise ParameterError(f"{name} must be > 0, got {x}")
    return x
