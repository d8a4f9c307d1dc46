"""A plant of the paper's class (1) written as a short TOML spec.

    q̈ = f(q, q̇, t) + b(q, q̇, t)·u + d(t)                      (the true plant, eq. 1)
    q̈ = f̂(q, q̇) + b̂(q, q̇)·u                                  (the controller's model)

The spec names the true plant's parameters and its f, b, d; the controller's model f̂, b̂ with
parameters of its own (the estimates); the operating range of q and q̇; and defaults of the
reference, the initial state and the controller. Expressions are ordinary maths parsed by
`expressions.parse`, which never executes anything. `load` returns a `PlantSpec` or raises
SpecError naming the file, the key and the problem; nothing is built from a rejected spec.

A spec with named coordinates (``q = ["shoulder", "elbow"]`` at the top level) is in vector
form, read by `vector.VectorReader` (its docstring: the general and the manipulator form). Every
spec answers the n-coordinate API of the n-DOF contract (section 5): ``n``, ``coordinates``,
``coordinate_units``, ``ranges``, ``actuator_limits``, ``gains``, ``forms`` (A·q̈ = f + B·u + d)
and ``plant_numeric``, ``model_numeric``, ``model_jacobians`` (`evaluators`); a scalar spec is
n = 1. The scalar attributes (f, b, d, f_hat, b_hat, q_range, qd_range, u_range, actuator) are a
one-coordinate spec's; for n > 1 they are None.

Example (examples/plants/maglev.toml, shortened)::

    name = "Maglev"
    [parameters]
    m = {value = 0.068, unit = "kg", min = 0, min_exclusive = true}
    [plant]
    f = "g"
    b = "-k_m/(m*q**2)"
    [model]
    f = "g_hat"
    b = "-k_hat/(m_hat*q**2)"
    [operating_range]
    q = [0.005, 0.03]
    qd = [-1, 1]
    [actuator]          # optional: the input's physical limits, applied by the Plant FMU and known to the PSMC
    u_min = 0           # u is a coil current squared
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from functools import cached_property, partial
from pathlib import Path

import numpy as np
import sympy

from ..errors import PsmcError
from ..specfile import SpecFile
from .expressions import ExpressionError, parse

Q, QD, T = sympy.symbols("q qd t", real=True)
STATE = {"q": Q, "qd": QD}

# Names a parameter cannot take: the state, time and input, the names of the generated C, C
# keywords and <math.h> functions, and the other variables of the FMU it lives in: the Plant's
# for the plant's parameters, the controllers' (PSMC, SMC) for the model's.
_COMMON = frozenset("""
q qd t u x1 x2 x3 x4 inst out V time
auto break case char const continue default do double else enum extern float for goto if inline int long register
restrict return short signed sizeof static struct switch typedef union unsigned void volatile while
sin cos tan exp log sqrt fabs fmin fmax atan atan2 tanh sinh cosh pow floor ceil isfinite INFINITY NAN
""".split())
RESERVED = {
    "plant": _COMMON | set("""q0 qd0 n_sub qdd u_applied f_contact q_meas qd_meas noise_q_std noise_qd_std noise_seed
                              noise_index q_wall wall_stiffness wall_damping loss_start loss_end""".split()),
    "model": _COMMON | set("""P D c1 c2 c k lambda m_p p pd p0 pd0 s e1 e2 e3 fhat1 dfhat1_dx2 f_smc surface u_max
                              q_d qd_d qdd_d qddd_d""".split()),
}
_IDENTIFIER = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,31}$")
_NAME = re.compile(r"^[A-Z][A-Za-z0-9]{0,31}$")
_GRID = 41  # points per axis of the operating range where b̂ and the expressions are checked


class SpecError(PsmcError):
    """A rejected spec: ``file: key: problem``."""


@dataclass(frozen=True)
class Parameter:
    name: str
    value: float
    unit: str | None = None
    min: float = -math.inf
    max: float = math.inf
    min_exclusive: bool = False
    max_exclusive: bool = False
    description: str = ""


@dataclass(frozen=True)
class Output:
    name: str
    expr: sympy.Expr
    text: str
    unit: str | None = None
    description: str = ""


@dataclass(frozen=True)
class PlantSpec:
    name: str
    description: str
    path: Path
    parameters: dict            # {name: Parameter}, the true plant's
    model_parameters: dict      # {name: Parameter}, the controller's estimates
    f: sympy.Expr
    b: sympy.Expr
    d: sympy.Expr
    f_hat: sympy.Expr
    b_hat: sympy.Expr
    q_range: tuple
    qd_range: tuple
    texts: dict = field(default_factory=dict)      # {"plant.f": source text, ...} for documentation
    outputs: tuple = ()                             # extra Plant outputs (Output)
    units: dict = field(default_factory=dict)       # {"q": "m", "qd": "m/s", "u": "N"}
    reference: dict = field(default_factory=dict)   # Reference parameter defaults
    initial: dict = field(default_factory=dict)     # Plant q0, qd0
    controller: dict = field(default_factory=dict)  # PSMC parameter defaults
    u_range: tuple | None = None                    # operating range of the input (for psmc check)
    actuator: tuple = (-math.inf, math.inf)         # the actuator's physical limits [u_min, u_max]
    # n coordinates (contract section 5); a scalar spec is n = 1 and these follow from the above
    n: int = 1
    coordinates: tuple = ("q",)
    forms: dict = field(default_factory=dict)       # {"plant": Form, "model": Form}: A·q̈ = f + B·u + d
    coordinate_units: dict = field(default_factory=dict)  # {"q": [n units], "qd": [...], "u": [...]}
    ranges: dict = field(default_factory=dict)      # {"q": (n, 2), "qd": (n, 2), "u": (n, 2) or None}
    actuator_limits: object = None                  # (n, 2): [u_min_i, u_max_i]
    gains: dict = field(default_factory=dict)       # {gain name: (n,)}: the spec's [controller] numbers

    def __post_init__(self):
        """The n-coordinate views of a scalar spec (n = 1): its forms, ranges, limits and gains."""
        put = partial(object.__setattr__, self)
        if not self.forms:
            put("forms", {"plant": Form("general", None, sympy.Matrix([self.f]), sympy.Matrix([[self.b]]),
                                        sympy.Matrix([self.d])),
                          "model": Form("general", None, sympy.Matrix([self.f_hat]), sympy.Matrix([[self.b_hat]]))})
        if not self.coordinate_units:
            put("coordinate_units", {k: [self.units[k]] if k in self.units else [None] for k in ("q", "qd", "u")})
        if not self.ranges:
            put("ranges", {"q": np.array([self.q_range], float), "qd": np.array([self.qd_range], float),
                           "u": None if self.u_range is None else np.array([self.u_range], float)})
        if self.actuator_limits is None:
            put("actuator_limits", np.array([self.actuator], float))
        if not self.gains:
            put("gains", {k: np.array([v], float) for k, v in self.controller.items()
                          if isinstance(v, float) and not isinstance(v, bool)})

    @property
    def limited(self):
        """Whether the spec declares an actuator limit (either side finite, on any coordinate)."""
        return bool(np.isfinite(self.actuator_limits).any())

    def symbols(self, which):
        """{name: sympy.Symbol} of the plant's (``"plant"``) or the model's (``"model"``) parameters."""
        params = self.parameters if which == "plant" else self.model_parameters
        return {n: sympy.Symbol(n, real=True) for n in params}

    def values(self, which):
        params = self.parameters if which == "plant" else self.model_parameters
        return {sympy.Symbol(n, real=True): p.value for n, p in params.items()}

    # ------------------------------------------------ the numeric API (contract section 5)
    @cached_property
    def _numeric(self):
        from .evaluators import Evaluators

        return Evaluators(self)

    def plant_numeric(self, t, q, qd):
        """(f (n,), B (n, n), d (n,)) of q̈ = f + B·u + d at (t, q, q̇): A solved out."""
        return self._numeric.plant(t, q, qd)

    def model_numeric(self, q, qd):
        """(f̂ (n,), B̂ (n, n)) of the controller's model q̈ = f̂ + B̂·u: Â solved out."""
        return self._numeric.model(q, qd)

    def model_jacobians(self, q, qd, u):
        """(∂F/∂q, ∂F/∂q̇), each (n, n), of F = f̂ + B̂·u at (q, q̇, u)."""
        return self._numeric.jacobians(q, qd, u)


@dataclass(frozen=True)
class Form:
    """One side (plant or model) in the uniform form A·q̈ = f + B·u + d, as sympy matrices over
    `state_symbols` (n): A None for the general form (A = I); d None for the model. The
    manipulator form M q̈ + C(q, q̇)·q̇ + g = τ + d is A = M, f = −(C·q̇ + g), B = I."""
    kind: str                       # "general" or "manipulator"
    A: sympy.Matrix | None
    f: sympy.Matrix                 # (n, 1)
    B: sympy.Matrix                 # (n, n)
    d: sympy.Matrix | None = None   # (n, 1)


def state_symbols(n):
    """The sympy symbols of q and q̇ for n coordinates: (q,), (qd,) for n = 1 (those of a scalar
    spec), (q_1, ..., q_n), (qd_1, ..., qd_n) for n > 1."""
    if n == 1:
        return (Q,), (QD,)
    return (tuple(sympy.Symbol(f"q_{i + 1}", real=True) for i in range(n)),
            tuple(sympy.Symbol(f"qd_{i + 1}", real=True) for i in range(n)))


def derivative(expr, var):
    """∂expr/∂var, with the derivatives of |x|, sgn, min and max taken almost everywhere
    (DiracDelta → 0, Heaviside(x) → [x > 0]) so that every result prints as C."""
    d = sympy.diff(expr, var)
    d = d.replace(sympy.DiracDelta, lambda *args: sympy.Integer(0))
    return d.replace(sympy.Heaviside, lambda x, *args: sympy.Piecewise((1, x > 0), (0, True)))


def model_partials(spec):
    """f̂, ∂f̂/∂x1, ∂f̂/∂x2, b̂, ∂b̂/∂x1, ∂b̂/∂x2 (x1 = q, x2 = q̇): what plant_model_eval returns."""
    f, b = spec.f_hat, spec.b_hat
    return {"f": f, "df_dx1": derivative(f, Q), "df_dx2": derivative(f, QD),
            "b": b, "db_dx1": derivative(b, Q), "db_dx2": derivative(b, QD)}


# ---------------------------------------------------------------- loading
def load(path) -> PlantSpec:
    """Read and check the spec at ``path``; SpecError names the file, the key and the problem."""
    f = SpecFile.open(path, "plant spec", SpecError)
    if isinstance(f.data.get("plant"), dict) and "urdf" in f.data["plant"]:  # a robot's URDF (urdf_spec)
        from .urdf_spec import UrdfReader

        return UrdfReader(f.path, f.data, SpecError).spec()
    if "q" in f.data:  # named coordinates: the vector form
        from .vector import VectorReader

        return VectorReader(f.path, f.data, SpecError).spec()
    return _Reader(f.path, f.data, SpecError).spec()


class _Reader(SpecFile):
    """Reads one spec's tables, raising SpecError(file: key: problem) at the first problem."""

    TOP = {"name", "description", "parameters", "plant", "model", "operating_range", "units", "reference",
           "initial", "controller", "actuator"}

    def spec(self):
        self.only_keys(self.data, "", self.TOP)
        name = self.data.get("name")
        if not isinstance(name, str) or not _NAME.match(name):
            self.fail("name", f"must be a capitalised identifier such as 'Maglev' (letters, digits), got {name!r}")
        plant, model = self.table("plant", required=True), self.table("model", required=True)
        params = self.parameters("parameters", self.table("parameters", required=True), RESERVED["plant"])
        model_params = self.parameters("model.parameters", self.sub(model, "model", "parameters"), RESERVED["model"])
        clash = sorted(set(params) & set(model_params))
        if clash:
            self.fail(f"model.parameters.{clash[0]}", "has the name of a plant parameter: give the estimate its own "
                                                      "name (e.g. m_hat)")
        plant_symbols = {**STATE, "t": T, **{n: sympy.Symbol(n, real=True) for n in params}}
        model_symbols = {**STATE, **{n: sympy.Symbol(n, real=True) for n in model_params}}
        texts = {}
        exprs = {f"plant.{k}": self.expression(plant, "plant", k, plant_symbols, texts, default="0" if k == "d" else None)
                 for k in ("f", "b", "d")}
        self.only_keys(plant, "plant", {"f", "b", "d", "outputs"})
        self.only_keys(model, "model", {"f", "b", "parameters"})
        for k in ("f", "b"):
            exprs[f"model.{k}"] = self.expression(model, "model", k, model_symbols, texts, hint=(
                "the controller's model depends on q, qd and its own parameters only (not on t or the plant's)"))
        q_range, qd_range, u_range = self.ranges()
        spec = PlantSpec(
            name=name, description=str(self.data.get("description", "")), path=self.path,
            parameters=params, model_parameters=model_params,
            f=exprs["plant.f"], b=exprs["plant.b"], d=exprs["plant.d"],
            f_hat=exprs["model.f"], b_hat=exprs["model.b"], q_range=q_range, qd_range=qd_range, u_range=u_range,
            actuator=self.actuator(),
            texts=texts,
            outputs=self.outputs(plant, plant_symbols), units=self.units(),
            reference=self.numbers("reference"), initial=self.numbers("initial", allowed={"q0", "qd0"}),
            controller=self.numbers("controller"))
        self.check_on_range(spec)
        return spec

    def sub(self, table, key, name):
        return self.table(name, table, f"{key}.{name}")

    def parameters(self, key, table, reserved):
        out = {}
        for name, entry in table.items():
            where = f"{key}.{name}"
            if not _IDENTIFIER.match(name) or name in reserved:
                self.fail(where, "is not a usable parameter name (letters, digits, _; not q, qd, t, u, a C keyword "
                                 "or a variable the FMU already has)")
            entry = entry if isinstance(entry, dict) else {"value": entry}
            self.only_keys(entry, where, {"value", "unit", "min", "max", "min_exclusive", "max_exclusive", "description"})
            if "value" not in entry:
                self.fail(f"{where}.value", "missing")
            p = Parameter(name=name, value=self.number(f"{where}.value", entry["value"]), unit=entry.get("unit"),
                          min=self.bound(f"{where}.min", entry.get("min", -math.inf)),
                          max=self.bound(f"{where}.max", entry.get("max", math.inf)),
                          min_exclusive=bool(entry.get("min_exclusive", False)),
                          max_exclusive=bool(entry.get("max_exclusive", False)),
                          description=str(entry.get("description", "")))
            below = p.value <= p.min if p.min_exclusive else p.value < p.min
            above = p.value >= p.max if p.max_exclusive else p.value > p.max
            if below or above:
                self.fail(f"{where}.value", f"{p.value:g} is outside its range [{p.min:g}, {p.max:g}]")
            out[name] = p
        return out

    def expression(self, table, key, name, symbols, texts, default=None, hint=""):
        where = f"{key}.{name}"
        text = table.get(name, default)
        if text is None:
            self.fail(where, "missing (an expression is required)")
        return self.parsed(where, text, symbols, texts, hint)

    def parsed(self, where, text, symbols, texts, hint=""):
        """The expression ``text`` of entry ``where`` (its source kept in ``texts``); a refusal
        names the entry, with ``hint`` when a symbol is unknown."""
        try:
            expr = parse(text, symbols)
        except ExpressionError as exc:
            self.fail(where, f"{exc}{f' ({hint})' if hint and 'unknown symbol' in str(exc) else ''}")
        texts[where] = text
        return expr

    def outputs(self, plant, symbols):
        table = self.sub(plant, "plant", "outputs")
        out = []
        for name, entry in table.items():
            where = f"plant.outputs.{name}"
            if not _IDENTIFIER.match(name) or name in RESERVED["plant"] or name in symbols:
                self.fail(where, "is not a usable output name")
            entry = entry if isinstance(entry, dict) else {"expr": entry}
            self.only_keys(entry, where, {"expr", "unit", "description"})
            texts = {}
            expr = self.expression(entry, where.rpartition(".")[0] + f".{name}", "expr", symbols, texts)
            out.append(Output(name=name, expr=expr, text=entry["expr"], unit=entry.get("unit"),
                              description=str(entry.get("description", ""))))
        return tuple(out)

    def ranges(self):
        table = self.table("operating_range", required=True)
        self.only_keys(table, "operating_range", {"q", "qd", "u"})
        ranges = []
        for name in ("q", "qd", "u"):
            value = table.get(name)
            if name == "u" and value is None:  # optional: psmc check then skips the reaching condition
                ranges.append(None)
                continue
            ranges.append(self.interval(f"operating_range.{name}", value))
        return tuple(ranges)

    def actuator(self):
        """[actuator] u_min, u_max: the physical limits of the input (each optional, finite, u_min < u_max)."""
        table = self.table("actuator")
        self.only_keys(table, "actuator", {"u_min", "u_max"})
        lo = self.number("actuator.u_min", table["u_min"]) if "u_min" in table else -math.inf
        hi = self.number("actuator.u_max", table["u_max"]) if "u_max" in table else math.inf
        if not lo < hi:
            self.fail("actuator.u_min", f"{lo:g} must be < actuator.u_max {hi:g}")
        return lo, hi

    def units(self):
        table = self.table("units")
        self.only_keys(table, "units", {"q", "qd", "u"})
        return {k: str(v) for k, v in table.items()}

    def numbers(self, key, allowed=None):
        table = self.table(key)
        if allowed is not None:
            self.only_keys(table, key, allowed)
        return {k: (v if isinstance(v, str) else self.number(f"{key}.{k}", v)) for k, v in table.items()}

    def check_on_range(self, spec):
        """Every expression finite on the operating range (t in [0, 10] s), and b̂ bounded away
        from 0 there with one sign (eq. 12 divides by ∂f̂1/∂x4 = b̂·D)."""
        grid_q, grid_qd = np.meshgrid(np.linspace(*spec.q_range, _GRID), np.linspace(*spec.qd_range, _GRID))
        for key, expr, which in (("plant.f", spec.f, "plant"), ("plant.b", spec.b, "plant"), ("plant.d", spec.d, "plant"),
                                 ("model.f", spec.f_hat, "model"), ("model.b", spec.b_hat, "model")):
            values = evaluate(expr, spec.values(which), grid_q, grid_qd, np.linspace(0.0, 10.0, _GRID)[:, None])
            if not np.isfinite(values).all():
                i = np.unravel_index(np.argmin(np.isfinite(values)), values.shape)
                self.fail(key, f"not finite at q = {grid_q[i]:g}, qd = {grid_qd[i]:g} inside the operating range")
            if key == "model.b" and not (np.all(values > 0) or np.all(values < 0)):
                i = np.unravel_index(np.argmin(np.abs(values)), values.shape)
                self.fail(key, f"b̂ reaches 0 (or changes sign) at q = {grid_q[i]:g}, qd = {grid_qd[i]:g} inside the "
                               "operating range: the law (12) divides by b̂·D")


def evaluate(expr, values, q, qd, t=0.0):
    """``expr`` with parameter ``values`` ({Symbol: float}) at arrays q, qd (and t), as numpy
    (sympy's lambdify of an expression that `expressions.parse` built)."""
    fn = sympy.lambdify((Q, QD, T), expr.subs(values), modules="numpy")
    with np.errstate(all="ignore"):
        return np.broadcast_to(np.asarray(fn(q, qd, t), dtype=float), np.broadcast_shapes(np.shape(q), np.shape(t)))
