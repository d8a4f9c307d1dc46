"""One sweep run at C speed: the closed loop and its Monitor inside one fmpy container FMU
(FMI 2, of the components' FMI 2 builds: psmc_cosim.cosim.container), stepped in chunks of
CHUNK_STEPS communication steps; Python only sets the run's parameters, checks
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
from typing import TYPE_CHECKING, Any

import numpy as np
from fmpy import read_model_description

from ..cosim.container import cached_container
from ..cosim.slave import FMUError, Slave
from ..cosim.system import TIED
from ..plants.symbols import wording
from . import columns
from .spec import METRICS, STEP, step_counts, steps

if TYPE_CHECKING:
    import os
    from collections.abc import Mapping, Sequence

    import pandas as pd

    from ..cosim.system import System
    from .spec import Sweep

CHUNK_STEPS = 5000          # communication steps per doStep of the container
MONITOR_OUTPUTS = (*METRICS, "diverged", "diverged_at", "samples")


@dataclass(frozen=True)
class Loop:
    """A sweep's loop built once (`make_loop`): the container FMU and its digest, the step and the steps of a run,
    the metric columns of a row, the Monitor's divergence limit and the number of coordinates."""
    fmu: bytes
    """The container FMU's bytes."""
    digest: str
    """The SHA-256 of ``fmu``: the workers' cache key."""
    step: float
    """The communication step (s)."""
    n_steps: int
    """The communication steps of a run."""
    metrics: tuple
    """The row's metric columns (columns.expand: per coordinate and aggregate)."""
    q_limit: float
    """The Monitor's divergence limit (its first coordinate's)."""
    n: int = 1
    """The loop's coordinates."""


def make_loop(system: System, stop: float, step: float, keys: Sequence[str], metrics: Sequence[str] = METRICS,
              fmu_dir: str | os.PathLike | None = None) -> Loop:
    """The container FMU of ``system`` (with its Monitor) at communication step ``step``, with
    the parameters ``keys`` exposed (at the system's values) for the runs to set.

    Args:
        system: The loop with its Monitor.
        stop: A run's horizon (s).
        step: The communication step (s).
        keys: The ``instance.param`` keys the runs set.
        metrics: The row's metric columns.
        fmu_dir: The build folder (None: the default).

    Returns:
        The loop, ready to ship to the workers.
    """
    system = copy.deepcopy(system)
    for key in keys:
        system.set(key, system.get(key))
    data = cached_container(system, step, fmi_version=2, fmu_dir=fmu_dir).read_bytes()
    monitor = system.component("monitor")
    n, outputs = monitor.n, {v.name for v in monitor.of("output")}
    limit = system.get("monitor.q_limit")
    return Loop(data, hashlib.sha256(data).hexdigest(), step, steps(stop, step),
                columns.expand(tuple(dict.fromkeys(columns.base(m) for m in metrics)), n, outputs),
                float(limit[0] if isinstance(limit, list) else limit), n)


def build_loop(sweep: Sweep, step: float, fmu_dir: str | os.PathLike | None = None) -> Loop:
    """The sweep's container FMU at communication step ``step`` (its varied parameters at
    run 0's values).

    Args:
        sweep: The loaded sweep.
        step: The communication step (s).
        fmu_dir: The build folder (None: the default).

    Returns:
        The loop.
    """
    system = copy.deepcopy(sweep.system)
    for key, value in (sweep.runs[0] if sweep.runs else {}).items():
        if key != STEP:
            system.set(key, value)
    keys = [k for k in sweep.varied if k != STEP]
    return make_loop(system, sweep.stop, step, keys, sweep.metrics, fmu_dir)


def build_loops(sweep, fmu_dir=None):
    """{step: Loop}: one container per communication step the runs use."""
    return {h: build_loop(sweep, h, fmu_dir) for h in sorted(step_counts(sweep))}


class _Instance:
    """The extracted, instantiated container of one Loop in this process."""

    def __init__(self, loop):
        self.folder = Path(tempfile.mkdtemp(prefix="psmc-loop-"))
        path = self.folder / "loop.fmu"
        path.write_bytes(loop.fmu)
        md = read_model_description(str(path))
        self.vars = {v.name: v for v in md.modelVariables}
        self.monitor_outputs = tuple(n.partition(".")[2] for n, v in self.vars.items()
                                     if n.startswith("monitor.") and v.causality == "output")
        self.slave = Slave(str(path), "loop")
        self.fresh = True

    def vr(self, name):
        return self.vars[name].valueReference

    def elements(self, key):
        """The container parameters of ``key``: itself, or the elements ``key[1]`` .. of an array."""
        if key in self.vars:
            return [key]
        found = [name for name in self.vars if name.startswith(f"{key}[")]
        if not found:
            raise KeyError(key)
        return found

    def expand(self, params):
        """``params`` with each array key (``controller.c1``) as its elements, every one the value."""
        return {e: v for k, v in params.items() for e in self.elements(k)}

    def start(self, params):
        if not self.fresh:
            self.slave.call("reset")
            self.slave.call("setupExperiment", startTime=0.0)
        self.fresh = False
        self.slave.messages.clear()
        params = self._tied(self.expand({k: v for k, v in params.items() if k != STEP}))
        reals = [(self.vr(k), float(v)) for k, v in params.items() if self.vars[k].type == "Real"]
        ints = [(self.vr(k), int(v)) for k, v in params.items() if self.vars[k].type != "Real"]
        if reals:
            self.slave.call("setReal", [r for r, _ in reals], [v for _, v in reals])
        if ints:
            self.slave.call("setInteger", [r for r, _ in ints], [v for _, v in ints])
        self.slave.call("enterInitializationMode")
        self.slave.call("exitInitializationMode")

    def _tied(self, params):
        """``params`` (elements) and, for each parameter the Monitor shares (system.TIED), its copy
        (element ``controller.c2[2]`` to ``monitor.c2[2]``)."""
        tied = {}
        for k, v in params.items():
            name, bracket, index = k.partition("[")
            target = TIED.get(name)
            if target is not None and f"{target}{bracket}{index}" in self.vars:
                tied[f"{target}{bracket}{index}"] = v
        return params | tied

    def reads(self, loop):
        """The Monitor outputs a row of ``loop`` needs: MONITOR_OUTPUTS and the row's metrics, each
        with its elements (none for n = 1), in the Monitor's order."""
        wanted = {columns.base(m) for m in (*loop.metrics, *MONITOR_OUTPUTS)}
        return tuple(n for n in self.monitor_outputs if columns.base(n) in wanted)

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


def cached_loops():
    """The digests of the Loops this process has instantiated (one per sweep it ran)."""
    return sorted(_INSTANCES)


def _drop(loop):
    inst = _INSTANCES.pop(loop.digest, None)
    if inst is not None:
        inst.close()


NOT_YET = ("reaching_time", "recovery_settling", *(f"jump{j}_settling" for j in range(1, 5)))


def metrics_row(values, n=1):
    """Monitor outputs as metrics.py reports them: inf where the Monitor says -1 (a reaching
    time never reached, a jump or a recovery that never settled), and for the largest settling
    time when any jump never settled in its window; per coordinate (``reaching_time[2]``),
    then the aggregates over the coordinates (columns.with_aggregates)."""
    row = dict(values)
    row |= {k: math.inf for k, v in row.items() if columns.base(k) in NOT_YET and v < 0}
    for k, v in values.items():
        if columns.base(k) == "unsettled" and v > 0:
            row[k.replace("unsettled", "settling_time", 1)] = math.inf
    return columns.with_aggregates(row, {columns.base(k) for k in row}, n)


def _diverged(inst, loop):
    """The Monitor's divergence as a row's reason ("" while it has not diverged)."""
    flags = inst.outputs(("diverged", "diverged_at"))
    if not flags["diverged"]:
        return ""
    what = wording(loop.n, f"|plant.q| > {loop.q_limit:g} m", "some |plant.q[i]| > monitor.q_limit[i]")
    return f"diverged: {what} at t = {flags['diverged_at']:.6g} s"


def _advance(inst, loop, every, vrs=(), times=None, rows=None):
    """Step the whole horizon ``every`` steps at a time, the Monitor's divergence checked at least
    every CHUNK_STEPS, appending each communication point to ``times`` and the outputs ``vrs`` there
    to ``rows`` (kept when an FMU fails); returns the reason it stopped early ("" when it did not)."""
    times, rows, done, reason = [] if times is None else times, [] if rows is None else rows, 0, ""
    times.append(0.0)
    if vrs:
        rows.append(inst.slave.call("getReal", vrs))
    while done < loop.n_steps and not reason:
        n = min(every, loop.n_steps - done)
        inst.slave.call("doStep", currentCommunicationPoint=done * loop.step, communicationStepSize=n * loop.step)
        done += n
        times.append(done * loop.step)
        if vrs:
            rows.append(inst.slave.call("getReal", vrs))
        if done % CHUNK_STEPS < n or done == loop.n_steps:
            reason = _diverged(inst, loop)
    return reason


def run(loop: Loop, index: int, params: Mapping[str, float]) -> dict:
    """Run ``params`` as run number ``index``. A run that diverges or whose FMU fails is a row
    with its reason, never an exception.

    Args:
        loop: The loop (`make_loop`).
        index: The run's number (the row's ``run``).
        params: {key: value} of the run (``step`` is the loop's own).

    Returns:
        The row: ``run``, the params, the metrics and the run's outcome.
    """
    row = {"run": index, **params}
    t0 = time.perf_counter()
    try:
        inst = _instance(loop)
        inst.start(params)
        t1 = time.perf_counter()
        reason = _advance(inst, loop, CHUNK_STEPS)
        values = metrics_row(inst.outputs(inst.reads(loop)), loop.n)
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


def _advance_traced(inst, loop, every, vrs, env_vrs, windows, rec):
    """Step the whole horizon as ``_advance`` does, ``every`` steps at a time, but one step at a time
    on each window [k0, k1] of ``windows`` (step indices, multiples of ``every``, sorted, disjoint):
    ``rec`` gets the communication points on the grid of ``every`` (and the stop) with the outputs
    ``vrs`` and ``env_vrs`` there, and every step of each window with the outputs ``vrs``. Returns
    the reason it stopped early ("" when it did not)."""
    done, reason, w, n_vrs, both = 0, "", 0, len(vrs), vrs + env_vrs

    def read(on_grid, in_window):
        wanted = both if on_grid else vrs
        values = inst.slave.call("getReal", wanted) if wanted else []
        if on_grid:
            rec["times"].append(done * loop.step)
            rec["rows"].append(values[:n_vrs])
            rec["env"].append(values[n_vrs:])
        if in_window:
            rec["windows"][-1][1].append(values[:n_vrs])

    def inside():  # the current window holds step ``done`` (opening its record at its first step)
        if w < len(windows) and windows[w][0] <= done <= windows[w][1]:
            if done == windows[w][0]:
                rec["windows"].append((done, []))
            return True
        return False

    read(True, inside())
    while done < loop.n_steps and not reason:
        while w < len(windows) and windows[w][1] <= done:
            w += 1
        if w < len(windows) and windows[w][0] <= done:
            n = 1
        else:
            n = min(every, loop.n_steps - done, (windows[w][0] if w < len(windows) else loop.n_steps) - done)
        inst.slave.call("doStep", currentCommunicationPoint=done * loop.step, communicationStepSize=n * loop.step)
        done += n
        read(done % every == 0 or done == loop.n_steps, inside())
        if done % CHUNK_STEPS < n or done == loop.n_steps:
            reason = _diverged(inst, loop)
    return reason


def trace(loop: Loop, params: Mapping[str, float], columns: Sequence[str], record_every: int,
          envelope: Sequence[str] = (), windows: Sequence[tuple[int, int]] = ()) -> tuple[pd.DataFrame, dict, str, dict[str, Any]]:
    """Run ``params`` and record the container outputs ``columns`` every ``record_every``
    steps (every CHUNK_STEPS without columns) and at the stop time: (DataFrame indexed by
    time, Monitor outputs as ``metrics_row`` reads them, divergence reason or "", extras). The
    report's runs: numbers from the Monitor, plots from the trace.

    ``envelope`` names container outputs read at the same points (an Envelope FMU's lo/hi with
    bucket = ``record_every``: the extremes of every step since the previous point); ``windows``
    are step ranges [k0, k1] (multiples of ``record_every``) recorded at every step. extras:
    {"envelope": DataFrame of the ``envelope`` outputs indexed by time, "windows": [(k0, DataFrame
    of ``columns`` at steps k0, k0 + 1, ...)]}.

    Args:
        loop: The loop (`make_loop`).
        params: {key: value} of the run.
        columns: The container outputs recorded.
        record_every: Record every this many steps.
        envelope: Container outputs read at the same points.
        windows: Step ranges recorded at every step.

    Returns:
        (trace, Monitor outputs, divergence reason or "", extras).
    """
    inst = _instance(loop)
    rec = {"times": [], "rows": [], "env": [], "windows": []}
    monitor, reason = {}, ""
    every = record_every if columns or envelope else CHUNK_STEPS
    try:
        inst.start(params)
        reason = _advance_traced(inst, loop, every, [inst.vr(c) for c in columns], [inst.vr(c) for c in envelope],
                                 sorted(w for w in windows if w[0] < loop.n_steps), rec)
        monitor = metrics_row(inst.outputs(inst.monitor_outputs), loop.n)
    except FMUError as exc:
        _drop(loop)
        reason = f"FMU error after t = {rec['times'][-1] if rec['times'] else 0.0:.6g} s: {exc}"
    import pandas as pd     # here, not at the top: pandas (~0.5 s) stays out of psmc check
    index = pd.Index(np.asarray(rec["times"], dtype=float), name="time")
    frame = pd.DataFrame(np.asarray(rec["rows"]).reshape(len(index), len(columns)), columns=list(columns), index=index)
    env = pd.DataFrame(np.asarray(rec["env"]).reshape(len(index), len(envelope)), columns=list(envelope), index=index)
    wins = [(k0, pd.DataFrame(np.asarray(rows).reshape(len(rows), len(columns)), columns=list(columns),
                              index=pd.Index((k0 + np.arange(len(rows))) * loop.step, name="time")))
            for k0, rows in rec["windows"] if rows]
    return frame, monitor, reason, {"envelope": env, "windows": wins}
