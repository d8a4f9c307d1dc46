"""Reference results inside each FMU, as FMI-LS-REF (the layered standard the Modelica
Association's Reference FMUs use) lays them out, made by the build from real runs:

    extra/org.fmi-standard.fmi-ls-ref/fmi-ls-manifest.xml   the manifest (root fmiReferences)
    extra/org.fmi-standard.fmi-ls-ref/experiments.xml       one TransientExperiment
    extra/org.fmi-standard.fmi-ls-ref/<Model>_in.csv        its inputs, recorded in the reference loop
    extra/org.fmi-standard.fmi-ls-ref/<Model>_out.csv       its outputs

The experiment is the FMU's whole DefaultExperiment at its step h, every parameter at its start
value. An FMU with inputs is fed what the spec's reference loop gives it: the loop Reference ->
PSMC -> Plant of the FMU's own family (the built-in components, or a plant spec's) runs first
(reference_runs.record_loop), and each FMU's inputs are that loop's signals: a controller's (PSMC,
SMC, PID) q, qd from the Plant and q_d ... qddd_d from the Reference, the Plant's u from the PSMC,
the Monitor's and Envelope's what `cosim.system.with_monitor` and the report's Envelope connect.
Then the FMU runs alone (reference_runs.replay) at the step h, its inputs interpolated linearly
between the rows of its _in.csv (fmpy's convention), so that a tool re-running the experiment
from these files alone gets the outputs of _out.csv.

Rows: one every ``k`` steps (the experiment's ``outputInterval`` = k h) and the last, k chosen so
that a CSV holds at most about CELLS numbers (under 1 MB): 1001 rows for the controllers and the
Plant over 1e6 steps, fewer for the Monitor's many columns. The CSVs follow fmpy's convention
(fmpy.util.write_csv and read_csv): comma separated, every name in double quotes, first column
``time``. An FMI 3 array is one column of its elements separated by spaces (row-major for a
matrix), as fmpy writes and reads it; FMI 2 gives a vector's elements columns of their own
(``"q[1]"``), and a matrix one column (its element names ``J[1,2]`` hold a comma, which fmpy's
reader splits on). Each number is the shortest text that reads back to the same double.
"""
from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np

from ..errors import BuildError
from . import reference_loop, reference_runs
from .reference_loop import Partners
from .reference_runs import experiment

FOLDER = "extra/org.fmi-standard.fmi-ls-ref"
LS_VERSION = "1.0.0-alpha.1"
LS_DESCRIPTION = "Layered Standard providing information on related files included in an FMU."
FORMAT = 3  # of the files below (3: the whole default experiment, fed by the reference loop)


def _cell(x):
    """A number, or an array's elements separated by spaces (fmpy.util.write_csv's convention)."""
    return " ".join(repr(float(e)) for e in np.ravel(x)) if np.ndim(x) else repr(float(x))


def _csv(header, rows):
    return ",".join(f'"{h}"' for h in header) + "\n" + "".join(",".join(map(_cell, row)) + "\n" for row in rows)


def _manifest(name, has_inputs):
    inputs = (f'\n  <Related type="text/csv" source="{name}_in.csv" role="experiment" '
              f'description="Inputs of the reference experiment, recorded in the reference loop"/>') if has_inputs else ""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiReferences
  xmlns:fmi-ls="http://fmi-standard.org/fmi-ls-manifest"
  fmi-ls:fmi-ls-name="org.fmi-standard.fmi-ls-ref"
  fmi-ls:fmi-ls-version="{LS_VERSION}"
  fmi-ls:fmi-ls-description="{LS_DESCRIPTION}">
  <Related type="application/x-ma-hs-experiments" source="experiments.xml" role="experiment"
    description="The reference experiment: the whole default experiment, every parameter at its start value"/>{inputs}
  <Related type="text/csv" source="{name}_out.csv" role="result" description="Outputs of the reference experiment"/>
</fmiReferences>
"""


def _experiments(name, start, stop, step, interval, has_inputs, note=""):
    stimuli = f'\n    <Stimuli source="{name}_in.csv" type="text/csv" interpolation="linear"/>' if has_inputs else ""
    fed = "its inputs interpolated linearly between the rows of the stimuli, " if has_inputs else ""
    note = ". " + escape(note, {'"': "&quot;"}) if note else ""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<Experiments xmlns="http://modelica.org/HSExperiments1/HSExperiments" name="{name}"
  description="Reference results of {name}, made by psmc build from a run of this FMU alone at the communication
  step stepSize, {fed}every parameter at its start value, the outputs read at each row's time after its inputs are set{note}">
  <TransientExperiment name="reference" startTime="{start!r}" stopTime="{stop!r}" stepSize="{step!r}"
    outputInterval="{interval!r}">{stimuli}
    <References source="{name}_out.csv" type="text/csv"/>
  </TransientExperiment>
</Experiments>
"""


def _groups(component, causality, version):
    """The CSV's columns of ``causality``: [(header name, [element indices])]. FMI 3 an array per
    column; FMI 2 a vector's elements one column each, a matrix one column of its elements."""
    elements = component.of(causality)
    index = {v.name: i for i, v in enumerate(elements)}
    out = []
    for base in dict.fromkeys(v.base for v in elements):
        array = component.array(base)
        if version == 3 or len(array[0].dims) == 2:
            out.append((base if array[0].index or version == 3 else array[0].name, [index[v.name] for v in array]))
        else:
            out += [(v.name, [index[v.name]]) for v in array]
    return out


def table(component, causality, version, times, values):
    """(header, rows) of ``values`` (rows x elements of ``causality``) at ``times``."""
    groups = _groups(component, causality, version)
    header = ["time", *(g[0] for g in groups)]
    rows = [[t, *(v[i] if len(i) > 1 else v[i[0]] for _, i in groups)] for t, v in zip(times, values)]
    return header, rows


def write(root, component, version, partners):
    """Run the unzipped FMU at ``root`` (its host binary compiled) and write the reference files;
    ``partners`` (a reference_loop.Partners) gives the reference loop's FMUs. A run that stops early
    (the FMU refuses a step, or an output becomes non-finite) ends the experiment at its last good row."""
    start, stop, step, n, every = experiment(component)
    points = reference_runs.record_points(n, every)
    times = np.array([start + k * step for k in points])
    has_inputs = bool(component.of("input"))
    signals, note = reference_loop.inputs(component, version, partners, points) if has_inputs else (None, "")
    inst = reference_runs.Instance(root, component, version, component.name, start)
    try:
        outputs, failure = reference_runs.replay(inst, start, step, n, every, times, signals, partners.cache)
    finally:
        inst.free()
    if len(outputs) == 0:
        said = f"; it logged: {inst.messages[-1]}" if inst.messages else ""
        raise BuildError(f"the reference run of {component.name} (FMI {version}) failed at its start: "
                         f"{failure.text([component.name], version, start, step)}{said}")
    if len(outputs) < len(points):
        times, stop = times[:len(outputs)], float(times[len(outputs) - 1])
        signals = signals[:len(outputs)] if signals is not None else None
        note += f" The run stopped after t = {stop!r} s (the FMU refused a step or an output became non-finite)."
    folder = Path(root) / FOLDER
    folder.mkdir(parents=True, exist_ok=True)
    name = component.name
    (folder / "fmi-ls-manifest.xml").write_text(_manifest(name, has_inputs), encoding="utf-8")
    (folder / "experiments.xml").write_text(_experiments(name, start, stop, step, every * step, has_inputs, note.strip()),
                                            encoding="utf-8")
    if has_inputs:
        (folder / f"{name}_in.csv").write_text(_csv(*table(component, "input", version, times, signals)), encoding="utf-8")
    (folder / f"{name}_out.csv").write_text(_csv(*table(component, "output", version, times, outputs)), encoding="utf-8")


__all__ = ["FOLDER", "FORMAT", "LS_VERSION", "Partners", "experiment", "table", "write"]
