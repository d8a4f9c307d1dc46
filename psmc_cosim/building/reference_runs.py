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



def refs(component, causality, version):
    """(value references, elements) of one get or set of every ``causality`` variable: FMI 2 every
    element's reference, FMI 3 every array's first element's (its elements follow it)."""
    elements = component.of(causality)
    firsts = elements if version == 2 else [v for v in elements if not any(i != 1 for i in v.index)]
    return (ctypes.c_uint32 * len(firsts))(*(v.vr for v in firsts)), elements


_VP, _SZ, _D = ctypes.c_void_p, ctypes.c_size_t, ctypes.c_double


def _raw(dll, name, *argtypes):
    """FMI function ``name`` of the library fmpy loaded, through a prototype of plain addresses (no conversions)."""
    return ctypes.CFUNCTYPE(ctypes.c_int, *argtypes)(ctypes.cast(getattr(dll, name), ctypes.c_void_p).value)


class Instance:
    """One FMU instance through its FMI functions (loaded by fmpy): get its outputs, set its inputs,
    step. ``get``, ``set`` take a ctypes buffer; ``raw_set(address)`` the address of the values."""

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
        f.instantiate()
        if version == 2:
            f.setupExperiment(startTime=start)
            f.enterInitializationMode()
        else:
            f.enterInitializationMode(startTime=start)
        f.exitInitializationMode()
        fmi2 = version == 2
        io = (_VP, _VP, _SZ, _VP) if fmi2 else (_VP, _VP, _SZ, _VP, _SZ)
        self.c = f.component if isinstance(f.component, int) else f.component.value
        self.getter = _raw(f.dll, "fmi2GetReal" if fmi2 else "fmi3GetFloat64", *io)
        self.setter = _raw(f.dll, "fmi2SetReal" if fmi2 else "fmi3SetFloat64", *io)
        self._flags = (ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double())
        self.do = _raw(f.dll, "fmi2DoStep", _VP, _D, _D, ctypes.c_int) if fmi2 else \
            _raw(f.dll, "fmi3DoStep", _VP, _D, _D, ctypes.c_bool, _VP, _VP, _VP, _VP)
        self.step_tail = (1,) if fmi2 else (True, *(ctypes.addressof(x) for x in self._flags))
        self.get_args = (self.c, ctypes.addressof(self.out_vr), len(self.out_vr))
        self.set_args = (self.c, ctypes.addressof(self.in_vr), len(self.in_vr))
        self.get_tail = () if fmi2 else (len(self.outputs),)
        self.set_tail = () if fmi2 else (len(self.inputs),)

    def get(self, buf):
        return self.getter(*self.get_args, ctypes.addressof(buf), *self.get_tail)

    def set(self, buf):
        return self.raw_set(ctypes.addressof(buf))

    def raw_set(self, address):
        return self.setter(*self.set_args, address, *self.set_tail)

    def step(self, t, h):
        return self.do(self.c, t, h, *self.step_tail)

    def free(self):
        """Terminate (its status ignored: after a failed call the instance may refuse) and free the instance."""
        getattr(self.fmu.dll, f"fmi{self.version}Terminate")(ctypes.c_void_p(self.c))
        self.fmu.freeInstance()


def record_points(n, every):
    """The steps k whose row is kept: every ``every``-th and the last."""
    return [*range(0, n, every), n]


def record_loop(instances, wires, start, h, n, keep):
    """Run ``instances`` ({name: Instance}, in Gauss-Seidel order) for ``n`` steps of ``h``;
    ``wires`` {name: [column of the row of outputs feeding each of its inputs, None: its start value]}.
    Returns (times, rows): every output of every instance (in instance order) at the steps ``keep``,
    up to the first of them after an FMI call failed or where an output is not finite (excluded).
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

    def call(inst, buf):  # a get of the instance's outputs into ``buf``: (function, its arguments)
        return inst.getter, (*inst.get_args, ctypes.addressof(buf), *inst.get_tail)

    first = [call(*order[j][:2]) for j in sorted(backward)]
    visits = [(call(inst, buf), feed and (*feed[1:], inst.setter, (*inst.set_args, ctypes.addressof(feed[0]), *inst.set_tail)))
              for inst, buf, feed in order]
    steps = [(inst.do, inst.c, inst.step_tail) for inst, _, _ in order]
    keep = {int(k) for k in keep}
    times, rows = [], []
    for k in range(n + 1):
        t = start + k * h
        status = 0
        for f, args in first:
            status |= f(*args)
        for (f, args), feed in visits:
            if feed:
                in_np, connected, cols, f_set, set_args = feed
                in_np[connected] = row_np[cols]
                status |= f_set(*set_args)
            status |= f(*args)
        if k in keep:
            if status > 1 or not np.isfinite(row_np).all():
                break
            times.append(t)
            rows.append(row_np.copy())
        if k < n:
            for do, c, tail in steps:
                status |= do(c, t, h, *tail)
    return np.array(times), np.array(rows)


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
    (rows x inputs; None: no inputs). Returns its outputs (rows x outputs) at `record_points`, up to
    the first after an FMI call failed or where an output is not finite (excluded)."""
    out = (ctypes.c_double * len(inst.outputs))()
    out_np = np.frombuffer(out, dtype=np.float64)
    rows, block = [], 4096
    do, c, tail, raw_set = inst.do, inst.c, inst.step_tail, inst.raw_set
    for b in range(0, n + 1, block):
        e = min(b + block, n + 1)
        values = np.ascontiguousarray(_interpolated(times, table, start + np.arange(b, e) * h)) \
            if table is not None else None
        base, stride = (values.ctypes.data, 8 * values.shape[1]) if values is not None else (0, 0)
        status = 0
        for k in range(b, e):
            t = start + k * h
            if values is not None:
                status |= raw_set(base + (k - b) * stride)
            if k % every == 0 or k == n:
                status |= inst.get(out)
                if status > 1 or not np.isfinite(out_np).all():
                    return np.array(rows)
                rows.append(out_np.copy())
            if k < n:
                status |= do(c, t, h, *tail)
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
