"""The component declarations (``fmus/<Name>/component.toml``) as Python objects: Variable,
Experiment, Component, and a generated C file held in memory (SourceText).

One declaration per FMU is the single source of its interface: value references,
names, causality, variability, types, units, start values, allowed ranges and output
dependencies, plus the equations and default experiment its documentation shows. The
build generates both modelDescription.xml files, the C table and the documentation page
from it; the co-simulation master and the CLI read parameter ranges from it. The file is
read by declaration.py, sized to n by sizing.py, and components are found by name in a
registry (registry.py). This module imports none of them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ParameterError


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
class SourceText:
    """A generated C file held in memory (a plant spec's dynamics): its name in the FMU's
    sources/ folder and its text. A Component's ``sources`` holds it beside the files on disk."""
    name: str
    text: str

    def read_bytes(self):
        return self.text.encode("utf-8")


@dataclass(frozen=True)
class Component:
    name: str
    description: str
    directory: Path
    sources: tuple[Path | SourceText, ...]  # the C files compiled, the last the model's own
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
