"""The component declarations (``fmus/<Name>/component.toml``) as Python objects.

One declaration per FMU is the single source of its interface: value references,
names, causality, variability, types, units, start values, allowed ranges and output
dependencies, plus the equations and default experiment its documentation shows. The
build generates both modelDescription.xml files, the C table and the documentation page
from it; the co-simulation master and the CLI read parameter ranges from it.
"""
from __future__ import annotations

import hashlib
import math
import tomllib
import uuid
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

from ..errors import ParameterError, PsmcError


def _fmus_dir():
    """The FMU sources: ``fmus/`` inside the installed package (wheel), else the checkout's
    top-level ``fmus/`` beside the package (editable install, or run from the source tree)."""
    package = Path(__file__).resolve().parents[1]
    installed = package / "fmus"
    return installed if installed.is_dir() else package.parent / "fmus"


FMUS_DIR = _fmus_dir()
COMPONENTS = ("Reference", "Plant", "PSMC", "PID", "SMC", "Monitor", "Envelope")

_CAUSALITIES = ("parameter", "input", "output", "local", "independent")
_DEFAULT_VARIABILITY = {"parameter": "fixed", "input": "continuous", "output": "continuous",
                        "local": "continuous", "independent": "continuous"}


@dataclass(frozen=True)
class Variable:
    name: str
    vr: int
    causality: str
    variability: str
    type: str = "Real"            # "Real" (FMI 3: Float64) or "Integer" (FMI 3: Int32)
    start: float | None = None
    unit: str | None = None
    min: float = -math.inf
    max: float = math.inf
    min_exclusive: bool = False
    max_exclusive: bool = False
    depends: tuple[str, ...] = ()
    description: str = ""
    plant_specific: bool = False  # the plant's own parameter/output: a plant spec replaces it

    @property
    def has_start(self):
        return self.causality in ("parameter", "input")

    def range_text(self):
        lo = "(" if self.min_exclusive or self.min == -math.inf else "["
        hi = ")" if self.max_exclusive or self.max == math.inf else "]"
        return f"{lo}{format_number(self.min)}, {format_number(self.max)}{hi}"

    def check(self, value, where=""):
        """Return ``value`` converted to this variable's type, or raise ParameterError."""
        label = f"{where}{self.name}"
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"{label} must be a number, got {value!r}") from None
        if not math.isfinite(x):
            raise ParameterError(f"{label} must be a finite number, got {value!r}")
        if self.type == "Integer":
            if x != int(x):
                raise ParameterError(f"{label} must be an integer, got {value!r}")
            x = int(x)
        below = x <= self.min if self.min_exclusive else x < self.min
        above = x >= self.max if self.max_exclusive else x > self.max
        if below or above:
            raise ParameterError(f"{label} = {value} is out of range, allowed {self.range_text()}")
        return x


def format_number(x):
    """A declared value as text: integral values without a decimal point, others as the
    shortest text that reads back to the same double, infinities as inf / -inf."""
    x = float(x)
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return str(int(x)) if x.is_integer() and abs(x) < 1e15 else repr(x)


@dataclass(frozen=True)
class Experiment:
    """The FMU's DefaultExperiment: start and stop time and communication step [s]."""
    start_time: float
    stop_time: float
    step_size: float


@dataclass(frozen=True)
class Component:
    name: str
    description: str
    directory: Path
    sources: tuple[Path, ...]
    variables: tuple[Variable, ...]
    token: str = field(default="")
    choices: dict = field(default_factory=dict)  # integer parameters with named values
    equations: tuple[str, ...] = ()  # for the FMU's documentation, as model.c computes them
    default_experiment: Experiment | None = None
    memory: int = 0  # doubles of model state beyond the variables (instance.h: Instance.mem), at its n
    # memory = memory_base + n * memory_per_dof (component.toml's memory and memory_per_dof)
    memory_base: int = 0
    memory_per_dof: int = 0

    def variable(self, name):
        for v in self.variables:
            if v.name == name:
                return v
        raise ParameterError(f"{self.name} has no variable {name!r}; it has: "
                             + ", ".join(v.name for v in self.variables if v.name != "time"))

    def of(self, causality):
        return [v for v in self.variables if v.causality == causality]

    @property
    def units(self):
        return sorted({v.unit for v in self.variables if v.unit})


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
    n = data.get(key, 0)
    if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n <= 1 << 20:
        raise ValueError(f"{path}: {key} must be an integer number of doubles in [0, 1048576], got {n!r}")
    return n


_DIMS = (["n"], ["n", "n"])


def _dims(path, d):
    """A variable's ``dims`` (none, ["n"] or ["n", "n"]): checked, and for n = 1 a plain scalar."""
    dims = d.get("dims")
    if dims is not None and dims not in _DIMS:
        raise ValueError(f"{path}: variable {d.get('name')!r}: dims must be [\"n\"] or [\"n\", \"n\"], got {dims!r}")


def _flag(path, d, key):
    """The optional boolean ``key`` of variable table ``d`` (default False)."""
    x = d.get(key, False)
    if not isinstance(x, bool):
        raise ValueError(f"{path}: variable {d.get('name')!r}: {key} must be true or false, got {x!r}")
    return x


def _parse(path: Path) -> Component:
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    variables = [Variable(name="time", vr=0, causality="independent", variability="continuous",
                          unit="s", description="Simulation time")]
    for i, d in enumerate(data["variables"], start=1):
        _dims(path, d)
        causality = d["causality"]
        if causality not in _CAUSALITIES:
            raise ValueError(f"{path}: variable {d['name']}: unknown causality {causality!r}")
        variables.append(Variable(
            name=d["name"], vr=i, causality=causality,
            variability=d.get("variability", _DEFAULT_VARIABILITY[causality]),
            type=d.get("type", "Real"),
            start=d.get("start", 0.0 if causality in ("parameter", "input") else None),
            unit=d.get("unit"),
            min=float(d.get("min", -math.inf)), max=float(d.get("max", math.inf)),
            min_exclusive=d.get("min_exclusive", False), max_exclusive=d.get("max_exclusive", False),
            depends=tuple(d.get("depends", ())), description=d.get("description", ""),
            plant_specific=_flag(path, d, "plant_specific"),
        ))
    names = [v.name for v in variables]
    for v in variables:
        missing = set(v.depends) - set(names)
        if missing:
            raise ValueError(f"{path}: {v.name} depends on unknown {sorted(missing)}")
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    token = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"psmc-cosim/{data['name']}/{digest}")) + "}"
    return Component(name=data["name"], description=data.get("description", ""),
                     directory=path.parent,
                     sources=tuple((path.parent / s).resolve() for s in data["sources"]),
                     variables=tuple(variables), token=token,
                     choices={k: tuple(v) for k, v in data.get("choices", {}).items()},
                     equations=_equations(path, data), default_experiment=_default_experiment(path, data),
                     memory=_memory(path, data) + _memory(path, data, "memory_per_dof"),
                     memory_base=_memory(path, data), memory_per_dof=_memory(path, data, "memory_per_dof"))


_REGISTERED = {}


def register(component: Component) -> None:
    """Make a generated component (a plant spec's) known to `load` by its name."""
    if component.name in COMPONENTS:
        raise ParameterError(f"{component.name!r} is the name of a built-in component")
    _REGISTERED[component.name] = component


def load(name: str) -> Component:
    """The declaration of component ``name``: a registered (generated) one, or one of COMPONENTS."""
    return _REGISTERED[name] if name in _REGISTERED else _load_builtin(name)


@cache
def _load_builtin(name: str) -> Component:
    if name not in COMPONENTS:
        known = ", ".join((*COMPONENTS, *_REGISTERED))
        raise ParameterError(f"unknown component {name!r}; known: {known}")
    path = FMUS_DIR / name / "component.toml"
    if not path.is_file():
        raise PsmcError(f"the FMU sources are missing: no {path} (reinstall psmc-cosim)")
    return _parse(path)
