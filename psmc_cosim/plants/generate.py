"""A plant spec's FMU components: ``<Name>Plant``, ``<Name>PSMC`` and ``<Name>SMC``.

Each is the built-in component's declaration with its plant-specific variables (those marked
``plant_specific``: the underwater vehicle's parameters and outputs in the Plant, m_hat and
c_hat in the controllers) replaced by the spec's, and the built-in sources (model.c, the
linear algebra) compiled with generated C in place of the hand-written plant file, the last
of ``sources`` (codegen). The generated C is held in memory (a SourceText): loading a spec
writes no file. `components` makes them; `register` adds them to the registry it is given
(the shared one by default, building.components.DEFAULT), so that everything that loads a
component by name (the System, the master, the build, the export) works on them unchanged.
"""
from __future__ import annotations

import uuid
from dataclasses import replace
from typing import TYPE_CHECKING

from ..building.components import DEFAULT, FMUS_DIR, SourceText, Variable, load, sized
from ..building.starts import with_starts
from ..building.units import for_coordinates
from ..cosim import scenarios
from ..cosim.system import TIED
from .input_starts import with_loop_starts
from .spec import PlantSpec

if TYPE_CHECKING:
    import os

    from ..building.components import Component, Registry

GENERATED = ("Plant", "PSMC", "SMC")                    # the spec's own components (its C)
GENERIC = ("Reference", "PID", "Monitor", "Envelope")    # built-in components sized to the spec's n


def generated(spec: PlantSpec) -> dict[str, str]:
    """The component names of the spec's generated FMUs (its own C).

    Args:
        spec: The loaded plant spec.

    Returns:
        {"Plant": ..., "PSMC": ..., "SMC": ...}, each the spec's name and the role: {"Plant": "Arm2Plant", ...}.
    """
    return {base: f"{spec.name}{base}" for base in GENERATED}


def names(spec: PlantSpec) -> dict[str, str]:
    """Every component of a loop on the spec (contract section 5), each named after the spec and
    sized to its n: the generated ones (`generated`) and the generic ones, built-ins sized to n
    ("Arm2Reference", "Arm2Monitor", ...), every one with the spec's default scenario as its start
    values.

    Args:
        spec: the loaded plant spec.

    Returns:
        {role: component name}, e.g. {"Plant": "Arm2Plant", "PSMC": "Arm2PSMC", "Reference": "Arm2Reference", ...}.
    """
    return generated(spec) | {base: f"{spec.name}{base}" for base in GENERIC}


def _base(spec, name):
    """The built-in component ``name`` sized to the spec's n."""
    return load(name, n=spec.n)


def components(spec: PlantSpec) -> dict[str, Component]:
    """The spec's components {name: Component} (`names(spec)`), their C in memory and their start
    values what `psmc simulate` sets for the spec's default scenario (scenarios.defaults), so that
    a tool that sets no parameter runs that loop."""
    plant_c = SourceText("plant_dynamics.c", spec.dynamics.plant_c(spec))   # the dynamics' C (codegen, robots.codegen_c)
    model_c = SourceText("plant_model.c", spec.dynamics.model_c(spec))
    digest = spec.digest()
    made = {"Plant": _plant(spec, plant_c, digest), "PSMC": _controller(spec, "PSMC", model_c, digest),
            "SMC": _controller(spec, "SMC", model_c, digest), **{base: _generic(spec, base, digest) for base in GENERIC}}
    made = _with_defaults(spec, made)
    return {c.name: for_coordinates(c, spec.coordinate_units) for c in made.values()}


def _generic(spec, base, digest):
    """The built-in ``base`` sized to the spec's n and named after the spec."""
    name = names(spec)[base]
    component = sized(load(base), spec.n, name=name)
    return replace(component, description=f"{component.description}, for the plant {spec.name}",
                   token=_token(name, digest))


def _with_defaults(spec, made):
    """``made`` {role: Component} with the default scenario's values as start values (and the
    controllers' inputs and u_max of `input_starts`); the Monitor with the values a loop ties to
    it from the PSMC and the Plant (system.TIED)."""
    def has(role, name):
        return any(v.base == name and v.causality == "parameter" for v in made[role].variables)

    values = scenarios.defaults(spec, has)
    out = with_loop_starts(spec, {role: with_starts(c, values.get(role, {})) for role, c in made.items()})
    tied = {}
    for source, target in TIED.items():
        inst, _, key = source.partition(".")
        role, name = ("PSMC" if inst == "controller" else "Plant"), target.partition(".")[2]
        if has(role, key) and has("Monitor", name):
            tied[name] = [v.start for v in out[role].array(key)]
    out["Monitor"] = with_starts(out["Monitor"], tied)
    return out


def register(spec: PlantSpec, registry: Registry = DEFAULT) -> dict[str, str]:
    """Generate the spec's components into ``registry``; returns `names(spec)`.

    Args:
        spec: the loaded plant spec.
        registry: the component registry to add them to (default the shared one, `building.components.DEFAULT`).

    Returns:
        {role: component name} of the spec's loop, `names(spec)`.
    """
    for component in components(spec).values():
        registry.register(component)
    return names(spec)


def from_file(path: str | os.PathLike, registry: Registry = DEFAULT) -> tuple[PlantSpec, dict[str, str]]:
    """Load a plant spec and register its components.

    Args:
        path: The spec's TOML file.
        registry: The component registry to add them to (default the shared one, `building.components.DEFAULT`).

    Returns:
        (the spec, `names(spec)`: {role: component name}).

    Raises:
        SpecError: The spec is refused (`load.load`).
    """
    from .load import load as load_spec

    loaded = load_spec(path)
    return loaded, register(loaded, registry)


def _parameter(p, plant_specific=True):
    return Variable(name=p.name, vr=0, causality="parameter", variability="fixed", start=p.value, unit=p.unit,
                    min=p.min, max=p.max, min_exclusive=p.min_exclusive, max_exclusive=p.max_exclusive,
                    description=p.description, plant_specific=plant_specific)


def _output(o):
    return Variable(name=o.name, vr=0, causality="output", variability="continuous", unit=o.unit,
                    description=o.description or f"{o.name} = {o.text}", plant_specific=True)


def _replace_specific(variables, parameters, outputs):
    """``variables`` with the plant-specific parameters replaced by ``parameters`` (where the
    first of them stood) and the plant-specific outputs by ``outputs``; value references
    renumbered in order, ``time`` keeping 0."""
    out, placed = [], set()
    for v in variables:
        if not v.plant_specific:
            out.append(v)
        elif v.causality not in placed:
            placed.add(v.causality)
            out.extend(parameters if v.causality == "parameter" else outputs)
    return tuple(replace(v, vr=i) for i, v in enumerate(out))


def _token(name, digest):
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"psmc-cosim/{name}/{digest}")) + "}"


def _plant(spec, plant_c, digest):
    base = _base(spec, "Plant")
    name = generated(spec)["Plant"]
    variables = _replace_specific(base.variables, [_parameter(p) for p in spec.parameters.values()],
                                  [_output(o) for o in spec.outputs])
    equations = (*_equations(spec, "plant"),
                 *(f"{o.name} = {o.text}" for o in spec.outputs), *_limits(spec, "u_applied"),
                 *(e.replace("n = 1 for this plant", f"n = {spec.n} for this plant")
                   for e in base.equations if not _mentions(e, base)))
    return replace(base, name=name, description=f"{spec.description or spec.name}: the plant (class (1) of the paper)",
                   directory=FMUS_DIR / "plant_models", sources=(*base.sources[:-1], plant_c), variables=variables,
                   token=_token(name, digest), equations=equations)


def _controller(spec, base_name, model_c, digest):
    base = _base(spec, base_name)
    name = generated(spec)[base_name]
    variables = _replace_specific(base.variables, [_parameter(p) for p in spec.model_parameters.values()], [])
    equations = (*_equations(spec, "model"), *_limits(spec, "u"),
                 *(e for e in base.equations if not _mentions(e, base)))
    return replace(base, name=name, description=f"{base.description}, for the plant {spec.name}",
                   directory=FMUS_DIR / "plant_models", sources=(*base.sources[:-1], model_c), variables=variables,
                   token=_token(name, digest), equations=equations)


def _equations(spec, side):
    """The spec's equations as the component documents them (its dynamics' own words)."""
    return spec.dynamics.equations(spec, side)


def _limits(spec, what):
    """The actuator's limits as an equation (none when the spec declares none)."""
    if not spec.limited:
        return ()
    box = ", ".join(f"[{lo:g}, {hi:g}]" for lo, hi in spec.actuator_limits)
    return (f"Actuator limits (physics, [actuator] of the spec): {what} is the force clipped to {box}"
            + (", after the u_max clip; the proxy feels the same force" if what == "u" else
               " (the spec's PSMC and SMC apply the same limits to their u)"),)


def _mentions(equation, base):
    """Whether an equation of the built-in declaration names one of its plant-specific variables."""
    specific = {v.name for v in base.variables if v.plant_specific}
    words = {w.strip("()·,=+−-*/|̂") for w in equation.replace("(", " ").replace("/", " ").split()}
    return bool(specific & words) or "eq. 17" in equation or "eq. (17)" in equation
