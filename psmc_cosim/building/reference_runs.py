r"""The runs behind the reference results (reference.py), on the FMUs unzipped with this machine's
binary, each at the start values of every parameter:

* `record_loop`: the spec's reference loop, Reference -> PSMC -> Plant (cosim.system.closed_loop's
  wiring) under a Gauss-Seidel master at the default experiment's step $h$: at each
  $t_k = t_0 + k h$ each instance in turn gets its inputs from the newest outputs, its outputs are
  read, and every ``every``-th row of all outputs (and the last) is kept; then every instance steps by $h$.
* `replay`: one FMU alone at the same step, fed by recorded inputs interpolated linearly in time
  between the rows (fmpy's convention for continuous inputs: $w_0 = (t_1 - t)/(t_1 - t_0)$,
  $x = w_0 x_0 + (1 - w_0) x_1$ between the rows at $t_0 < t \le t_1$; the first row before the
  first time, the last after the last), its outputs read after the inputs at $t_k$ are set, at the
  rows' times.

Both step loops run in C (reference_driver.c, built on demand with zig): the same FMI calls in the
same order and the same double operations as a Python loop over fmpy's functions, one call of the
driver per run. Neither uses psmc's own master (cosim.master): the tests compare the two.
"""
from __future__ import annotations

import ctypes

import numpy as np

from ..errors import BuildError
from . import fmu_log, reference_driver


def refs(component, causality, version):
    """(value references, elements) of one get or set of every ``causality`` variable: FMI 2 every
    element's reference, FMI 3 every array's first element's (its elements follow it)."""
    elements = component.of(causality)
    firsts = elements if version == 2 else [v for v in elements if not any(i != 1 for i in v.index)]
    return (ctypes.c_uint32 * len(firsts))(*(v.vr for v in firsts)), elements


class Instance:
    """One FMU instance (loaded, instantiated and initialized by fmpy) and the value references of one
    get of its outputs and one set of its inputs, which the driver (reference_driver) calls."""

    def __init__(self, root, component, version, name, start):
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi3 import FMU3Slave

        md = read_model_description(str(root), validate=False)
        cls = FMU2Slave if version == 2 else FMU3Slave
        self.fmu = cls(guid=md.guid, unzipDirectory=str(root), modelIdentifier=md.coSimulation.modelIdentifier,
                       instanceName=name)
        self.version, self.name = version, name
        self.out_vr, self.outputs = refs(component, "output", version)
        self.in_vr, self.inputs = refs(component, "input", version)
        f = self.fmu
        self.messages = []      # the instance's log, kept quiet (a family that cannot start is no error of the build)
        if version == 2:
            self._callbacks, self._key = fmu_log.fmi2_callbacks(self.messages)
            f.instantiate(callbacks=self._callbacks)
            f.setupExperiment(startTime=start)
            f.enterInitializationMode()
        else:
            self._key = None
            f.instantiate(logMessage=fmu_log.fmi3_logger(self.messages))
            f.enterInitializationMode(startTime=start)
        f.exitInitializationMode()
        self.c = f.component if isinstance(f.component, int) else f.component.value

    def free(self):
        """Terminate (its status ignored: after a failed call the instance may refuse) and free the instance."""
        getattr(self.fmu.dll, f"fmi{self.version}Terminate")(ctypes.c_void_p(self.c))
        self.fmu.freeInstance()
        fmu_log.forget(self._key)


def record_points(n, every):
    """The steps k whose row is kept: every ``every``-th and the last."""
    return [*range(0, n, every), n]


def _loop_layout(insts, wires):
    """The driver's arrays of the loop ``insts`` (Instances in order; ``wires`` one list per instance):
    output offsets, input offsets, the column feeding each input (-1: held at its start value), the
    inputs' start values and the instances whose outputs are read first, at the start of the exchange
    (those read by an instance that comes before them in the order, or by themselves)."""
    widths = [len(x.outputs) for x in insts]
    offsets = np.cumsum([0, *widths]).astype(np.int64)
    in_offsets = np.cumsum([0, *(len(x.inputs) for x in insts)]).astype(np.int64)
    owner = np.repeat(np.arange(len(insts)), widths)
    feed, starts, backward = [], [], set()
    for j, (x, cols) in enumerate(zip(insts, wires)):
        for m, v in enumerate(x.inputs):
            c = cols[m] if m < len(cols) else None
            feed.append(-1 if c is None else int(c))
            starts.append(v.start)
            if c is not None and owner[c] >= j:
                backward.add(int(owner[c]))
    return (offsets, in_offsets, np.array(feed, dtype=np.int64), np.array(starts, dtype=np.float64),
            np.array(sorted(backward), dtype=np.int32))


def record_loop(instances, wires, start, h, n, keep, cache):
    """Run ``instances`` ({name: Instance}, in Gauss-Seidel order) for ``n`` steps of ``h`` in the C
    driver (built into the build cache ``cache``); ``wires`` {name: [column of the row of outputs
    feeding each of its inputs, None: its start value]}. Returns (times, rows, failure): every output
    of every instance (in instance order) at the steps ``keep``, up to the first of them after an FMI
    call failed or where an output is not finite (excluded), and the reference_driver.Failure.
    An instance's outputs are read after its inputs are set; those an earlier instance reads (the
    Plant's q, qd) also before, at the start of the exchange."""
    names = list(instances)
    insts = [instances[i] for i in names]
    offsets, in_offsets, feed, inputs, first = _loop_layout(insts, [wires.get(i, []) for i in names])
    keep = np.unique(np.asarray(list(keep), dtype=np.int64))
    fmus = (reference_driver.Fmu * len(insts))(*map(reference_driver.fmu, insts))
    row = np.zeros(int(offsets[-1]))
    rows = np.zeros((len(keep), int(offsets[-1])))
    failure = reference_driver.Failure()
    count = reference_driver.load(cache).psmc_record_loop(
        fmus, len(insts), first.ctypes.data, len(first), offsets.ctypes.data, in_offsets.ctypes.data, feed.ctypes.data,
        inputs.ctypes.data, start, h, n, keep.ctypes.data, len(keep), row.ctypes.data, rows.ctypes.data,
        ctypes.byref(failure))
    return np.array([start + int(k) * h for k in keep[:count]]), rows[:count], failure


def replay(inst, start, h, n, every, times, table, cache):
    """Run ``inst`` alone for ``n`` steps of ``h`` in the C driver (built into the build cache
    ``cache``), its inputs interpolated at each t_k between the rows of ``table`` (rows x inputs, at
    the sorted ``times``; None: no inputs) as the module's docstring says. Returns (outputs, failure):
    its outputs (rows x outputs) at `record_points`, up to the first after an FMI call failed or where
    an output is not finite (excluded), and the reference_driver.Failure."""
    if every < 1 or n < 0:
        raise BuildError(f"{inst.name}: a reference run needs steps n >= 0 and a row every >= 1 steps, got {n}, {every}")
    times = reference_driver.doubles(times)
    if table is not None:
        table = reference_driver.doubles(table)
        if table.shape != (len(times), len(inst.inputs)) or np.any(np.diff(times) < 0):
            raise BuildError(f"{inst.name}: its recorded inputs are not {len(times)} rows of {len(inst.inputs)} "
                             f"values at increasing times (got {table.shape})")
    rows = np.zeros((len(record_points(n, every)), len(inst.outputs)))
    values, out = np.zeros(len(inst.inputs)), np.zeros(len(inst.outputs))
    failure = reference_driver.Failure()
    count = reference_driver.load(cache).psmc_replay(
        ctypes.byref(reference_driver.fmu(inst)), start, h, n, every, times.ctypes.data, len(times),
        reference_driver.address(table), values.ctypes.data, out.ctypes.data, rows.ctypes.data, ctypes.byref(failure))
    return rows[:count], failure


CELLS = 40_000      # the most numbers one CSV holds (about 23 characters each: under 1 MB)
MAX_ROWS = 1001     # the most rows (1000 intervals) of a CSV
MIN_ROWS = 101      # the fewest, however many columns


def experiment(component):
    """(start, stop, step, steps, every) of the reference experiment of ``component``: its whole
    DefaultExperiment at its step, a row every ``every`` steps (1, 2 or 5 times a power of ten) and
    the last, at most CELLS numbers in its widest CSV (MIN_ROWS rows at least)."""
    e = component.default_experiment
    start, step = e.start_time, e.step_size
    n = round((e.stop_time - start) / step)
    columns = 1 + max(len(component.of("output")), len(component.of("input")))
    rows = min(MAX_ROWS, max(MIN_ROWS, CELLS // columns))
    need = max(1, -(-n // (rows - 1)))
    every = min(m * 10 ** j for j in range(len(str(need)) + 1) for m in (1, 2, 5) if m * 10 ** j >= need)
    return start, start + n * step, step, n, every
