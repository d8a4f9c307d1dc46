"""A component declaration (``fmus/<Name>/component.toml``) read into a Component: each
variable's causality, variability, type, unit, start and range (a list per element with
``dims``), its dependencies, and the declaration's equations, default experiment, model
memory and FMI interfaces, every value checked with a ValueError naming the file and key.
The instantiation token of the n = 1 FMU is a UUID made from the declaration's text
without its sizing lines.
"""
from __future__ import annotations

import hashlib
import math
import re
import tomllib
import uuid
from dataclasses import replace
from pathlib import Path

from ..errors import ParameterError
from .declared import Component, Experiment, Variable
from .interfaces import interfaces
from .sizing import expand

_LIMITS = ("start", "min", "max")  # the values a dims variable may give per element

_CAUSALITIES = ("parameter", "input", "output", "local", "independent")
_DEFAULT_VARIABILITY = {"parameter": "fixed", "input": "continuous", "output": "continuous",
                        "local": "continuous", "independent": "continuous"}


def _equations(path, data):
    equations = data.get("equations", [])
    if not isinstance(equations, list) or not all(isinstance(e, str) and e.strip() for e in equations):
        raise ValueError(f"{path}: equations must be a list of non-empty strings, got {equations!r}")
    return tuple(equations)


_EXPERIMENT_KEYS = ("start_time", "stop_time", "step_size")


def _experiment_number(path, table, key):
    x = table.get(key)
    if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
        raise ValueError(f"{path}: default_experiment.{key} must be a finite number, got {x!r}")
    return float(x)


def _default_experiment(path, data):
    table = data.get("default_experiment")
    if table is None:
        return None
    if not isinstance(table, dict) or set(table) - set(_EXPERIMENT_KEYS):
        raise ValueError(f"{path}: default_experiment must be a table of {', '.join(_EXPERIMENT_KEYS)}, "
                         f"got {table!r}")
    e = Experiment(*(_experiment_number(path, table, key) for key in _EXPERIMENT_KEYS))
    if not 0 < e.step_size <= e.stop_time - e.start_time:
        raise ValueError(f"{path}: default_experiment needs 0 < step_size <= stop_time - start_time, got {e}")
    return e


def _memory(path, data, key="memory"):
    doubles = data.get(key, 0)
    if isinstance(doubles, bool) or not isinstance(doubles, int) or not 0 <= doubles <= 1 << 20:
        raise ValueError(f"{path}: {key} must be an integer number of doubles in [0, 1048576], got {doubles!r}")
    return doubles


def _flag(path, d, key):
    """The optional boolean ``key`` of variable table ``d`` (default False)."""
    x = d.get(key, False)
    if not isinstance(x, bool):
        raise ValueError(f"{path}: variable {d.get('name')!r}: {key} must be true or false, got {x!r}")
    return x


def _shape(path, d):
    """The optional ``dims`` of variable table ``d``: [] / ["n"] / ["n", "n"] as a tuple."""
    dims = d.get("dims", [])
    if not isinstance(dims, list) or dims not in ([], ["n"], ["n", "n"]):
        raise ValueError(f"{path}: variable {d.get('name')!r}: dims must be [\"n\"] or [\"n\", \"n\"], got {dims!r}")
    return tuple(dims)


def _limits(path, d, shape, causality):
    """(start, min, max, per_element) of variable table ``d``: a list value (allowed with dims)
    is kept per element, its first entry standing for the scalar."""
    default = {"start": 0.0 if causality in ("parameter", "input") else None, "min": -math.inf, "max": math.inf}
    values, lists = {}, []
    for key in _LIMITS:
        x = d.get(key, default[key])
        if isinstance(x, list):
            if not shape or not x or not all(isinstance(e, int | float) and not isinstance(e, bool) for e in x):
                raise ValueError(f"{path}: variable {d.get('name')!r}: a list {key} needs dims and numbers, got {x!r}")
            lists.append((key, tuple(float(e) for e in x)))
            x = x[0]
        values[key] = x if key == "start" else float(x)
    return values["start"], values["min"], values["max"], tuple(lists)


_SIZING_LINE = re.compile(rb"^[ \t]*(dims|memory_per_dof)[ \t]*=.*(\r?\n|$)", re.M)


def _unsized_text(data: bytes) -> bytes:
    """A declaration's bytes without its sizing lines (``dims = ...``, ``memory_per_dof = ...``):
    what the n = 1 FMU's instantiation token is made from, since at n = 1 they change nothing
    (the n = 1 modelDescription.xml stays what it was before they were written). A sized
    component's token is made from its whole declaration and n (`sized`)."""
    return _SIZING_LINE.sub(b"", data)


def parse(path: Path) -> Component:
    """The Component that declaration ``path`` declares, its variables sized to n = 1."""
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    variables = [Variable(name="time", vr=0, causality="independent", variability="continuous",
                          unit="s", description="Simulation time")]
    for i, d in enumerate(data["variables"], start=1):
        causality = d["causality"]
        if causality not in _CAUSALITIES:
            raise ValueError(f"{path}: variable {d['name']}: unknown causality {causality!r}")
        shape = _shape(path, d)
        start, lo, hi, lists = _limits(path, d, shape, causality)
        variables.append(Variable(
            name=d["name"], vr=i, causality=causality,
            variability=d.get("variability", _DEFAULT_VARIABILITY[causality]),
            type=d.get("type", "Real"), start=start, unit=d.get("unit"), min=lo, max=hi,
            min_exclusive=d.get("min_exclusive", False), max_exclusive=d.get("max_exclusive", False),
            depends=tuple(d.get("depends", ())), description=d.get("description", ""),
            plant_specific=_flag(path, d, "plant_specific"), shape=shape, per_element=lists,
        ))
    names = [v.name for v in variables]
    for v in variables:
        missing = set(v.depends) - set(names)
        if missing:
            raise ValueError(f"{path}: {v.name} depends on unknown {sorted(missing)}")
    digest = hashlib.sha256(_unsized_text(path.read_bytes())).hexdigest()
    token = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"psmc-cosim/{data['name']}/{digest}")) + "}"
    component = Component(name=data["name"], description=data.get("description", ""),
                          directory=path.parent,
                          sources=tuple((path.parent / s).resolve() for s in data["sources"]),
                          variables=tuple(variables), token=token,
                          choices={k: tuple(v) for k, v in data.get("choices", {}).items()},
                          equations=_equations(path, data), default_experiment=_default_experiment(path, data),
                          memory=_memory(path, data), memory_per_dof=_memory(path, data, "memory_per_dof"))
    component = replace(component, **interfaces(path, data, names))
    try:
        return replace(component, variables=expand(component.variables, 1))
    except ParameterError as exc:
        raise ValueError(f"{path}: {exc}") from None
