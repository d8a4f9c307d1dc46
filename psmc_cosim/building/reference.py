"""Reference results inside each FMU, as FMI-LS-REF (the layered standard the Modelica
Association's Reference FMUs use) lays them out, made by the build from a real run:

    extra/org.fmi-standard.fmi-ls-ref/fmi-ls-manifest.xml   the manifest (root fmiReferences)
    extra/org.fmi-standard.fmi-ls-ref/experiments.xml       one MA-HS TransientExperiment
    extra/org.fmi-standard.fmi-ls-ref/<Model>_in.csv        its inputs (the start values, held)
    extra/org.fmi-standard.fmi-ls-ref/<Model>_out.csv       its outputs at every step

The run is the DefaultExperiment's first REFERENCE_STEPS communication steps (0.01 s at the
default 1e-5 s step: the whole 10 s experiment, a million steps, would make every build slow),
co-simulation, every input at its start value, every parameter at its start value, driven by
fmpy from the binary just compiled for this machine. The CSV follows the FMI cross-check
convention (comma separated, first column ``time``, headers the FMI 2 variable names, one row
per communication point t_k = start + k h, the outputs at t_k before the step from t_k), each
number as the shortest text that reads back to the same double.
"""
from __future__ import annotations

from pathlib import Path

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


def _csv(header, rows):
    return ",".join(header) + "\n" + "".join(",".join(repr(float(x)) for x in row) + "\n" for row in rows)


def _manifest(name):
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiReferences
  xmlns:fmi-ls="http://fmi-standard.org/fmi-ls-manifest"
  fmi-ls:fmi-ls-name="org.fmi-standard.fmi-ls-ref"
  fmi-ls:fmi-ls-version="{LS_VERSION}"
  fmi-ls:fmi-ls-description="{LS_DESCRIPTION}">
  <Related type="application/x-ma-hs-experiments" source="experiments.xml" role="experiment/validation"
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


def write(root, component):
    """Run the unzipped FMU at ``root`` (its host binary compiled) and write the reference files."""
    import fmpy

    start, stop, step = experiment(component)
    inputs = component.of("input")
    outputs = [v.name for v in component.of("output")]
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
        held = [v.start for v in inputs]
        (folder / f"{name}_in.csv").write_text(_csv(["time", *(v.name for v in inputs)], [[start, *held], [stop, *held]]),
                                               encoding="utf-8")
    (folder / f"{name}_out.csv").write_text(_csv(["time", *outputs], [list(r) for r in result]), encoding="utf-8")
