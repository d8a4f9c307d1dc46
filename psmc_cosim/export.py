"""Files for other co-simulation tools: the System as an SSP archive, as a container
FMU, and every component FMU with FMI cross-check files.

* ``export_ssp``: ``SystemStructure.ssd`` (SSP 1.0: components with their connectors, connections,
  the System's parameter values as ``ssv:ParameterSet`` -- inline or in ``.ssv`` files -- and a
  DefaultExperiment, its communication step as the Open Simulation Platform's annotation
  ``osp:FixedStepAlgorithm baseStepSize``: SSP 1.0 has no field for it) plus the FMUs in ``resources/``.
  SSP 1.0 connectors are scalars, so each element of an n-DOF loop's arrays (``q`` of length n) is
  its own connector (``q[1]``, ``q[2]``: the FMI 2 FMUs' variables). With FMI 3 the SSP carries each
  FMU that has arrays as its *flat view* (``flatten.py``): the same binary, every element a scalar
  variable of its own value reference, reading and writing the same slots. Not SSP 2.0's array
  connectors: the importers here read SSP 1.0 and call ``fmi3GetFloat64`` with one value per value
  reference (Ecos 0.7.2); fmpy and the FMI 3 tools that handle arrays run the array FMUs themselves
  (``psmc build``). Every component's ``ssv:ParameterSet`` carries the SSP's name: Ecos applies one
  named set to every component that has it (``init(parameter_set=NAME)``), libcosim each its own.
* ``export_container``: the System as one fmpy container FMU (``container.build_container``).
* ``export_crosscheck``: for each component, ``Model.fmu``, ``Model_ref.csv``,
  ``Model_in.csv`` (if it has connected inputs), ``Model_ref.opt`` and ``README.md`` in the
  FMI cross-check layout ``fmus/<2.0|3.0>/cs/<platform>/psmc-cosim/<version>/<Model>/``.
  The inputs are the System's signals from a master run; the reference result is the FMU
  alone, simulated by ``fmpy.simulate_fmu`` with those inputs and its default parameters
  (the cross-check rules have no way to pass other start values).

The SSD uses the prefixes ``ssd``, ``ssc`` and ``ssv`` for the SSP namespaces: some
importers (libcosim) match the prefixed names literally.
"""
from __future__ import annotations

import io
import shutil
import tempfile
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from lxml import etree

from . import __version__
from .building.build import ensure_fmu
from .building.toolchain import PLATFORMS, native_platform, platform_names
from .errors import ParameterError, check_number
from .flatten import has_arrays, write_flat_fmu

if TYPE_CHECKING:
    from collections.abc import Sequence

    from .cosim.scenarios import Scenario
    from .cosim.system import System

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
OSP_ANNOTATION = "com.opensimulationplatform"
TOOL = "psmc-cosim"
CROSSCHECK_STOP = 0.02     # default cross-check horizon [s]: 2001 rows at h = 1e-5, every file < 1 MB
CROSSCHECK_MAX_BYTES = 1_000_000
CONNECTOR_KINDS = ("parameter", "input", "output")  # causalities that become SSD connectors (same names)


def _q(prefix, tag):
    return f"{{{NS[prefix]}}}{tag}"


def _check_version(fmi_version):
    if fmi_version not in (2, 3):
        raise ParameterError(f"fmi version must be 2 or 3, got {fmi_version!r}")


def _number(x):
    """A double as the shortest text that reads back to the same value."""
    return repr(float(x))


def _write_zip(target, members):
    """Write {name in archive: bytes or Path} to ``target`` atomically."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    partial = target.with_name(target.name + ".part")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            if isinstance(data, Path):
                zf.write(data, name, compress_type=zipfile.ZIP_STORED)  # an FMU is a zip already
            else:
                zf.writestr(name, data)
    partial.replace(target)
    return target


# ---------------------------------------------------------------- SSP
def _parameter_set(system, inst, name):
    """``inst``'s parameter values as the ParameterSet ``name``: every component's set has the SSP's name,
    so that an importer that applies one named set (Ecos: ``init(parameter_set=name)``) applies them all."""
    comp = system.component(inst)
    pset = etree.Element(_q("ssv", "ParameterSet"), nsmap={"ssv": NS["ssv"]}, version="1.0", name=name)
    params = etree.SubElement(pset, _q("ssv", "Parameters"))
    for name, value in system.parameters.get(inst, {}).items():
        var = comp.variable(name)
        p = etree.SubElement(params, _q("ssv", "Parameter"), name=name)
        if var.type == "Integer":
            etree.SubElement(p, _q("ssv", "Integer"), value=str(int(value)))
        else:
            etree.SubElement(p, _q("ssv", "Real"), value=_number(value))
    return pset


def system_structure(system: System, fmu_names: dict[str, str], step: float, stop: float, start: float = 0.0, name: str = "psmc_loop",
                     parameter_files: bool = False) -> tuple[bytes, dict[str, bytes]]:
    """The SSD of ``system`` as bytes, and the ``.ssv`` files {name in the archive: bytes}
    when ``parameter_files``. ``fmu_names`` maps instance to the FMU's file name."""
    # every namespace declared on the root: libcosim takes an xmlns attribute on
    # osp:Algorithm for an algorithm ("Unknown algorithm: <xmlattr>")
    root = etree.Element(_q("ssd", "SystemStructureDescription"), nsmap=NS,
                         version="1.0", name=name, generationTool=f"{TOOL} {__version__}")
    sys_el = etree.SubElement(root, _q("ssd", "System"), name=name,
                              description="psmc-cosim closed loop: reference -> controller -> plant")
    elements = etree.SubElement(sys_el, _q("ssd", "Elements"))
    ssv_files = {}
    for inst in system.instances:
        comp = system.component(inst)
        el = etree.SubElement(elements, _q("ssd", "Component"), name=inst, type="application/x-fmu-sharedlibrary",
                              source=f"resources/{fmu_names[inst]}", implementation="CoSimulation")
        connectors = etree.SubElement(el, _q("ssd", "Connectors"))
        for var in comp.variables:
            if var.causality not in CONNECTOR_KINDS:
                continue
            c = etree.SubElement(connectors, _q("ssd", "Connector"), name=var.name, kind=var.causality)
            if var.description:
                c.set("description", var.description)
            etree.SubElement(c, _q("ssc", "Integer" if var.type == "Integer" else "Real"))
        if system.parameters.get(inst):
            bindings = etree.SubElement(el, _q("ssd", "ParameterBindings"))
            pset = _parameter_set(system, inst, name)
            if parameter_files:
                fname = f"resources/{inst}.ssv"
                etree.SubElement(bindings, _q("ssd", "ParameterBinding"), source=fname)
                ssv_files[fname] = etree.tostring(pset, xml_declaration=True, encoding="UTF-8", pretty_print=True)
            else:
                binding = etree.SubElement(bindings, _q("ssd", "ParameterBinding"))
                etree.SubElement(binding, _q("ssd", "ParameterValues")).append(pset)
    connections = etree.SubElement(sys_el, _q("ssd", "Connections"))
    for src, dst in system.connections:
        (s_inst, _, s_var), (d_inst, _, d_var) = src.partition("."), dst.partition(".")
        etree.SubElement(connections, _q("ssd", "Connection"), startElement=s_inst, startConnector=s_var,
                         endElement=d_inst, endConnector=d_var)
    experiment = etree.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=_number(start),
                                  stopTime=_number(stop))
    annotations = etree.SubElement(experiment, _q("ssd", "Annotations"))
    annotation = etree.SubElement(annotations, _q("ssc", "Annotation"), type=OSP_ANNOTATION)
    algorithm = etree.SubElement(annotation, _q("osp", "Algorithm"))
    etree.SubElement(algorithm, _q("osp", "FixedStepAlgorithm"), baseStepSize=_number(step))
    ssd = etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
    return ssd, ssv_files


def export_ssp(system: System, path: str | Path, fmi_version: int = 2, step: float = 1e-5, stop: float = 1.0, start: float = 0.0,
               fmu_dir: str | Path | None = None, name: str = "psmc_loop", parameter_files: bool = False,
               platforms: Sequence[str] | None = None) -> Path:
    """Write ``system`` as the SSP archive ``path``: the SSD, its FMUs in ``resources/`` (FMI 3 FMUs
    with arrays in their flat view) and, with ``parameter_files``, one ``.ssv`` per component.

    Args:
        system: The `cosim.system.System` to export.
        path: The ``.ssp`` file to write.
        fmi_version: 2 or 3, the FMUs' version.
        step: The DefaultExperiment's communication step (s).
        stop: Its stop time (s).
        start: Its start time (s).
        fmu_dir: The FMUs' folder (None: the default build folder).
        name: The SSD's name, and every component's ParameterSet's.
        parameter_files: The parameters in ``.ssv`` files rather than in the SSD.
        platforms: The binary platforms of the FMUs (None: all five).

    Returns:
        The archive's path.
    """
    _check_version(fmi_version)
    step, stop, start = check_number("step", step, minimum=0.0), check_number("stop", stop), check_number("start", start)
    if stop <= start:
        raise ParameterError(f"stop must be > start ({start:g}), got {stop:g}")
    fmus = {inst: ensure_fmu(system.instances[inst], fmi_version, fmu_dir, platforms=_platforms(platforms))
            for inst in system.instances}  # every platform by default: the archive is for other tools
    fmu_names = {inst: p.name for inst, p in fmus.items()}
    ssd, ssv_files = system_structure(system, fmu_names, step, stop, start, name, parameter_files)
    members = {"SystemStructure.ssd": ssd, **ssv_files}
    with tempfile.TemporaryDirectory() as work:
        for p in fmus.values():  # FMI 3 arrays: their flat view (module docstring)
            flat = fmi_version == 3 and has_arrays(p)
            members[f"resources/{p.name}"] = write_flat_fmu(p, Path(work) / p.name) if flat else Path(p)
        return _write_zip(path, members)


# ---------------------------------------------------------------- container FMU
def export_container(system: System, path: str | Path, step: float, fmi_version: int = 3, master: str = "jacobi",
                     fmu_dir: str | Path | None = None, platforms: Sequence[str] | None = None) -> Path:
    """Write ``system`` as one container FMU (fmpy's container_fmu).

    Args:
        system: The `cosim.system.System` to export.
        path: The ``.fmu`` file to write.
        step: The container's internal communication step (s).
        fmi_version: 2 or 3, the components' version.
        master: The semantics of the internal master (``jacobi`` or ``gauss-seidel``).
        fmu_dir: The FMUs' folder (None: the default build folder).
        platforms: The binary platforms (None: all five).

    Returns:
        The container's path.
    """
    from .cosim.container import build_container

    _check_version(fmi_version)
    return build_container(system, check_number("step", step, minimum=0.0), path, fmi_version=fmi_version,
                           master=master, fmu_dir=fmu_dir, platforms=_platforms(platforms))


def _platforms(names):
    """The binary platforms of an export: ``names`` checked (BuildError naming the allowed ones), default all."""
    return tuple(PLATFORMS) if names is None else platform_names(names)


# ---------------------------------------------------------------- FMI cross-check
def crosscheck_model_dir(out_dir: str | Path, fmi_version: int, model: str) -> Path:
    """``out_dir/fmus/<FMI version>/cs/<platform>/psmc-cosim/<version>/<model>`` (the cross-check layout)."""
    return (Path(out_dir) / "fmus" / f"{fmi_version}.0" / "cs" / PLATFORMS[native_platform()].binary_dir(fmi_version) / TOOL / __version__
            / model)


def _csv_text(time, columns):
    """CSV in the cross-check style: quoted header, ``time`` first, full double precision."""
    out = io.StringIO()
    out.write(",".join(f'"{n}"' for n in ["time", *columns]) + "\n")
    data = np.column_stack([time, *columns.values()])
    np.savetxt(out, data, delimiter=",", fmt="%.17g")
    return out.getvalue()


def _opt_text(start, stop, step, rel_tol=1e-6):
    """The ``_ref.opt`` file; RelTol is required by the rules, unused by these fixed-step FMUs."""
    return "".join(f"{key}, {_number(value)}\n" for key, value in
                   (("StartTime", start), ("StopTime", stop), ("StepSize", step), ("RelTol", rel_tol)))


def _inputs(system, inst, frame):
    """{input name: column of ``frame``} for each connected input of ``inst``."""
    into = {dst.partition(".")[2]: src for src, dst in system.connections if dst.partition(".")[0] == inst}
    return {v.name: frame[into[v.name]].to_numpy() for v in system.component(inst).of("input") if v.name in into}


def _structured(time, columns, comp=None):
    """fmpy's input array of ``columns`` {element name: values}; with ``comp`` (FMI 3) one field
    per array, its elements (every one connected, in slot order) as a sub-array."""
    fields, arrays = {}, set()
    for n, values in columns.items():
        var = comp.variable(n) if comp is not None else None
        base = var.base if var is not None else n
        fields.setdefault(base, []).append(values)
        if var is not None and var.dims:
            arrays.add(base)
    arr = np.zeros(len(time), dtype=[("time", np.float64)] + [
        (b, np.float64, (len(v),)) if b in arrays else (b, np.float64) for b, v in fields.items()])
    arr["time"] = time
    for b, values in fields.items():
        arr[b] = np.column_stack(values) if b in arrays else values[0]
    return arr


def _output(result, comp, var, fmi_version):
    """The column of output ``var`` in fmpy's ``result``: FMI 3 records an array as one field."""
    if fmi_version == 2 or not var.dims:
        return result[var.name]
    k = [e.name for e in comp.array(var.base)].index(var.name)
    return result[var.base].reshape(len(result), -1)[:, k]


def export_crosscheck(system: System, out_dir: str | Path, fmi_version: int = 2, step: float = 1e-5, stop: float = CROSSCHECK_STOP,
                      master: str = "gauss-seidel", fmu_dir: str | Path | None = None, source: str = "the System") -> dict[str, Path]:
    """Write the cross-check files of every component of ``system`` under ``out_dir`` (see the module docstring);
    returns {model name: its folder}. The inputs of each FMU are the columns of a ``master`` run of ``system`` from 0
    to ``stop`` at step ``step`` (e.g. the plant's ``u`` is ``controller.u``); each ``_ref.csv`` is ``fmpy.simulate_fmu``
    of the FMU alone, with its default parameters, with those inputs, output every step. Nothing is written, and
    ParameterError is raised, if a file would exceed the rules' 1 MB."""
    from fmpy import simulate_fmu

    from .cosim.master import simulate

    _check_version(fmi_version)
    step, stop = check_number("step", step, minimum=0.0), check_number("stop", stop, minimum=0.0)
    models = list(system.instances.values())
    if len(set(models)) != len(models):
        raise ParameterError("two instances of one component: the cross-check has one folder per FMU")
    frame = simulate(system, stop=stop, step=step, fmi_version=fmi_version, master=master, fmu_dir=fmu_dir)
    time = frame.index.to_numpy()
    texts, fmus = {}, {}
    for inst, model in system.instances.items():
        comp = system.component(inst)
        fmus[model] = ensure_fmu(model, fmi_version, fmu_dir)
        inputs = _inputs(system, inst, frame)
        signals = _structured(time, inputs, comp if fmi_version == 3 else None) if inputs else None
        result = simulate_fmu(str(fmus[model]), start_time=0.0, stop_time=stop, step_size=step,
                              output_interval=step, input=signals, fmi_call_logger=None)
        outputs = {v.name: _output(result, comp, v, fmi_version) for v in comp.of("output")}
        files = {f"{model}_ref.csv": _csv_text(result["time"], outputs),
                 f"{model}_ref.opt": _opt_text(0.0, stop, step)}
        if inputs:
            files[f"{model}_in.csv"] = _csv_text(time, inputs)
        files["README.md"] = _readme(system, inst, fmi_version, step, stop, master, source, inputs)
        for fname, text in files.items():
            if len(text) > CROSSCHECK_MAX_BYTES:
                raise ParameterError(f"{model}/{fname} would be {len(text) / 1e6:.2f} MB, over the cross-check "
                                     f"rules' 1 MB: shorten the run (stop = {stop:g} s at step {step:g} s)")
        texts[model] = files
    dirs = {}
    for model, files in texts.items():
        d = crosscheck_model_dir(out_dir, fmi_version, model)
        d.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(fmus[model], d / f"{model}.fmu")
        for fname, text in files.items():
            (d / fname).write_text(text)
        dirs[model] = d
    return dirs


def _readme(system, inst, fmi_version, step, stop, master, source, inputs):
    comp = system.component(inst)
    model = comp.name
    into = {dst.partition(".")[2]: src for src, dst in system.connections if dst.partition(".")[0] == inst}
    lines = [f"# {model}: FMI {fmi_version}.0 co-simulation FMU exported by {TOOL} {__version__}", "",
             f"{comp.description}.", "",
             f"`{model}_ref.csv`: `fmpy.simulate_fmu` of `{model}.fmu` alone with its default start values, "
             f"from 0 to {stop:g} s, communication step = output interval = {step:g} s (`{model}_ref.opt`), "
             "every output."]
    if inputs:
        lines += ["", f"`{model}_in.csv`: its inputs, taken from a {master} co-simulation of {source} "
                      f"(instance `{inst}`) at the same step; at each communication point the FMU gets "
                      "the value at that time:", ""]
        lines += [f"- `{name}` = `{into[name]}`" for name in inputs]
        inputs_of = {v.name for v in comp.of("input")}
        feedthrough = [v.name for v in comp.of("output") if inputs_of & set(v.depends)]
        if feedthrough:
            lines += ["", "fmpy records each row right after the step that ends at its time, before the inputs of "
                          "that time are set: the outputs with direct feedthrough ("
                          + ", ".join(f"`{n}`" for n in feedthrough)
                          + ") at t_k are computed from the inputs at t_(k-1) (the first row from those at 0)."]
    else:
        lines += ["", "The FMU has no inputs."]
    changed = {n: v for n, v in system.parameters.get(inst, {}).items() if v != comp.variable(n).start}
    if changed:
        lines += ["", f"In that co-simulation `{inst}` had the parameters "
                      + ", ".join(f"{n} = {v!r}" for n, v in changed.items())
                      + "; the reference result uses the FMU's defaults (the cross-check rules set no start values)."]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- everything for one scenario
def export_scenario(scenario: str | Scenario, out_dir: str | Path, fmi_version: int = 2, step: float = 1e-5, stop: float | None = None,
                    crosscheck_stop: float = CROSSCHECK_STOP, fmu_dir: str | Path | None = None,
                    platforms: Sequence[str] | None = None) -> dict:
    """Everything ``psmc export`` writes for one scenario, built in a temporary folder first (a failure writes nothing):
    ``<scenario>_container.fmu`` (Jacobi semantics, as libcosim runs the SSP), ``<scenario>.ssp`` and ``crosscheck/fmus/...``.

    Args:
        scenario: A scenario's name or a `cosim.scenarios.Scenario`.
        out_dir: The folder to write into.
        fmi_version: 2 or 3.
        step: The communication step (s).
        stop: The SSP's DefaultExperiment stop time (None: the scenario's).
        crosscheck_stop: The cross-check runs' horizon (s).
        fmu_dir: The FMUs' folder (None: the default build folder).
        platforms: The binaries of the container and the SSP's FMUs (None: all five).

    Returns:
        dict: {"container": path, "ssp": path, "crosscheck": {model: folder}}.
    """
    from .cosim import scenarios

    sc = scenarios.get(scenario) if isinstance(scenario, str) else scenario
    scenario = sc.name
    system = sc.system()
    stop = sc.stop if stop is None else check_number("stop", stop, minimum=0.0)
    out_dir = Path(out_dir)
    with tempfile.TemporaryDirectory() as work:
        work = Path(work)
        built = {
            "container": export_container(system, work / f"{scenario}_container.fmu", step, fmi_version, "jacobi",
                                          fmu_dir, platforms),
            "ssp": export_ssp(system, work / f"{scenario}.ssp", fmi_version, step, stop, fmu_dir=fmu_dir,
                              name=scenario, platforms=platforms),
        }
        xc = export_crosscheck(system, work / "crosscheck", fmi_version, step, crosscheck_stop, fmu_dir=fmu_dir,
                               source=f"the `{scenario}` scenario")
        out_dir.mkdir(parents=True, exist_ok=True)
        paths = {key: Path(shutil.move(str(path), str(out_dir / path.name))) for key, path in built.items()}
        shutil.copytree(work / "crosscheck", out_dir / "crosscheck", dirs_exist_ok=True)
        paths["crosscheck"] = {m: out_dir / "crosscheck" / d.relative_to(work / "crosscheck") for m, d in xc.items()}
    return paths
