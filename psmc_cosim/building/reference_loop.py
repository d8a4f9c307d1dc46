"""The reference loop that feeds the reference results (reference.py): the family of an FMU (the
built-in components, one sized to n, or a plant spec's ``<Spec><Role>``), the loop Reference ->
PSMC -> Plant of that family wired as `cosim.system.closed_loop` and `with_monitor` wire it (an
input takes the loop's output of its name, but a controller's q and qd, which take the Plant's
measured q_meas and qd_meas; the Envelope's channels are the report's), and the inputs each member
of the family gets from it (tests/test_reference_results.py checks them against psmc's master).
The loop runs once per family and FMI version (reference_runs.record_loop)
at the union of every member's rows; its recording is kept in the build cache
(``reference-loops/<key>.npz``, the key naming the three FMUs' fingerprints), so that the
family's other FMUs reuse it.
"""
from __future__ import annotations

import hashlib
import tempfile
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from filelock import FileLock

from ..errors import BuildError, ParameterError
from . import reference_runs
from .components import COMPONENTS, load
from .registry import SIZED_NAME

LOOP = ("reference", "controller", "plant")   # the loop's instances, in Gauss-Seidel order
ROLES = {"reference": "Reference", "controller": "PSMC", "plant": "Plant"}
CONTROLLERS = ("PSMC", "SMC", "PID")
MEASURED = {"q": "q_meas", "qd": "qd_meas"}   # a controller's inputs from the Plant's measured outputs
# The Envelope's channels, as the report connects them (report/measure.CHANNELS): x_i, or x_i - y_i.
ENVELOPE = {"x1": "reference.q_d", "x2": "plant.q", "x3": "controller.u", "x4": "controller.p",
            "x5": "plant.q", "y5": "reference.q_d"}
_LOCK = threading.Lock()
_RECORDINGS = {}


class LoopNotStarted(BuildError):
    """The family's loop failed at its first step (an FMU refused its start values)."""


@dataclass(frozen=True)
class Partners:
    """What the build gives the reference runs: the fingerprint of an FMU's sources
    (``fingerprint(name)``, `build.source_fingerprint`), an unzipped copy of FMU ``name`` in a new folder under ``folder`` with
    this machine's binary (``unzip(name, folder)`` returns its root) and the build cache."""
    fingerprint: Callable[[str], str]
    unzip: Callable[[str, Path], Path]
    cache: Path


def family(name):
    """{role: component name} of the family of component ``name`` (every role of COMPONENTS that
    is there), and the role of ``name`` itself."""
    m = SIZED_NAME.fullmatch(name)
    if name in COMPONENTS:
        names, role = {r: r for r in COMPONENTS}, name
    elif m and m["family"] in COMPONENTS:
        names, role = {r: f"{r}{m['n']}" for r in COMPONENTS}, m["family"]
    else:
        role = next((r for r in sorted(COMPONENTS, key=len, reverse=True) if name.endswith(r)), None)
        if role is None:
            raise BuildError(f"{name}: no reference loop (the name ends in none of {', '.join(COMPONENTS)})")
        names = {r: name[: -len(role)] + r for r in COMPONENTS}
    out = {}
    for r, n in names.items():
        try:
            load(n)
            out[r] = n
        except ParameterError:
            pass
    if any(ROLES[i] not in out for i in LOOP):
        raise BuildError(f"{name}: its reference loop needs {', '.join(names[ROLES[i]] for i in LOOP)}")
    return out, role


def columns(names):
    """The recording's columns: ``instance.output`` of every element, instances in LOOP order."""
    return [f"{i}.{v.name}" for i in LOOP for v in load(names[ROLES[i]]).of("output")]


def sources(component, role, names):
    """{input element name: the loop column feeding it} of a member ``role`` of the family ``names``."""
    outputs = {i: {v.base for v in load(names[ROLES[i]]).of("output")} for i in LOOP}
    cols = set(columns(names))
    out = {}
    for v in component.of("input"):
        suffix = v.name[len(v.base):]
        if role == "Envelope":
            column = ENVELOPE.get(v.base, "") + suffix
        elif role in CONTROLLERS and v.base in MEASURED:
            column = f"plant.{MEASURED[v.base]}{suffix}"
        else:
            column = next((f"{i}.{v.name}" for i in LOOP if v.base in outputs[i]), "")
        if column in cols:
            out[v.name] = column
    return out


def inputs(component, version, partners, points):
    """(inputs, note) of ``component`` at ``points`` (steps of its reference experiment): rows x input
    elements, the reference loop's signals (an input the loop does not feed at its start value), and
    a sentence for the experiment's description ("" unless the loop stopped early or there is none)."""
    held = np.array([[v.start for v in component.of("input")]] * len(points), dtype=np.float64)
    try:
        names, role = family(component.name)
    except BuildError as exc:
        return held, f"no reference loop ({exc}): the inputs held at their start values."
    try:
        steps, rows, ran = recording(names, version, partners)
    except LoopNotStarted as exc:   # e.g. a built-in sized family: its start values are no n-coordinate loop
        return held, f"{exc}: the inputs held at their start values."
    cols = columns(names)
    feeds = sources(component, role, names)
    at = np.searchsorted(steps, points)
    if np.any(steps[np.minimum(at, len(steps) - 1)] != points):
        raise BuildError(f"{component.name}: its reference experiment's rows are not in its family's loop recording")
    for j, v in enumerate(component.of("input")):
        if v.name in feeds:
            held[:, j] = rows[at, cols.index(feeds[v.name])]
    if ran == len(steps):
        return held, ""
    e = component.default_experiment
    return held, (f"the reference loop stopped after t = {e.start_time + int(steps[ran - 1]) * e.step_size!r} s "
                  f"(an FMU refused a step or a value became non-finite): its last values held after.")


def _points(names):
    """Every step at which a member of the family keeps a row, and (start, step, steps) of the run."""
    experiments = [reference_runs.experiment(load(n)) for n in names.values()]
    starts = {(e[0], e[2]) for e in experiments}
    if len(starts) != 1:
        raise BuildError(f"the family {', '.join(names.values())} has default experiments of different starts or steps")
    (start, step), = starts
    steps = np.unique(np.concatenate([reference_runs.record_points(e[3], e[4]) for e in experiments]))
    return start, step, steps


def recording(names, version, partners):
    """(steps, rows, ran) of the family's reference loop, from the build cache or run now: every
    output at each of ``steps``; ``ran`` rows computed, those after held (the loop stopped early)."""
    start, step, steps = _points(names)
    h = hashlib.sha256(f"{version}|{start!r}|{step!r}|{steps.tobytes().hex()}".encode())
    for i in LOOP:
        h.update(f"|{names[ROLES[i]]}={partners.fingerprint(names[ROLES[i]])}".encode())
    key = h.hexdigest()[:32]
    path = Path(partners.cache) / "reference-loops" / f"{key}.npz"
    with _LOCK:
        if key in _RECORDINGS:
            return _RECORDINGS[key]
    path.parent.mkdir(parents=True, exist_ok=True)
    with FileLock(str(path) + ".lock"):
        try:
            with np.load(path) as data:
                result = data["steps"], data["rows"], int(data["ran"])
        except (OSError, KeyError, ValueError):
            result = _run(names, version, partners, start, step, steps)
            partial = path.with_suffix(".part.npz")
            np.savez(partial, steps=result[0], rows=result[1], ran=result[2])
            partial.replace(path)
    with _LOCK:
        _RECORDINGS[key] = result
    return result


def _run(names, version, partners, start, step, steps):
    cols = columns(names)
    with tempfile.TemporaryDirectory(prefix="psmc-refloop-") as tmp:
        instances = {}
        try:
            for i in LOOP:
                component = load(names[ROLES[i]])
                root = partners.unzip(component.name, Path(tmp))
                instances[i] = reference_runs.Instance(root, component, version, i, start)
            feeds = {i: sources(load(names[ROLES[i]]), ROLES[i], names) for i in LOOP}
            wires = {i: [cols.index(feeds[i][v.name]) if v.name in feeds[i] else None for v in instances[i].inputs]
                     for i in LOOP}
            _, rows, _ = reference_runs.record_loop(instances, wires, start, step, int(steps[-1]), steps, partners.cache)
        finally:
            for inst in instances.values():
                inst.free()
    if len(rows) == 0:
        raise LoopNotStarted(f"the reference loop of {', '.join(names.values())} failed at its start")
    if len(rows) < len(steps):  # the loop stopped (an FMU refused a step, or a value became non-finite): its last row held
        rows = np.concatenate([rows, np.repeat(rows[-1:], len(steps) - len(rows), axis=0)])
    return steps, rows, len(rows)
