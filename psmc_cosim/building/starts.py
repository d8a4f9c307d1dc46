"""A component with other start values: the parameters of a loop's default scenario carried by
the FMU itself (a plant spec's components, plants.generate), so that a tool that sets nothing
runs that scenario. Values are given as a System takes them: a number or a list of n per
array, a choice's name for an integer parameter with named values; each is checked against
the declaration (ParameterError naming the parameter and its range).
"""
from __future__ import annotations

from dataclasses import replace

from ..errors import ParameterError
from .declared import Component


def _element_values(component, name, value):
    """{element name: value} of parameter ``name`` (an array's every element, or one each)."""
    elements = component.array(name) if name not in {v.name for v in component.variables} else [component.variable(name)]
    values = list(value) if isinstance(value, list | tuple) else [value] * len(elements)
    if len(values) != len(elements):
        raise ParameterError(f"{component.name}.{name} takes one value or {len(elements)} (one per element), "
                             f"got {len(values)}")
    choices = component.choices.get(elements[0].base)
    out = {}
    for v, x in zip(elements, values):
        if v.causality != "parameter":
            raise ParameterError(f"{component.name}.{v.name} is not a parameter (it is an {v.causality})")
        if choices and isinstance(x, str):
            if x not in choices:
                raise ParameterError(f"{component.name}.{v.name} must be one of {', '.join(choices)}, got {x!r}")
            x = choices.index(x)
        out[v.name] = v.check(x, where=f"{component.name}.")
    return out


def with_starts(component: Component, values: dict) -> Component:
    """``component`` with the start value of each parameter in ``values`` {name: value} replaced."""
    starts = {}
    for name, value in values.items():
        starts |= _element_values(component, name, value)
    variables = tuple(replace(v, start=starts[v.name]) if v.name in starts else v for v in component.variables)
    return replace(component, variables=variables)
