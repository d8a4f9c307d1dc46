r"""Fixed-step co-simulation master on fmpy's FMU2Slave / FMU3Slave.

At each communication point $t_k = t_0 + k h$:

* Gauss–Seidel (default): the instances are visited in the System's order (reference -> controller -> plant);
  each gets its inputs from the newest outputs of the others, then its outputs are read. So the controller's
  u on $[t_k, t_k + h)$ is computed from the plant output at $t_k$.
* Jacobi: every output is read first, then every input is set; a direct-feedthrough output therefore reaches
  its consumer one step late.

Then every instance steps from $t_k$ to $t_k + h$. The recorded row at $t_k$ holds each instance's outputs after
the exchange at $t_k$ (with the Jacobi master, the controller's recorded u is the one its new inputs give, not
the one-step-old u the plant received), which is also what fmpy's container FMU reports. The loop calls the
FMI functions that fmpy loaded, with ctypes buffers preallocated once.
"""
from __future__ import annotations

import ctypes
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..building.build import ensure_fmu
from ..errors import DivergenceError, ParameterError, RunInterrupted, RunStopped, check_number
from . import exchange, wiring
from .results import FrameSink, bytes_per_row, open_sink
from .slave import FMUError, Slave

if TYPE_CHECKING:
    import pandas as pd
    from .exchange import Options
    from .system import System

MASTERS = ("gauss-seidel", "jacobi")
"""The master algorithms: Gauss-Seidel (instance by instance, inputs set, then outputs read) or Jacobi (all outputs, then all inputs)."""
MAX_STEPS = 10**9        # communication steps of one run (about an hour of the master at 4 us a step)
"""The most communication steps one run may take."""
CHUNK_ROWS = 4096        # rows handed to a file sink at a time
"""The rows handed to a file sink at a time by `simulate_to_file`."""


@dataclass
class _Port:
    """One instance in the loop: its slave, its outputs (a view into the shared row) and its inputs as runs of sources."""
    name: str
    slave: Slave
    offset: int           # first column of its outputs in the row
    out_vr: ctypes.Array  # FMI 3: an output array's first element's only
    out_buf: ctypes.Array
    runs: list            # wiring.Run: the set calls of its inputs
    sources: set          # indices of the ports it reads
    stepper: object = None  # exchange.Stepper: a Model Exchange plant's doStep


def _row_layout(system, outputs):
    """Order of the instances' outputs in the shared row. Any order is correct; this one puts the sources of
    the instance with the most inputs side by side, those whose used outputs end their block first, so that
    its inputs are one contiguous run (one set call instead of several)."""
    names = list(system.instances)
    used = {}
    for src, dst in system.connections:
        used.setdefault(dst.partition(".")[0], {}).setdefault(src.partition(".")[0], set()).add(
            outputs[src.partition(".")[0]].index(src.partition(".")[2]))
    if not used:
        return names
    consumer = max(used, key=lambda inst: len(used[inst]))
    sources = sorted(used[consumer], key=lambda src: (max(used[consumer][src]) != len(outputs[src]) - 1, src))
    return [n for n in names if n not in sources] + sources


def _open_ports(system, fmi_version, fmu_dir, start, plant=None):
    names = list(system.instances)
    outputs = {inst: [v.name for v in system.component(inst).of("output")] for inst in names}
    layout = _row_layout(system, outputs)
    offsets = dict(zip(layout, np.cumsum([0] + [len(outputs[i]) for i in layout]).tolist()))
    row = (ctypes.c_double * sum(len(o) for o in outputs.values()))()
    ports = []
    try:
        for inst in names:
            comp = system.component(inst)
            me = plant is not None and inst == "plant"
            slave = Slave(ensure_fmu(comp.name, fmi_version, fmu_dir), inst, start, "me" if me else "cs")
            mine = [(src.partition(".")[0], src.partition(".")[2], dst.partition(".")[2])
                    for src, dst in system.connections if dst.partition(".")[0] == inst]
            wires = sorted(((offsets[s] + outputs[s].index(out), comp.variable(name)) for s, out, name in mine),
                           key=lambda w: (w[0], w[1].vr))
            out_vr, n_out = wiring.output_refs(comp, fmi_version)
            ports.append(_Port(
                name=inst, slave=slave, offset=offsets[inst], out_vr=out_vr,
                out_buf=(ctypes.c_double * n_out).from_buffer(row, 8 * offsets[inst]),
                runs=wiring.input_runs(comp, wires, row, fmi_version),
                sources={names.index(s) for s, _, _ in mine}))
            params = system.changed().get(inst, {})   # the rest are the FMU's start values
            slave.set_parameters(comp, params)
            if me:
                n_sub = params.get("n_sub", comp.variable("n_sub").start)
                ports[-1].stepper = exchange.Stepper(slave, comp, n_sub, plant)
        for port in ports:
            port.slave.initialize(start)
        for port in ports:
            port.slave.call("exitInitializationMode")
            if port.stepper:
                port.stepper.start(start)
    except BaseException:
        for port in ports:
            port.slave.free()
        raise
    return ports, row


def _check_run(stop, step, start, fmi_version, master, record_every):
    """The run's arguments checked; returns (stop, step, start, number of steps)."""
    step = check_number("step", step, minimum=0.0)
    stop, start = check_number("stop", stop), check_number("start", start)
    if stop <= start:
        raise ParameterError(f"stop must be > start ({start}), got {stop}")
    if fmi_version not in (2, 3):
        raise ParameterError(f"fmi version must be 2 or 3, got {fmi_version!r}")
    if master not in MASTERS:
        raise ParameterError(f"master must be one of {', '.join(MASTERS)}, got {master!r}")
    if isinstance(record_every, bool) or not (isinstance(record_every, int) and record_every >= 1):
        raise ParameterError(f"record_every must be an integer >= 1, got {record_every!r}")
    steps = (stop - start) / step
    if steps > MAX_STEPS:
        raise ParameterError(f"(stop - start) / step = {steps:.3g} steps, more than the limit {MAX_STEPS:.0e}: "
                             f"lower stop (--stop) or raise step (--step)")
    whole = int(round(steps))
    if whole < 1 or abs(start + whole * step - stop) > 1e-9 * max(1.0, abs(stop)):
        raise ParameterError(f"stop - start = {stop - start} must be a whole number (>= 1) of steps {step}")
    return stop, step, start, whole


def recorded_rows(n: int, record_every: int) -> int:
    """Rows a run records: every ``record_every``-th point and the last one.

    Args:
        n: The run's communication steps.
        record_every: One step recorded in this many.

    Returns:
        The number of rows.
    """
    return n // record_every + 1 + (1 if n % record_every else 0)


def check_recording(n_bytes, available, where):
    """Raise ParameterError when a recording of ``n_bytes`` cannot fit in ``available`` bytes."""
    if n_bytes > available:
        raise ParameterError(f"the recording needs about {n_bytes / 1e9:.3g} GB, more than the {available / 1e9:.3g} GB "
                             f"{where}: lower stop (--stop), or raise step (--step) or record_every (--record-every)")


def available_memory() -> int | None:
    """Memory available to a new allocation.

    Returns:
        Bytes (``MemAvailable``), or None if unknown.
    """
    try:
        with open("/proc/meminfo") as f:
            return next(int(line.split()[1]) * 1024 for line in f if line.startswith("MemAvailable:"))
    except (OSError, StopIteration, ValueError):
        return None


def simulate(system: System, stop: float, step: float, fmi_version: int = 3, master: str = "gauss-seidel",
             record_every: int = 1, q_limit: float = 1e3, start: float = 0.0, fmu_dir: str | Path | None = None,
             plant: Options | None = None) -> pd.DataFrame:
    r"""Co-simulate ``system`` from ``start`` to ``stop`` with communication step ``step``.

    Raises DivergenceError (with the DataFrame of what ran) when a recorded value becomes non-finite or $\lvert q \rvert$
    exceeds ``q_limit``, RunInterrupted (the same) on KeyboardInterrupt, ParameterError on a bad argument or a
    recording that cannot fit in memory (refused before the run).

    Args:
        system: the `System` to run (its instances and connections).
        stop: the end time [s]; ``stop - start`` is a whole number of steps.
        step: the communication step $h$ [s], > 0.
        fmi_version: 2 or 3, the FMI version of the FMUs run.
        master: one of `MASTERS`, the order of the get/set calls within a step.
        record_every: record one communication step in this many (an integer $\ge 1$).
        q_limit: the run diverges when $|q|$ of the plant exceeds this.
        start: the start time [s].
        fmu_dir: the folder the FMUs are built into (None: the default build folder).
        plant: `exchange.options(...)` to run the Plant as Model Exchange; None runs it as Co-Simulation.

    Returns:
        A DataFrame indexed by ``time``: a column ``instance.output`` per output, a row every ``record_every`` steps and the last.
    """
    stop, step, start, n = _check_run(stop, step, start, fmi_version, master, record_every)
    rows = recorded_rows(n, record_every)
    memory = available_memory()
    if memory is not None:
        check_recording(2 * rows * (len(system.outputs()) + 1) * 8, memory, "of memory available")
    sink = FrameSink(system.outputs())
    _simulate_into(sink, system, start, step, n, fmi_version, master, record_every, q_limit, fmu_dir, rows, plant)
    return sink.result()


def check_file_run(system, path, stop, step, fmi_version=3, master="gauss-seidel", record_every=1, start=0.0):
    """Check a run writing to ``path`` before it starts (its arguments; the rows fit the folder): (stop, step, start, steps)."""
    stop, step, start, n = _check_run(stop, step, start, fmi_version, master, record_every)
    folder = next(p for p in Path(path).resolve().parents if p.exists())
    size = recorded_rows(n, record_every) * bytes_per_row(path, len(system.outputs()))
    check_recording(size, shutil.disk_usage(folder).free, f"free in {folder}")
    return stop, step, start, n


def simulate_to_file(system: System, path: str | Path, stop: float, step: float, fmi_version: int = 3,
                     master: str = "gauss-seidel", record_every: int = 1, q_limit: float = 1e3, start: float = 0.0,
                     fmu_dir: str | Path | None = None, plant: Options | None = None) -> int:
    r"""Like `simulate`, but the rows stream to ``path`` in chunks of CHUNK_ROWS as the run goes: memory does not grow
    with the run. On divergence or interruption the file holds every row computed so far; free space is checked first.

    Args:
        system: the `System` to run.
        path: the result file (CSV, or Parquet by its ``.parquet`` name); its folder is created.
        stop: the end time [s]; ``stop - start`` is a whole number of steps.
        step: the communication step $h$ [s], > 0.
        fmi_version: 2 or 3, the FMI version of the FMUs run.
        master: one of `MASTERS`, the order of the get/set calls within a step.
        record_every: record one communication step in this many (an integer $\ge 1$).
        q_limit: the run diverges when $|q|$ of the plant exceeds this.
        start: the start time [s].
        fmu_dir: the folder the FMUs are built into (None: the default build folder).
        plant: `exchange.options(...)` to run the Plant as Model Exchange; None runs it as Co-Simulation.

    Returns:
        The number of rows written to ``path``.
    """
    stop, step, start, n = check_file_run(system, path, stop, step, fmi_version, master, record_every, start)
    rows, columns = recorded_rows(n, record_every), system.outputs()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    sink = open_sink(path, columns)
    try:
        _simulate_into(sink, system, start, step, n, fmi_version, master, record_every, q_limit, fmu_dir,
                       min(rows, CHUNK_ROWS), plant)
    except RunStopped as exc:
        exc.rows, exc.path = sink.rows, path
        raise
    finally:
        sink.close()
    return sink.rows


def _simulate_into(sink, system, start, step, n, fmi_version, master, record_every, q_limit, fmu_dir, cap, plant=None):
    ports, row = _open_ports(system, fmi_version, fmu_dir, start, plant)
    try:
        _run(ports, row, system, start, step, n, master, record_every, q_limit, sink, cap)
    finally:
        for port in ports:
            port.slave.free()


def _exchange_ops(ports, master, fmi2, recording, row_view):
    """The FMI calls of one exchange at t_k, in order: (function, arguments, port)."""
    def get(p):
        n = len(p.out_vr)
        return (p.slave.raw("fmi2GetReal" if fmi2 else "fmi3GetFloat64"),
                (p.c, p.out_vr, n, p.out_buf) if fmi2 else (p.c, p.out_vr, n, p.out_buf, len(p.out_buf)), p)

    def sets(p):
        f = p.slave.raw("fmi2SetReal" if fmi2 else "fmi3SetFloat64")
        ops = []
        for r in p.runs:
            if r.gather is not None:
                buffer, index, source = r.gather
                ops.append((wiring.gather, (buffer, index, row_view, source), p))
            ops.append((f, (p.c, r.vr, len(r.vr), r.buf) if fmi2 else (p.c, r.vr, len(r.vr), r.buf, r.n_values), p))
        return ops

    if master == "jacobi":  # every output first, then every input; a recorded row is read after the sets
        ops = [get(p) for p in ports] + [op for p in ports for op in sets(p)]
        return ops + [get(p) for p in ports] if recording else ops
    # Gauss-Seidel: outputs that feed an earlier instance (the plant's q, qd) are read first, at t_k; then each
    # instance in order gets its inputs, then its outputs are read if a later instance needs them or the row is recorded.
    index = {p.name: i for i, p in enumerate(ports)}
    backward = sorted({s for p in ports for s in p.sources if s > index[p.name]})
    needed_later = {s for p in ports for s in p.sources if s < index[p.name]}
    ops = [get(ports[i]) for i in backward]
    for i, p in enumerate(ports):
        ops += sets(p)
        if recording or i in needed_later:
            ops.append(get(p))
    return ops


def _compile_loop(record_ops, plain_ops, steps, q_cols=()):
    """Generate the stepping loop (once per run) as straight-line code: one ctypes call per FMI call, every function
    and argument bound as a local, statuses OR-ed (any status > 1, i.e. Discard, Error or Fatal, sets a bit above 1),
    and |row[c]| <= q_limit checked for every column c of ``q_cols`` (the plant's q, each element of an n-DOF q)."""
    env, names = {}, {}

    def call(op):
        f, args, _ = op
        key = id(op)
        if key not in names:
            i = len(names)
            names[key] = f"F{i}(" + ", ".join(f"A{i}_{j}" for j in range(len(args))) + ")"
            env[f"F{i}"] = f
            env.update({f"A{i}_{j}": a for j, a in enumerate(args)})
        return names[key]

    rec_calls = " | ".join(call(op) for op in record_ops)
    plain_calls = " | ".join(call(op) for op in plain_ops)
    step_calls = " | ".join(call(op) for op in steps)
    limit_check = " or ".join(f"not (-q_limit <= row[{c}] <= q_limit)" for c in q_cols) or "False"
    src = f"""
def loop(k0, cap, n, start, step, record_every, rec, times, row, row_view, t_c, q_limit,
         {", ".join(f"{k}={k}" for k in env)}):
    r, k = 0, k0
    try:
        for k in range(k0, n + 1):
            t = start + k * step
            if k % record_every == 0 or k == n:
                if r == cap:
                    return r, k, t, "full"
                if ({rec_calls}) > 1:
                    return r, k, t, "exchange"
                rec[r] = row_view
                times[r] = t
                r += 1
            elif ({plain_calls}) > 1:
                return r, k, t, "exchange"
            if {limit_check}:
                return r, k, t, "limit"
            if k == n:
                return r, k, t, None
            t_c.value = t
            if ({step_calls}) > 1:
                return r, k, t, "step"
    except KeyboardInterrupt:
        return r, k, start + k * step, "interrupted"
"""
    namespace = dict(env)
    exec(compile(src, "<psmc master loop>", "exec"), namespace)
    return namespace["loop"]


def _run(ports, row, system, start, step, n, master, record_every, q_limit, sink, cap):
    """Step the loop, handing every ``cap`` recorded rows to ``sink``; raise on failure."""
    fmi2 = ports[0].slave.version == 2
    for p in ports:
        p.c = ctypes.c_void_p(p.slave.fmu.component)
    # the row is in layout order; the result's columns are in the System's order
    by_offset = sorted(ports, key=lambda p: p.offset)
    layout_columns = [f"{p.name}.{v.name}" for p in by_offset for v in system.component(p.name).of("output")]
    columns = system.outputs()
    perm = np.array([layout_columns.index(c) for c in columns])
    rec, times = np.empty((cap, len(columns))), np.empty(cap)
    q_cols = [i for i, c in enumerate(layout_columns) if c == "plant.q" or c.startswith("plant.q[")]

    t_c, h_c = ctypes.c_double(start), ctypes.c_double(step)
    flags = [ctypes.c_bool() for _ in range(3)]
    last = ctypes.c_double()
    extra = () if fmi2 else tuple(ctypes.byref(x) for x in (*flags, last))
    steps = [(p.stepper, (t_c, h_c), p) if p.stepper else
             (p.slave.raw("fmi2DoStep" if fmi2 else "fmi3DoStep"), (p.c, t_c, h_c, 1, *extra), p) for p in ports]
    row_view, k, t, status = np.frombuffer(row, dtype=np.float64), 0, start, "full"
    loop = _compile_loop(_exchange_ops(ports, master, fmi2, True, row_view),
                         _exchange_ops(ports, master, fmi2, False, row_view), steps, q_cols)
    try:
        while status == "full":
            r, k, t, status = loop(k, cap, n, start, step, record_every, rec, times, row, row_view, t_c, q_limit)
            _flush(sink, rec[:r, perm], times[:r], columns)
    except KeyboardInterrupt:  # while a chunk was handed over: the loop itself returns "interrupted"
        status = "interrupted"
    if status is not None:
        out = next(((layout_columns[c], row[c]) for c in q_cols if not -q_limit <= row[c] <= q_limit), None)
        _fail(status, sink, ports, t, out, q_limit)


def _flush(sink, chunk, times, columns):
    """Hand the rows to the sink up to the first non-finite one, which ends the run."""
    finite = np.isfinite(chunk).all(axis=1)
    if finite.all():
        sink.write(times, chunk)
        return
    bad = int(np.argmin(finite))
    sink.write(times[:bad], chunk[:bad])
    column = columns[int(np.argmin(np.isfinite(chunk[bad])))]
    _diverged(sink, times[bad], f"{column} became non-finite")


def _fail(status, sink, ports, t, q, q_limit):
    detail = "; ".join(f"{p.name}: {p.slave.messages[-1]}" for p in ports if p.slave.messages)
    if status == "interrupted":
        raise RunInterrupted(f"interrupted at t = {t:.6g} s", time=t, where="interrupt", result=sink.result())
    if status == "limit":
        _diverged(sink, t, f"{q[0]} = {q[1]:.6g} left [-{q_limit:g}, {q_limit:g}]")
    if status == "step":
        _diverged(sink, t, f"doStep failed: {detail or 'no message from the FMUs'}")
    raise FMUError(f"an FMI call failed at t = {t:.6g}: {detail or 'no message from the FMUs'}")


def _diverged(sink, t, where):
    raise DivergenceError(f"run diverged at t = {t:.6g} s: {where}", time=t, where=where, result=sink.result())
