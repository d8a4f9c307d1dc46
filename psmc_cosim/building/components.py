"""The component declarations (``fmus/<Name>/component.toml``) as Python objects.

One declaration per FMU is the single source of its interface: value references,
names, causality, variability, types, units, start values, allowed ranges and output
dependencies, plus the equations and default experiment its documentation shows. The
build generates both modelDescription.xml files, the C table and the documentation page
from it; the co-simulation master and the CLI read parameter ranges from it.
"""
from __future__ import annotations

import hashlib
import itertools
import math
import re
import tomllib
import uuid
from dataclasses import dataclass, field, replace
from functools import cache
from pathlib import Path

from ..errors import ParameterError, PsmcError
from .interfaces import interfaces


def _fmus_dir():
    """The FMU sources: ``fmus/`` inside the installed package (wheel), else the checkout's
    top-level ``fmus/`` beside the package (editable install, or run from the source tree)."""
    package = Path(__file__).resolve().parents[1]
    installed = package / "fmus"
    return installed if installed.is_dir() else package.parent / "fmus"


FMUS_DIR = _fmus_dir()
COMPONENTS = ("Reference", "Plant", "PSMC", "PID", "SMC", "Monitor", "Envelope")
MAX_DOF = 12  # the largest n a component can be sized to
_LIMITS = ("start", "min", "max")  # the values a dims variable may give per element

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


def _parse(path: Path) -> Component:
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
        return replace(component, variables=_expand(component.variables, 1))
    except ParameterError as exc:
        raise ValueError(f"{path}: {exc}") from None


def _element_values(v, flat, count):
    """{start, min, max} of element ``flat`` (0-based) of a dims variable with ``count`` elements."""
    values = {}
    for key, xs in v.per_element:
        if len(xs) not in (1, count):
            raise ParameterError(f"{v.base}: {key} has {len(xs)} values, expected a scalar or {count} "
                                 f"(one per element)")
        values[key] = xs[flat] if len(xs) == count else xs[0]
    return values


def _elements(v, n):
    """(name, index, dims) of each element of declared variable ``v`` at size ``n``, row-major;
    a scalar (or any variable at n = 1) is its own one element."""
    if not v.shape or n == 1:
        return [(v.base, (), ())]
    dims = (n,) * len(v.shape)
    return [(f"{v.base}[{','.join(map(str, idx))}]", idx, dims)
            for idx in itertools.product(*(range(1, k + 1) for k in dims))]


def _expand(declaration, n):
    """The variables of a declaration sized to ``n``: one per element, value references
    consecutive in declaration order (time keeps 0); an element depends on every element of
    each variable its declaration depends on."""
    layout = [(v, _elements(v, n)) for v in declaration]
    names = {v.base: [name for name, _, _ in els] for v, els in layout}
    out = []
    for v, els in layout:
        depends = tuple(e for d in v.depends for e in names.get(d, [d]))
        for flat, (name, index, dims) in enumerate(els):
            out.append(replace(v, name=name, vr=len(out), index=index, dims=dims, depends=depends,
                               **_element_values(v, flat, len(els))))
    return tuple(out)


def check_dof(n):
    """``n`` as a number of degrees of freedom, or ParameterError naming the allowed range."""
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_DOF:
        raise ParameterError(f"n (degrees of freedom) must be an integer in 1..{MAX_DOF}, got {n!r}")
    return n


def sized(component: Component, n: int, name: str | None = None) -> Component:
    """``component``'s declaration sized to ``n`` degrees of freedom: every dims variable an
    array of n (vector) or n x n (matrix) elements, named ``q[i]`` / ``J[i,j]``. Its name is
    ``name``, else the n = 1 name for n = 1 and f"{name}{n}" otherwise (e.g. "Reference2").
    For n = 1 and no name, the n = 1 component itself. Works on generated components too:
    their variables (with ``shape`` and ``per_element`` set) are the declaration."""
    check_dof(n)
    family = component.family or component.name
    declaration = component.declaration or component.variables
    if n == component.n and name in (None, component.name):
        return component
    memory = component.memory - (component.n - 1) * component.memory_per_dof + (n - 1) * component.memory_per_dof
    unsized = component.family_token or component.token
    digest = hashlib.sha256(repr((declaration, memory)).encode()).hexdigest()
    token = unsized if n == 1 else "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"psmc-cosim/{unsized}/n={n}/{digest}")) + "}"
    return replace(component, name=name or (family if n == 1 else f"{family}{n}"), n=n,
                   family="" if n == 1 else family, family_token="" if n == 1 else unsized, token=token, memory=memory,
                   declaration=() if n == 1 else declaration, variables=_expand(declaration, n))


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
    return _parse(path)
