"""A component with other start values: the parameters of a loop's default scenario carried by
the FMU itself (a plant spec's components, plants.generate), so that a tool that sets nothing
runs that scenario. Values are given as a System takes them: a number or a list of n per
array, a choice's name for an integer parameter with named values; each is checked against
the declaration (ParameterError naming the parameter and its range).

`with_starts` sets parameters; `with_input_starts` sets inputs, to the values their connections
carry at the start (a controller's q and qd the Plant's q0 and qd0), so that an FMU whose
outputs are read before its inputs are set (a Jacobi master's first exchange, a tool that runs
it alone) evaluates its model there. `symmetric_limit` is the PSMC's u_max of an actuator's
[u_min, u_max].
"""
from __future__ import annotations

import math
from dataclasses import replace

from ..errors import ParameterError
from .declared import Component


def _a(word):
    return f"{'an' if word[0] in 'aeiou' else 'a'} {word}"


def _element_values(component, name, value, causality="parameter"):
    """{element name: value} of variable ``name`` (an array's every element, or one each), which
    must be of ``causality``."""
    elements = component.array(name) if name not in {v.name for v in component.variables} else [component.variable(name)]
    values = list(value) if isinstance(value, list | tuple) else [value] * len(elements)
    if len(values) != len(elements):
        raise ParameterError(f"{component.name}.{name} takes one value or {len(elements)} (one per element), "
                             f"got {len(values)}")
    choices = component.choices.get(elements[0].base)
    out = {}
    for v, x in zip(elements, values):
        if v.causality != causality:
            raise ParameterError(f"{component.name}.{v.name} is not {_a(causality)} (it is {_a(v.causality)})")
        if choices and isinstance(x, str):
            if x not in choices:
                raise ParameterError(f"{component.name}.{v.name} must be one of {', '.join(choices)}, got {x!r}")
            x = choices.index(x)
        out[v.name] = v.check(x, where=f"{component.name}.")
    return out


def with_starts(component: Component, values: dict) -> Component:
    """``component`` with the start value of each parameter in ``values`` {name: value} replaced."""
    return _replaced(component, values, "parameter")


def with_input_starts(component: Component, values: dict) -> Component:
    """``component`` with the start value of each input in ``values`` {name: value} replaced (each a
    finite number; ParameterError naming the variable otherwise, or when it is not an input)."""
    return _replaced(component, values, "input")


def symmetric_limit(limits):
    """u_max per coordinate of the actuator limits ``limits`` [(u_min, u_max)]: the PSMC clips u to
    [-u_max, u_max], so max(|u_min|, |u_max|) (a clip that the actuator's own then makes
    [u_min, u_max] exactly), or 0 (no limit) when a side is infinite (the actuator's one-sided
    clip stays). NaN limits are refused (ParameterError)."""
    out = []
    for i, (lo, hi) in enumerate(limits):
        lo, hi = float(lo), float(hi)
        if math.isnan(lo) or math.isnan(hi):
            raise ParameterError(f"actuator limits [{lo}, {hi}] of coordinate {i + 1} must be numbers (±inf for no limit)")
        out.append(max(abs(lo), abs(hi)) if math.isfinite(lo) and math.isfinite(hi) else 0.0)
    return out


def _replaced(component, values, causality):
    starts = {}
    for name, value in values.items():
        starts |= _element_values(component, name, value, causality)
    variables = tuple(replace(v, start=starts[v.name]) if v.name in starts else v for v in component.variables)
    return replace(component, variables=variables)
