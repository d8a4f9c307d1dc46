"""One sweep run at C speed: the closed loop and its Monitor inside one fmpy container FMU
(FMI 2: fmpy's FMI 3 container is far slower, see benchmarks/container_fmi3/), stepped in
chunks of CHUNK_STEPS communication steps; Python only sets the run's parameters, checks
the Monitor's divergence flag between chunks and reads the metrics at the end.

A `Loop` is what a worker needs: the container FMU's bytes and how to run it. Each worker
process extracts and instantiates it once (``_instance``) and resets it between runs.
"""
from __future__ import annotations

import copy
import hashlib
import math
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from fmpy import read_model_description

from ..container import build_container
from ..master import FMUError, Slave
from .spec import METRICS, steps

CHUNK_STEPS = 5000          # communication steps per doStep of the container
MONITOR_OUTPUTS = (*METRICS, "diverged", "diverged_at", "samples")


@dataclass(frozen=True)
class Loop:
    fmu: bytes              # the container FMU
    digest: str             # sha256 of ``fmu``: the workers' cache key
    step: float
    n_steps: int
    keys: tuple             # the varied parameters, container variables "instance.name"
    metrics: tuple
    q_limit: float


def build_loop(sweep, fmu_dir=None) -> Loop:
    """The sweep's container FMU with every varied parameter exposed (set to run 0's values)."""
    system = copy.deepcopy(sweep.system)
    for key, value in (sweep.runs[0] if sweep.runs else {}).items():
        system.set(key, value)
    with tempfile.TemporaryDirectory(prefix="psmc-sweep-") as work:
        path = build_container(system, sweep.step, Path(work) / "loop.fmu", fmi_version=2, fmu_dir=fmu_dir)
        data = path.read_bytes()
    return Loop(data, hashlib.sha256(data).hexdigest(), sweep.step, steps(sweep), tuple(sweep.varied),
                tuple(sweep.metrics), float(system.get("monitor.q_limit")))


class _Instance:
    """The extracted, instantiated container of one Loop in this process."""

    def __init__(self, loop):
        self.folder = Path(tempfile.mkdtemp(prefix="psmc-loop-"))
        path = self.folder / "loop.fmu"
        path.write_bytes(loop.fmu)
        md = read_model_description(str(path))
        self.vars = {v.name: v for v in md.modelVariables}
        self.slave = Slave(str(path), "loop")
        self.fresh = True

    def vr(self, name):
        return self.vars[name].valueReference

    def start(self, params):
        if not self.fresh:
            self.slave.call("reset")
            self.slave.call("setupExperiment", startTime=0.0)
        self.fresh = False
        self.slave.messages.clear()
        reals = [(self.vr(k), float(v)) for k, v in params.items() if self.vars[k].type == "Real"]
        ints = [(self.vr(k), int(v)) for k, v in params.items() if self.vars[k].type != "Real"]
        if reals:
            self.slave.call("setReal", [r for r, _ in reals], [v for _, v in reals])
        if ints:
            self.slave.call("setInteger", [r for r, _ in ints], [v for _, v in ints])
        self.slave.call("enterInitializationMode")
        self.slave.call("exitInitializationMode")

    def outputs(self, names):
        values = self.slave.call("getReal", [self.vr(f"monitor.{n}") for n in names])
        return dict(zip(names, values))

    def close(self):
        self.slave.free()
        shutil.rmtree(self.folder, ignore_errors=True)


_INSTANCES = {}


def _instance(loop):
    if loop.digest not in _INSTANCES:
        _INSTANCES[loop.digest] = _Instance(loop)
    return _INSTANCES[loop.digest]


def _drop(loop):
    inst = _INSTANCES.pop(loop.digest, None)
    if inst is not None:
        inst.close()


def metrics_row(values):
    """Monitor outputs as metrics.py reports them: inf for a reaching time never reached (-1)
    and for the settling time when a jump never settled in its window."""
    row = dict(values)
    if row.get("reaching_time", 0.0) < 0:
        row["reaching_time"] = math.inf
    if row.get("unsettled", 0.0) > 0:
        row["settling_time"] = math.inf
    return row


def _step_all(inst, loop):
    """Step the whole horizon; returns the reason it stopped early ("" when it did not)."""
    done = 0
    while done < loop.n_steps:
        n = min(CHUNK_STEPS, loop.n_steps - done)
        inst.slave.call("doStep", currentCommunicationPoint=done * loop.step, communicationStepSize=n * loop.step)
        done += n
        flags = inst.outputs(("diverged", "diverged_at"))
        if flags["diverged"]:
            return f"diverged: |plant.q| > {loop.q_limit:g} m at t = {flags['diverged_at']:.6g} s"
    return ""


def run(loop, index, params):
    """Run ``params`` ({key: value}) as run number ``index``; returns its row. A run that
    diverges or whose FMU fails is a row with its reason, never an exception."""
    row = {"run": index, **params}
    t0 = time.perf_counter()
    try:
        inst = _instance(loop)
        inst.start(params)
        t1 = time.perf_counter()
        reason = _step_all(inst, loop)
        values = metrics_row(inst.outputs(MONITOR_OUTPUTS))
        row["step_us"] = (time.perf_counter() - t1) / loop.n_steps * 1e6
    except Exception as exc:  # FMUError, or anything else: the row says what happened
        _drop(loop)  # an FMU in its Error state cannot be reset: instantiate anew next time
        values = {}
        reason = f"FMU error: {exc}" if isinstance(exc, FMUError) else f"failed: {type(exc).__name__}: {exc}"
        row["step_us"] = math.nan
    row.update({m: float(values.get(m, math.nan)) for m in loop.metrics})
    row["diverged"] = bool(reason)
    row["reason"] = reason
    row["seconds"] = time.perf_counter() - t0
    return row
