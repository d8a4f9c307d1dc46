"""Reference results inside each FMU, as FMI-LS-REF (the layered standard the Modelica
Association's Reference FMUs use) lays them out, made by the build from a real run:

    extra/org.fmi-standard.fmi-ls-ref/fmi-ls-manifest.xml   the manifest (root fmiReferences)
    extra/org.fmi-standard.fmi-ls-ref/experiments.xml       one MA-HS TransientExperiment
    extra/org.fmi-standard.fmi-ls-ref/<Model>_in.csv        its inputs (the start values, held)
    extra/org.fmi-standard.fmi-ls-ref/<Model>_out.csv       its outputs at every step

The run is the DefaultExperiment's first REFERENCE_STEPS communication steps (0.01 s at the
default 1e-5 s step: the whole 10 s experiment, a million steps, would make every build slow),
co-simulation, every input at its start value, every parameter at its start value, driven by
fmpy from the binary just compiled for this machine: a smoke test, and the manifest says so
(role ``experiment/smoke-test``). The CSVs follow fmpy's convention (fmpy.util.write_csv and
read_csv): comma separated, every name in double quotes, first column ``time``, one row per
communication point t_k = start + k h (the outputs at t_k before the step from t_k). An array's
elements are written as fmpy writes an FMI 3 array: one column named by the array, its elements
separated by spaces (row-major for a matrix); FMI 2 gives a vector's elements columns of their
own (``"q[1]"``), and a matrix one column (its element names ``J[1,2]`` hold a comma, which
fmpy's reader splits on). Each number is the shortest text that reads back to the same double.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

FOLDER = "extra/org.fmi-standard.fmi-ls-ref"
REFERENCE_STEPS = 1000
LS_VERSION = "1.0.0-alpha.1"
LS_DESCRIPTION = "Layered Standard providing information on related files included in an FMU."


def experiment(component):
    """(start, stop, step) of the reference run of ``component``."""
    e = component.default_experiment
    start, step = e.start_time, e.step_size
    steps = min(REFERENCE_STEPS, round((e.stop_time - start) / step))
    return start, start + steps * step, step


FORMAT = 2  # of the files below (2: quoted names, FMI 3 arrays as their elements, a smoke test's role)


def _cell(x):
    """A number, or an array's elements separated by spaces (fmpy.util.write_csv's convention)."""
    return " ".join(repr(float(e)) for e in np.ravel(x)) if np.ndim(x) else repr(float(x))


def _csv(header, rows):
    return ",".join(f'"{h}"' for h in header) + "\n" + "".join(",".join(map(_cell, row)) + "\n" for row in rows)


def _manifest(name):
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiReferences
  xmlns:fmi-ls="http://fmi-standard.org/fmi-ls-manifest"
  fmi-ls:fmi-ls-name="org.fmi-standard.fmi-ls-ref"
  fmi-ls:fmi-ls-version="{LS_VERSION}"
  fmi-ls:fmi-ls-description="{LS_DESCRIPTION}">
  <Related type="application/x-ma-hs-experiments" source="experiments.xml" role="experiment/smoke-test"
    description="The reference run: the default experiment's first steps, inputs and parameters at their start values"/>
  <Related type="text/csv" source="{name}_out.csv" role="result" description="Outputs of the reference run"/>
</fmiReferences>
"""


def _experiments(name, start, stop, step, has_inputs):
    stimuli = f'\n    <Stimuli source="{name}_in.csv" type="text/csv"/>' if has_inputs else ""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<Experiments xmlns="http://modelica.org/HSExperiments1/HSExperiments" name="{name}"
  description="Reference results of {name}, made by psmc build from a run of this FMU">
  <TransientExperiment name="reference" startTime="{start!r}" stopTime="{stop!r}" stepSize="{step!r}">{stimuli}
    <References source="{name}_out.csv" type="text/csv"/>
  </TransientExperiment>
</Experiments>
"""


def _columns(result, component, version):
    """(header, rows) of fmpy's result. An FMI 3 array is one column of its elements (fmpy's
    convention); in FMI 2 a vector's elements are columns of their own and a matrix, whose element
    names hold a comma that the CSV's header cannot, one column of its elements named by the matrix."""
    outputs = component.of("output")
    bases = list(dict.fromkeys(v.base for v in outputs))
    if version == 3:
        return ["time", *bases], [[r["time"], *(r[b] for b in bases)] for r in result]
    groups = [[v.name for v in component.array(b)] if len(component.array(b)[0].dims) == 2 else [v.name]
              for b in bases for v in (component.array(b)[:1] if len(component.array(b)[0].dims) == 2
                                       else component.array(b))]
    header = ["time", *(g[0].partition("[")[0] if len(g) > 1 else g[0] for g in groups)]
    rows = [[r["time"], *(np.array([r[n] for n in g]) if len(g) > 1 else r[g[0]] for g in groups)] for r in result]
    return header, rows


def _held(component, version, start, stop):
    """(header, rows) of the inputs held at their start values from ``start`` to ``stop``: FMI 2 every
    element, FMI 3 every array as one column of its elements (as the outputs, `_columns`)."""
    inputs = component.of("input")
    if version == 2:
        held = [v.start for v in inputs]
        return ["time", *(v.name for v in inputs)], [[start, *held], [stop, *held]]
    bases = list(dict.fromkeys(v.base for v in inputs))
    held = [np.array([v.start for v in component.array(b)]) if component.array(b)[0].index else component.array(b)[0].start
            for b in bases]
    return ["time", *bases], [[start, *held], [stop, *held]]


def write(root, component, version=2):
    """Run the unzipped FMU at ``root`` (its host binary compiled) and write the reference files."""
    import fmpy

    start, stop, step = experiment(component)
    inputs = component.of("input")
    outputs = [v.name for v in component.of("output")] if version == 2 else \
        list(dict.fromkeys(v.base for v in component.of("output")))
    # validate=False: the schema check is the tests' (fmpy validate, fmutool -check) and libxml2's schema
    # parser is not thread-safe: builds in threads (tests/fuzz/sources.py) failed with "Internal error:
    # xmlSchemaPValAttrNodeValue" while reading fmpy's XSD
    result = fmpy.simulate_fmu(str(root), validate=False, fmi_type="CoSimulation", start_time=start, stop_time=stop,
                               step_size=step, output_interval=step, output=outputs)
    folder = Path(root) / FOLDER
    folder.mkdir(parents=True, exist_ok=True)
    name = component.name
    (folder / "fmi-ls-manifest.xml").write_text(_manifest(name), encoding="utf-8")
    (folder / "experiments.xml").write_text(_experiments(name, start, stop, step, bool(inputs)), encoding="utf-8")
    if inputs:
        (folder / f"{name}_in.csv").write_text(_csv(*_held(component, version, start, stop)), encoding="utf-8")
    (folder / f"{name}_out.csv").write_text(_csv(*_columns(result, component, version)), encoding="utf-8")
