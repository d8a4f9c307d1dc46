"""The runs behind the reference results (reference.py), on the FMUs unzipped with this machine's
binary, each at the start values of every parameter:

* `record_loop`: the spec's reference loop, Reference -> PSMC -> Plant (cosim.system.closed_loop's
  wiring) under a Gauss-Seidel master at the default experiment's step h: at each t_k = start + k h
  each instance in turn gets its inputs from the newest outputs, its outputs are read, and every
  ``every``-th row of all outputs (and the last) is kept; then every instance steps by h.
* `replay`: one FMU alone at the same step, fed by recorded inputs interpolated linearly in time
  between the rows (fmpy's convention for continuous inputs: w0 = (t1 - t)/(t1 - t0),
  x = w0 x0 + (1 - w0) x1; the first row before it), its outputs read after the inputs at t_k are
  set, at the rows' times.

Neither uses psmc's own master (cosim.master): the tests compare the two.
"""
from __future__ import annotations

import ctypes

import numpy as np

from ..errors import BuildError


def refs(component, causality, version):
    """(value references, elements) of one get or set of every ``causality`` variable: FMI 2 every
    element's reference, FMI 3 every array's first element's (its elements follow it)."""
    elements = component.of(causality)
    firsts = elements if version == 2 else [v for v in elements if not any(i != 1 for i in v.index)]
    return (ctypes.c_uint32 * len(firsts))(*(v.vr for v in firsts)), elements


class Instance:
    """One FMU instance through fmpy's ctypes functions: get its outputs, set its inputs, step."""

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
        self.fmu.instantiate()
        if version == 2:
            self.fmu.setupExperiment(startTime=start)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=start)
        self.fmu.exitInitializationMode()
        f = self.fmu
        self.c = f.component
        self._get = f.fmi2GetReal if version == 2 else f.fmi3GetFloat64
        self._set = f.fmi2SetReal if version == 2 else f.fmi3SetFloat64
        self._do = f.fmi2DoStep if version == 2 else f.fmi3DoStep
        self._flags = () if version == 2 else tuple(ctypes.byref(x) for x in (ctypes.c_bool(), ctypes.c_bool(),
                                                                               ctypes.c_bool(), ctypes.c_double()))

    def get(self, buf):
        n = len(self.out_vr)
        return self._get(self.c, self.out_vr, n, buf) if self.version == 2 else \
            self._get(self.c, self.out_vr, n, buf, len(buf))

    def set(self, buf):
        n = len(self.in_vr)
        return self._set(self.c, self.in_vr, n, buf) if self.version == 2 else \
            self._set(self.c, self.in_vr, n, buf, len(buf))

    def step(self, t, h):
        return self._do(self.c, t, h, 1, *self._flags)

    def free(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def record_points(n, every):
    """The steps k whose row is kept: every ``every``-th and the last."""
    return [*range(0, n, every), n]


def record_loop(instances, wires, start, h, n, keep):
    """Run ``instances`` ({name: Instance}, in Gauss-Seidel order) for ``n`` steps of ``h``;
    ``wires`` {name: [column of the row of outputs feeding each of its inputs, None: its start value]}.
    Returns (times, rows): every output of every instance (in instance order) at the steps ``keep``.
    An instance's outputs are read after its inputs are set; those an earlier instance reads (the
    Plant's q, qd) also before, at the start of the exchange."""
    names = list(instances)
    widths = [len(instances[i].outputs) for i in names]
    offsets = np.cumsum([0, *widths]).tolist()
    row = (ctypes.c_double * offsets[-1])()
    row_np = np.frombuffer(row, dtype=np.float64)
    owner = np.repeat(np.arange(len(names)), widths)
    order, backward = [], set()
    for j, i in enumerate(names):
        cols = wires.get(i, [])
        feed = None
        if instances[i].inputs:
            values = np.array([v.start for v in instances[i].inputs], dtype=np.float64)
            inbuf = (ctypes.c_double * len(values))(*values)
            connected = np.array([m for m, c in enumerate(cols) if c is not None], dtype=np.intp)
            feed = (inbuf, np.frombuffer(inbuf, dtype=np.float64), connected,
                    np.array([c for c in cols if c is not None], dtype=np.intp))
            backward |= {int(owner[c]) for c in cols if c is not None and owner[c] >= j}
        order.append((instances[i], (ctypes.c_double * widths[j]).from_buffer(row, 8 * offsets[j]), feed))
    first = [order[j][:2] for j in sorted(backward)]
    keep = {int(k) for k in keep}
    times, rows = [], []
    for k in range(n + 1):
        t = start + k * h
        for inst, buf in first:
            _check(inst.get(buf), inst, "get", t)
        for inst, buf, feed in order:
            if feed is not None:
                inbuf, in_np, connected, cols = feed
                in_np[connected] = row_np[cols]
                _check(inst.set(inbuf), inst, "set", t)
            _check(inst.get(buf), inst, "get", t)
        if k in keep:
            times.append(t)
            rows.append(row_np.copy())
        if k == n:
            break
        for inst, _, _ in order:
            _check(inst.step(t, h), inst, "doStep", t)
    return np.array(times), np.array(rows)


def _check(status, inst, call, t):
    if status > 1:
        raise BuildError(f"the reference run of {inst.name}: {call} failed at t = {t:.6g} s (status {status})")


def inputs_at(times, table, t):
    """The inputs at time ``t`` (fmpy's interpolation, see the module's docstring)."""
    i0 = int(np.searchsorted(times, t))
    if i0 == 0:
        return table[0]
    if i0 == len(times):
        return table[-1]
    t0, t1 = times[i0 - 1], times[i0]
    w0 = (t1 - t) / (t1 - t0)
    return w0 * table[i0 - 1] + (1 - w0) * table[i0]


def replay(inst, start, h, n, every, times, table):
    """Run ``inst`` alone for ``n`` steps of ``h``, its inputs `inputs_at` ``times`` of ``table``
    (rows x inputs; None: no inputs). Returns its outputs (rows x outputs) at `record_points`."""
    out = (ctypes.c_double * len(inst.outputs))()
    out_np = np.frombuffer(out, dtype=np.float64)
    inbuf = (ctypes.c_double * len(inst.inputs))()
    in_np = np.frombuffer(inbuf, dtype=np.float64)
    keep = set(record_points(n, every))
    rows = []
    ks = np.arange(n + 1)
    ts = start + ks * h
    block = 4096
    for b in range(0, n + 1, block):
        values = _interpolated(times, table, ts[b:b + block]) if table is not None else None
        for j, k in enumerate(range(b, min(b + block, n + 1))):
            t = ts[k]
            if values is not None:
                in_np[:] = values[j]
                _check(inst.set(inbuf), inst, "set", t)
            if k in keep:
                _check(inst.get(out), inst, "get", t)
                rows.append(out_np.copy())
            if k < n:
                _check(inst.step(float(t), h), inst, "doStep", t)
    return np.array(rows)


def _interpolated(times, table, ts):
    """`inputs_at` of every time of ``ts`` at once (the same operations, element by element)."""
    i0 = np.searchsorted(times, ts)
    lo, hi = np.clip(i0 - 1, 0, len(times) - 1), np.clip(i0, 0, len(times) - 1)
    t0, t1 = times[lo], times[hi]
    inside = (i0 > 0) & (i0 < len(times))
    w0 = np.where(inside, (t1 - ts) / np.where(inside, t1 - t0, 1.0), 0.0)
    values = w0[:, None] * table[lo] + (1 - w0)[:, None] * table[hi]
    values[i0 == 0] = table[0]
    values[i0 == len(times)] = table[-1]
    return values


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
