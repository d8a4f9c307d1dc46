"""The gains in effect for a verdict: the PSMC FMU's declared defaults, then the plant spec's own
gains, then the values given for this verdict (``psmc check``'s flags, a report's or a premise
run's gains), each later one replacing the earlier.

Values are PSMC parameter values by the FMU's names: ``c1`` for a scalar (every coordinate),
``c1[1]`` .. ``c1[n]`` for the elements of an n-coordinate gain (FMI 2 element names, contract
section 4; `element_name`). ``plants.numeric.gain(values, name, n)`` reads one gain back as an
(n,) array.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..building.components import load
from ..plants.symbols import element

if TYPE_CHECKING:
    from ..plants.spec import PlantSpec


def element_name(name: str, i: int, n: int) -> str:
    """The name of element i (0-based) of a per-coordinate variable ``name``: ``name`` for
    n = 1, else ``name[i+1]`` (the Monitor's outputs and the PSMC's parameters alike; `symbols.element`)."""
    return element(name, i, n)


def element_gains(gains: dict[str, Any], n: int) -> dict[str, Any]:
    """{name: value or n values} as the PSMC's parameter names.

    ``c1`` for one value (every coordinate; anything else, such as ``surface``, as given),
    ``c1[1]`` .. ``c1[n]`` for a sequence or array of several.

    Args:
        gains: {name: a number, a string, or a sequence or array of n numbers}.
        n: The number of coordinates.

    Returns:
        {PSMC parameter name: value}, one entry per element of each sequence.
    """
    out = {}
    for name, value in gains.items():
        if isinstance(value, (list, tuple, np.ndarray)):
            values = np.ravel(np.asarray(value, float))
            out |= {name: float(values[0])} if values.size == 1 else \
                {element_name(name, i, n): float(v) for i, v in enumerate(values)}
        else:
            out[name] = value
    return out


def spec_gains(spec: PlantSpec) -> dict[str, Any]:
    """The spec's own controller gains: its [controller] table as written.

    Args:
        spec: The plant spec.

    Returns:
        {name: one value or n per gain, a named choice such as ``surface`` one string}, for `element_gains`.
    """
    return dict(spec.controller)


def declared_defaults(names: dict[str, str]) -> dict[str, Any]:
    """The PSMC FMU's declared parameter values by name.

    Args:
        names: The component names; ``names["PSMC"]`` is the PSMC's.

    Returns:
        {parameter name: its declared start value}.
    """
    return {v.name: v.start for v in load(names["PSMC"]).of("parameter")}


def effective_gains(spec: PlantSpec | None, defaults: dict[str, Any], flags: dict[str, Any]) -> dict[str, Any]:
    """The PSMC parameter values in effect: ``defaults`` (`declared_defaults`), then the spec's
    own gains (`spec_gains`; none when ``spec`` is None), then ``flags`` ({name: value or n
    values}), each as `element_gains` names them.

    Args:
        spec: the plant spec, or None (no spec gains; one coordinate).
        defaults: the PSMC FMU's declared parameter values by name (`declared_defaults`).
        flags: {name: value or n values} given on the command line or by the caller; they win.

    Returns:
        {PSMC parameter name (``c1``, or ``c1[1]`` .. ``c1[n]`` per coordinate): value}.
    """
    n = 1 if spec is None else spec.n
    own = {} if spec is None else element_gains(spec_gains(spec), n)
    return defaults | own | element_gains(flags, n)
