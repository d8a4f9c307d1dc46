"""Files for other co-simulation tools: the System as an SSP archive, as a container
FMU, and both with every component's cross-check files (crosscheck.py) for one scenario.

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
* ``export_scenario``: both, and the cross-check files of every component (crosscheck.py), for one scenario.

The SSD uses the prefixes ``ssd``, ``ssc`` and ``ssv`` for the SSP namespaces: some
importers (libcosim) match the prefixed names literally.
"""
from __future__ import annotations

import shutil
import tempfile
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING

from lxml import etree

from . import __version__
from .building.build import ensure_fmu
from .building.toolchain import PLATFORMS, platform_names
from .crosscheck import CROSSCHECK_STOP, TOOL, check_fmi_version, export_crosscheck, number_text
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
CONNECTOR_KINDS = ("parameter", "input", "output")  # causalities that become SSD connectors (same names)


def _q(prefix, tag):
    return f"{{{NS[prefix]}}}{tag}"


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
            etree.SubElement(p, _q("ssv", "Real"), value=number_text(value))
    return pset


def system_structure(system: System, fmu_names: dict[str, str], step: float, stop: float, start: float = 0.0, name: str = "psmc_loop",
                     parameter_files: bool = False) -> tuple[bytes, dict[str, bytes]]:
    """The SSD of ``system``, and its ``.ssv`` files.

    Args:
        system: The `cosim.system.System` to describe.
        fmu_names: {instance: its FMU's file name in ``resources/``}.
        step: The DefaultExperiment's communication step (s).
        stop: Its stop time (s).
        start: Its start time (s).
        name: The SSD's name, and every component's ParameterSet's.
        parameter_files: The parameters in ``.ssv`` files rather than in the SSD.

    Returns:
        The SSD as bytes, and {name in the archive: bytes} of the ``.ssv`` files (empty unless
        ``parameter_files``).
    """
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
    experiment = etree.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=number_text(start),
                                  stopTime=number_text(stop))
    annotations = etree.SubElement(experiment, _q("ssd", "Annotations"))
    annotation = etree.SubElement(annotations, _q("ssc", "Annotation"), type=OSP_ANNOTATION)
    algorithm = etree.SubElement(annotation, _q("osp", "Algorithm"))
    etree.SubElement(algorithm, _q("osp", "FixedStepAlgorithm"), baseStepSize=number_text(step))
    ssd = etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
    return ssd, ssv_files


def export_ssp(system: System, path: str | Path, fmi_version: int = 2, step: float = 1e-5, stop: float = 1.0, start: float = 0.0,
               fmu_dir: str | Path | None = None, name: str = "psmc_loop", parameter_files: bool = False,
               platforms: Sequence[str] | None = None) -> Path:
    r"""Write ``system`` as the SSP archive ``path``: the SSD, its FMUs in ``resources/`` (FMI 3 FMUs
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

    Raises:
        ParameterError: ``fmi_version`` not 2 or 3, a step, start or stop not a number, or $\mathrm{stop} \le \mathrm{start}$.
    """
    check_fmi_version(fmi_version)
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

    check_fmi_version(fmi_version)
    return build_container(system, check_number("step", step, minimum=0.0), path, fmi_version=fmi_version,
                           master=master, fmu_dir=fmu_dir, platforms=_platforms(platforms))


def _platforms(names):
    """The binary platforms of an export: ``names`` checked (BuildError naming the allowed ones), default all."""
    return tuple(PLATFORMS) if names is None else platform_names(names)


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
