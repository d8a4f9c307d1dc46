"""A plant spec's FMU components: ``<Name>Plant``, ``<Name>PSMC`` and ``<Name>SMC``.

Each is the built-in component's declaration with its plant-specific variables (those marked
``plant_specific``: the underwater vehicle's parameters and outputs in the Plant, m_hat and
c_hat in the controllers) replaced by the spec's, and the built-in sources (model.c, the
linear algebra) compiled with generated C in place of the hand-written plant file, the last
of ``sources`` (codegen). The components are registered
with `psmc_cosim.building.components`, so that everything that loads a component by name (the System,
the master, the build, the export) works on them unchanged.
"""
from __future__ import annotations

import atexit
import inspect
import shutil
import tempfile
import uuid
from dataclasses import replace
from pathlib import Path

from ..building import components
from ..building.components import FMUS_DIR, Variable
from .spec import PlantSpec, SpecError

_WORK = []  # folders of generated C, removed at exit


GENERATED = ("Plant", "PSMC", "SMC")                    # the spec's own components (its C)
GENERIC = ("Reference", "PID", "Monitor", "Envelope")    # built-in components sized to the spec's n


def generated(spec: PlantSpec):
    """{"Plant": ..., "PSMC": ..., "SMC": ...}: the component names of the spec's generated FMUs."""
    return {base: f"{spec.name}{base}" for base in GENERATED}


def names(spec: PlantSpec):
    """Every component of a loop on the spec (contract section 5): the generated ones
    (`generated`) and the generic ones sized to n: today's built-ins for n = 1, else
    f"{base}{n}" ("Reference2", "Monitor2", ...)."""
    return generated(spec) | {base: base if spec.n == 1 else f"{base}{spec.n}" for base in GENERIC}


def _base(spec, name):
    """The built-in component ``name`` sized to the spec's n (components.load(name, n))."""
    if spec.n == 1:
        return components.load(name)
    if "n" not in inspect.signature(components.load).parameters:
        raise SpecError(f"{spec.path}: q: a spec of {spec.n} coordinates needs components sized to n "
                        "(components.load(name, n)), which this build does not have yet")
    return components.load(name, n=spec.n)


def register(spec: PlantSpec):
    """Generate the spec's components and register them; returns `generated(spec)` (the
    generic components of `names(spec)` are built-ins, known already)."""
    folder = _work_folder(spec)
    plant_c = folder / "plant_dynamics.c"
    model_c = folder / "plant_model.c"
    plant_c.write_text(spec.dynamics.plant_c(spec), encoding="utf-8")   # the dynamics' C (codegen, robots.codegen_c)
    model_c.write_text(spec.dynamics.model_c(spec), encoding="utf-8")
    digest = spec.digest()
    components.register(_plant(spec, plant_c, digest))
    for base in ("PSMC", "SMC"):
        components.register(_controller(spec, base, model_c, digest))
    return generated(spec)


def from_file(path):
    """Load the spec at ``path`` and register its components: (spec, `generated(spec)`)."""
    from .load import load

    loaded = load(path)
    return loaded, register(loaded)


def _work_folder(spec):
    if not _WORK:
        _WORK.append(Path(tempfile.mkdtemp(prefix="psmc-plants-")))
        atexit.register(shutil.rmtree, _WORK[0], True)
    folder = _WORK[0] / spec.name
    folder.mkdir(exist_ok=True)
    return folder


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
                 *(e for e in base.equations if not _mentions(e, base)))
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
