"""The flat view of an FMI 3 FMU with array variables: the same binary, a modelDescription.xml in
which every array element is a scalar variable.

Why: SSP 1.0 connectors are scalars, and SSP importers read FMI 3 variables one value per value
reference (Ecos 0.7.2 calls ``fmi3GetFloat64(vr, n, values, n)``); an FMI 3 array such as the
2-DOF Plant's ``q`` (one value reference, two values) cannot be connected or read there. The
flat view declares ``q[1]``, ``q[2]`` (the FMI 2 FMUs' names, and the System's connector names)
with value references ``FLAT_VR_BASE + slot``, which the FMUs' C layer serves one slot each
(fmus/fmi/instance.h). Scalar variables keep their value references. In ``<ModelStructure>``
each array entry becomes one entry per element, without ``dependencies`` (FMI 3.0: then it
depends on every known, a safe over-approximation).
"""
from __future__ import annotations

import copy
import itertools
import math
import os
import zipfile
from pathlib import Path

from lxml import etree

from .errors import ParameterError

FLAT_VR_BASE = 1 << 24  # fmus/fmi/instance.h: FLAT_VR_BASE (above every slot of every model)
STRUCTURE_ENTRIES = ("Output", "ContinuousStateDerivative", "ClockedState", "InitialUnknown", "EventIndicator")


def has_arrays(fmu_path: str | os.PathLike) -> bool:
    """Does the FMU's modelDescription.xml declare an array variable (a ``<Dimension>``)?

    Args:
        fmu_path: An FMU file (FMI 2 or 3).

    Returns:
        True when some variable has a ``<Dimension>``.
    """
    with zipfile.ZipFile(fmu_path) as zf:
        root = etree.fromstring(zf.read("modelDescription.xml"))
    return root.find("ModelVariables/*/Dimension") is not None


def _shape(var):
    """The dimensions of ``var`` (() for a scalar); only fixed sizes (``start``) can be flattened."""
    dims = var.findall("Dimension")
    if any(d.get("start") is None for d in dims):
        raise ParameterError(f"variable {var.get('name')}: an array sized by a structural parameter cannot be flattened")
    return tuple(int(d.get("start")) for d in dims)


def _element_vrs(variables):
    """{value reference: [the value references of its elements in the flat view, row-major]}."""
    out = {}
    for var in variables:
        vr, shape = int(var.get("valueReference")), _shape(var)
        out[vr] = [FLAT_VR_BASE + vr + i for i in range(math.prod(shape))] if shape else [vr]
    return out


def _elements(var, vrs, derivative_vrs):
    """The scalar elements of the array variable ``var`` (their value references ``vrs``), named as
    in FMI 2: ``q[1]``, a matrix ``J[1,2]`` (row-major)."""
    starts = var.get("start", "").split()
    indices = itertools.product(*(range(1, n + 1) for n in _shape(var)))
    out = []
    for i, (vr, index) in enumerate(zip(vrs, indices, strict=True)):
        el = copy.deepcopy(var)
        for d in el.findall("Dimension"):
            el.remove(d)
        el.set("name", f"{var.get('name')}[{','.join(map(str, index))}]")
        el.set("valueReference", str(vr))
        if starts:
            el.set("start", starts[i] if len(starts) == len(vrs) else starts[0])
        if derivative_vrs is not None:
            el.set("derivative", str(derivative_vrs[i] if len(derivative_vrs) == len(vrs) else derivative_vrs[0]))
        out.append(el)
    return out


def flat_model_description(xml: bytes) -> bytes:
    """The flat view of an FMI 3 modelDescription.xml: every array element a scalar variable.

    Args:
        xml: The modelDescription.xml's bytes.

    Returns:
        The flat view's bytes.

    Raises:
        ParameterError: not FMI 3, or an array sized by a structural parameter.
    """
    root = etree.fromstring(xml)
    if not root.get("fmiVersion", "").startswith("3."):
        raise ParameterError(f"only FMI 3 model descriptions have arrays to flatten, got fmiVersion {root.get('fmiVersion')!r}")
    variables = root.find("ModelVariables")
    vrs = _element_vrs(list(variables))
    for var in list(variables):
        vr = int(var.get("valueReference"))
        derivative = var.get("derivative")
        if var.find("Dimension") is None:
            if derivative is not None:
                var.set("derivative", str(vrs[int(derivative)][0]))
            continue
        at = variables.index(var)
        variables.remove(var)
        for k, el in enumerate(_elements(var, vrs[vr], None if derivative is None else vrs[int(derivative)])):
            variables.insert(at + k, el)
    structure = root.find("ModelStructure")
    for entry in [] if structure is None else list(structure):
        if etree.QName(entry).localname not in STRUCTURE_ENTRIES:
            continue
        at = structure.index(entry)
        structure.remove(entry)
        for k, vr in enumerate(vrs[int(entry.get("valueReference"))]):
            structure.insert(at + k, etree.Element(entry.tag, valueReference=str(vr)))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def write_flat_fmu(fmu_path: str | os.PathLike, target: str | os.PathLike) -> Path:
    """Write the flat view of the FMI 3 FMU ``fmu_path`` to ``target`` (every other member as it is); returns target.

    Args:
        fmu_path: An FMI 3 FMU with array variables.
        target: The ``.fmu`` file to write (its folder is made).

    Returns:
        ``target`` as a Path.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(fmu_path) as src, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info.filename)
            if info.filename == "modelDescription.xml":
                data = flat_model_description(data)
            dst.writestr(info, data)
    return target
