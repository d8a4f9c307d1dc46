"""The component declarations (``fmus/<Name>/component.toml``) as Python objects.

One declaration per FMU is the single source of its interface: value references,
names, causality, variability, types, units, start values, allowed ranges and output
dependencies, plus the equations and default experiment its documentation shows. The
build generates both modelDescription.xml files, the C table and the documentation page
from it; the co-simulation master and the CLI read parameter ranges from it. The file is
read by declaration.py, sized to n by sizing.py; here are the objects, and `load` by name.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

from ..errors import ParameterError, PsmcError
from .sizing import MAX_DOF, check_dof, sized


def _fmus_dir():
    """The FMU sources: ``fmus/`` inside the installed package (wheel), else the checkout's
    top-level ``fmus/`` beside the package (editable install, or run from the source tree)."""
    package = Path(__file__).resolve().parents[1]
    installed = package / "fmus"
    return installed if installed.is_dir() else package.parent / "fmus"


FMUS_DIR = _fmus_dir()
COMPONENTS = ("Reference", "Plant", "PSMC", "PID", "SMC", "Monitor", "Envelope")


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
    base: str = ""                # the array's name ("q" of "q[2]"); a scalar's own name
    index: tuple[int, ...] = ()   # 1-based (row, column) of an element; () for a scalar
    dims: tuple[int, ...] = ()    # the array's sizes; () for a scalar (every variable at n = 1)
    shape: tuple[str, ...] = ()   # the declaration's dims: ("n",), ("n", "n") or () (kept at every n)
    per_element: tuple = ()       # the declaration's lists: (("start", (x1, ..., xm)), ...)

    def __post_init__(self):
        if not self.base:
            object.__setattr__(self, "base", self.name)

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
    memory: int = 0  # doubles of model state beyond the variables (instance.h: Instance.mem)
    memory_per_dof: int = 0  # doubles of model state each coordinate beyond the first adds
    n: int = 1  # degrees of freedom: the size of every dims variable (config.h: N_DOF)
    family: str = ""  # the n = 1 component's name ("" for n = 1: the name itself)
    family_token: str = ""  # the n = 1 component's token ("" for n = 1: the token itself)
    declaration: tuple[Variable, ...] = ()  # the unsized variables (() for n = 1: the variables)
    interfaces: tuple[str, ...] = ("cs",)  # "cs" co-simulation, "me" Model Exchange (both: one FMU)
    me_states: tuple[tuple[str, str], ...] = ()  # Model Exchange: (state, its derivative) base names
    event_indicators: tuple[str, ...] = ()  # Model Exchange: the event indicator variables (base names)

    @property
    def model_exchange(self):
        return "me" in self.interfaces

    @property
    def n_states(self):
        """Model Exchange: the number of continuous states (each declared state has n elements)."""
        return sum(len(self.array(s)) for s, _ in self.me_states)

    @property
    def n_event_indicators(self):
        return sum(len(self.array(z)) for z in self.event_indicators)

    def state_pairs(self):
        """Model Exchange: (state Variable, derivative Variable) per continuous state, in the
        order of the state vector x (each declared state's elements in turn)."""
        return [pair for s, d in self.me_states for pair in zip(self.array(s), self.array(d), strict=True)]

    def variable(self, name):
        for v in self.variables:
            if v.name == name:
                return v
        raise ParameterError(f"{self.name} has no variable {name!r}; it has: "
                             + ", ".join(v.name for v in self.variables if v.name != "time"))

    def array(self, base):
        """The element Variables of array ``base`` in slot order (row-major); a scalar's
        one Variable. ParameterError naming the arrays and scalars there are otherwise."""
        elements = [v for v in self.variables if v.base == base]
        if not elements:
            bases = dict.fromkeys(v.base for v in self.variables if v.name != "time")
            raise ParameterError(f"{self.name} has no variable {base!r}; it has: {', '.join(bases)}")
        return elements

    def of(self, causality):
        return [v for v in self.variables if v.causality == causality]

    @property
    def units(self):
        return sorted({v.unit for v in self.variables if v.unit})


_REGISTERED = {}


def register(component: Component) -> None:
    """Make a generated component (a plant spec's) known to `load` by its name."""
    m = _SIZED_NAME.fullmatch(component.name)
    if component.name in COMPONENTS or (m and m["family"] in COMPONENTS):
        raise ParameterError(f"{component.name!r} is the name of a built-in component (or of one sized to n)")
    _REGISTERED[component.name] = component


def load(name: str, n: int = 1) -> Component:
    """The declaration of component ``name``: a registered (generated) one, or one of COMPONENTS,
    sized to ``n`` degrees of freedom (1..MAX_DOF). A built-in's sized name ("Reference2") loads
    as load("Reference", n=2)."""
    check_dof(n)
    if name in _REGISTERED:
        component = _REGISTERED[name]
    elif name in COMPONENTS:
        return _load_builtin(name) if n == 1 else _load_builtin_sized(name, n)
    else:
        component = _load_sized_name(name)
    return component if n == 1 else sized(component, n)


_SIZED_NAME = re.compile(r"(?P<family>[A-Za-z_]\w*?)(?P<n>[1-9][0-9]*)")


def _load_sized_name(name):
    m = _SIZED_NAME.fullmatch(name)
    if m and m["family"] in COMPONENTS:
        k = int(m["n"])
        if not 2 <= k <= MAX_DOF:
            raise ParameterError(f"component {name!r}: {m['family']} sizes to n in 2..{MAX_DOF} "
                                 f"(\"{m['family']}2\" ... \"{m['family']}{MAX_DOF}\"), got n = {k}")
        return _load_builtin_sized(m["family"], k)
    return _load_builtin(name)  # unknown: its error names the known ones


@cache
def _load_builtin_sized(name, n):
    return sized(_load_builtin(name), n)


@cache
def _load_builtin(name: str) -> Component:
    if name not in COMPONENTS:
        known = ", ".join((*COMPONENTS, *_REGISTERED))
        raise ParameterError(f"unknown component {name!r}; known: {known}")
    path = FMUS_DIR / name / "component.toml"
    if not path.is_file():
        raise PsmcError(f"the FMU sources are missing: no {path} (reinstall psmc-cosim)")
    from .declaration import parse  # declaration.py builds the classes defined here

    return parse(path)
