r"""A plant of the paper's class (1) written as a short TOML spec.

$$\ddot q = f(q, \dot q, t) + b(q, \dot q, t)\, u + d(t) \quad \text{(the true plant, eq. 1)}, \qquad
\ddot q = \hat f(q, \dot q) + \hat b(q, \dot q)\, u \quad \text{(the controller's model)}.$$

The spec names the true plant's parameters and its $f$, $b$, $d$; the controller's model $\hat f$, $\hat b$ with
parameters of its own (the estimates); the operating range of $q$ and $\dot q$; and defaults of the
reference, the initial state and the controller. Expressions are ordinary maths parsed by
`expressions.parse`, which never executes anything. `load.load` returns a `PlantSpec` or raises
SpecError naming the file, the key and the problem; nothing is built from a rejected spec.

A spec with named coordinates (``q = ["shoulder", "elbow"]`` at the top level) is in vector
form, read by `vector.VectorReader` (its docstring: the general and the manipulator form); a
robot's URDF by `urdf_spec.UrdfReader`; the scalar form above by `scalar.ScalarReader`. Every
spec is the same object, a `PlantSpec` of n coordinates (n-DOF contract, section 5): ``n``,
``coordinates``, ``units`` (``coordinate_units``), ``ranges``, ``actuator_limits``, ``gains``,
``sample_time``, and its ``dynamics``, a strategy: `dynamics.Expressions` (the sympy forms
$A \ddot q = f + B u + d$, ``forms``) or `robot_dynamics.Robot` (a URDF's chains). The numeric API
``plant_numeric``, ``model_numeric``, ``model_jacobians`` asks the dynamics. A scalar spec is
$n = 1$; the scalar attributes (f, b, d, f_hat, b_hat, q_range, qd_range, u_range, actuator) are
a one-coordinate spec's, read from the n-coordinate form (None for several coordinates or a robot).

Example (examples/plants/maglev.toml, shortened):

```toml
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
```
"""
from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

import numpy as np
import sympy

from ..errors import PsmcError
from .symbols import QD, STATE, Q, T, derivative, evaluate, state_symbols

__all__ = ["Q", "QD", "T", "STATE", "RESERVED", "SpecError", "Parameter", "Output", "Form", "PlantSpec",
           "derivative", "evaluate", "state_symbols", "model_partials"]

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
IDENTIFIER = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,31}$")   # a parameter's, an output's or a coordinate's name
NAME = re.compile(r"^[A-Z][A-Za-z0-9]{0,31}$")             # a spec's name


class SpecError(PsmcError):
    """A rejected spec: ``file: key: problem``."""


@dataclass(frozen=True)
class Parameter:
    """A parameter of the plant or of the model: its value, unit and the range [min, max] it must lie in
    (an end open when its ``*_exclusive`` is set)."""
    name: str
    """The parameter's name (an identifier, not in `RESERVED`)."""
    value: float
    """Its value."""
    unit: str | None = None
    """Its unit, or None."""
    min: float = -math.inf
    """The lower end of its allowed range."""
    max: float = math.inf
    """The upper end of its allowed range."""
    min_exclusive: bool = False
    """Whether ``min`` itself is excluded."""
    max_exclusive: bool = False
    """Whether ``max`` itself is excluded."""
    description: str = ""
    """A line of prose for the documentation."""


@dataclass(frozen=True)
class Output:
    """An extra output of the Plant FMU: the expression ``expr`` (parsed from ``text``) with its unit and description."""
    name: str
    """The output's name (an identifier)."""
    expr: sympy.Expr
    """The parsed expression over the state, time and the plant's parameters."""
    text: str
    """The expression's source text, as the spec writes it."""
    unit: str | None = None
    """Its unit, or None."""
    description: str = ""
    """A line of prose for the documentation."""


@dataclass(frozen=True)
class Form:
    r"""One side (plant or model) in the uniform form $A \ddot q = f + B u + d$, as sympy matrices over
    `state_symbols` (n): A None for the general form ($A = I$); d None for the model. The
    manipulator form $M \ddot q + C(q, \dot q) \dot q + g = \tau + d$ is $A = M$, $f = -(C \dot q + g)$, $B = I$."""
    kind: str
    """``"general"``, ``"manipulator"`` (or ``"urdf"``: a robot's, no expressions)."""
    A: sympy.Matrix | None
    r"""The (n, n) matrix multiplying $\ddot q$, or None for $A = I$."""
    f: sympy.Matrix
    """The (n, 1) drift."""
    B: sympy.Matrix
    """The (n, n) input matrix."""
    d: sympy.Matrix | None = None
    """The (n, 1) disturbance, or None (the model)."""


SCALARS = ("f", "b", "d", "f_hat", "b_hat")


@dataclass(frozen=True)
class PlantSpec:
    """A plant of n coordinates: what the readers return, the same object for every form."""
    name: str
    """The spec's name (capitalised identifier, the FMUs' prefix)."""
    description: str
    """A line of prose about the plant."""
    path: Path
    """The spec file it was read from."""
    coordinates: tuple
    """The n coordinates' names: ``("q",)`` for a scalar spec."""
    dynamics: object
    """The strategy: `dynamics.Expressions` or `robot_dynamics.Robot`."""
    ranges: dict
    """The operating range: ``{"q": (n, 2), "qd": (n, 2), "u": (n, 2) or None}``."""
    actuator_limits: np.ndarray
    """(n, 2): ``[u_min_i, u_max_i]``, the actuator's physical limits."""
    units: dict = field(default_factory=dict)
    """``{"q": [n units or None], "qd": [...], "u": [...]}``."""
    gains: dict = field(default_factory=dict)
    """``{gain name: (n,)}``: the spec's ``[controller]`` numbers."""
    sample_time: float | None = None
    """The step h the gains were chosen for (``[controller] sample_time``), or None."""
    parameters: dict = field(default_factory=dict)
    """``{name: Parameter}``, the true plant's."""
    model_parameters: dict = field(default_factory=dict)
    """``{name: Parameter}``, the controller's estimates."""
    texts: dict = field(default_factory=dict)
    """``{"plant.f": source text, ...}`` for documentation."""
    outputs: tuple = ()
    """Extra Plant outputs (`Output`)."""
    reference: dict = field(default_factory=dict)
    """Reference parameter defaults ($n = 1$: numbers, else lists)."""
    initial: dict = field(default_factory=dict)
    """Plant ``q0``, ``qd0``."""
    controller: dict = field(default_factory=dict)
    """PSMC parameter defaults, as the spec writes them."""
    slices: int | None = None
    """``[operating_range] slices``: the reference's tube cut into this many time slices, the operating
    set the union of their boxes (`slices.slices_of`), or None (the box alone)."""
    switching: bool = False
    r"""``[operating_range] switching``: the input set is each slice's u box plus $\hat M(q) Z$,
    $Z = \{\lvert z_j \rvert \le h k_j\}$ (`slices.switching_mass`), not the u box alone."""
    memo: dict = field(default_factory=dict, init=False, repr=False, compare=False)
    """What is derived from the spec and costly, computed once per spec object by the module that owns it
    (``"slices"``: `slices.slices_of`). Not an init field: `dataclasses.replace` starts a copy with an empty one."""

    @property
    def n(self) -> int:
        """The number of coordinates."""
        return len(self.coordinates)

    @property
    def forms(self) -> dict[str, Form]:
        r"""{"plant": Form, "model": Form}: $A \ddot q = f + B u + d$ (kind "urdf" for a robot's)."""
        return self.dynamics.forms

    @property
    def coordinate_units(self) -> dict:
        """{"q": [n units], "qd": [...], "u": [...]} (the same as ``units``)."""
        return self.units

    @property
    def limited(self) -> bool:
        """Whether the spec declares an actuator limit (either side finite, on any coordinate)."""
        return bool(np.isfinite(self.actuator_limits).any())

    def symbols(self, which: str) -> dict[str, sympy.Symbol]:
        """The parameters of the plant or of the model as sympy symbols.

        Args:
            which: ``"plant"`` for the true plant's parameters; anything else: the model's.

        Returns:
            ``{name: sympy.Symbol}`` (real symbols).
        """
        params = self.parameters if which == "plant" else self.model_parameters
        return {n: sympy.Symbol(n, real=True) for n in params}

    def values(self, which: str) -> dict[sympy.Symbol, float]:
        """The parameters' values keyed by their sympy symbols.

        Args:
            which: ``"plant"`` for the true plant's parameters; anything else: the model's.

        Returns:
            ``{sympy.Symbol: value}``.
        """
        params = self.parameters if which == "plant" else self.model_parameters
        return {sympy.Symbol(n, real=True): p.value for n, p in params.items()}

    def digest(self) -> str:
        """sha256 of the spec's bytes and of the files its dynamics reads (the FMUs' token).

        Returns:
            The hex digest.
        """
        h = hashlib.sha256(self.path.read_bytes())
        for path in self.dynamics.files():
            h.update(path.read_bytes())
        return h.hexdigest()

    # ------------------------------------------------ a one-coordinate spec's scalars
    @cached_property
    def scalars(self) -> dict:
        """{f, b, d, f_hat, b_hat}: a one-coordinate spec's expressions (A solved out); {} else."""
        return self.dynamics.scalars() if self.n == 1 else {}

    f = property(lambda self: self.scalars.get("f"), doc=r"$n = 1$: the plant's $f$ (of $\ddot q = f + b u + d$)")
    b = property(lambda self: self.scalars.get("b"), doc="$n = 1$: the plant's $b$")
    d = property(lambda self: self.scalars.get("d"), doc="$n = 1$: the plant's $d$")
    f_hat = property(lambda self: self.scalars.get("f_hat"), doc=r"$n = 1$: the model's $\hat f$")
    b_hat = property(lambda self: self.scalars.get("b_hat"), doc=r"$n = 1$: the model's $\hat b$")

    def _first(self, values):
        return None if values is None or self.n != 1 else tuple(float(x) for x in values[0])

    q_range = property(lambda self: self._first(self.ranges["q"]), doc="$n = 1$: (low, high) of q")
    qd_range = property(lambda self: self._first(self.ranges["qd"]), doc=r"$n = 1$: (low, high) of $\dot q$")
    u_range = property(lambda self: self._first(self.ranges["u"]), doc="$n = 1$: (low, high) of u, or None")
    actuator = property(lambda self: self._first(self.actuator_limits), doc="$n = 1$: (u_min, u_max)")

    def with_scalars(self, **exprs: sympy.Expr) -> PlantSpec:
        """A copy of this one-coordinate spec with some of its expressions replaced.

        Args:
            **exprs: Any of f, b, d, f_hat, b_hat (sympy over q, qd, t); the dynamics is rebuilt from them.

        Returns:
            The new spec.
        """
        return replace(self, dynamics=type(self.dynamics).scalar(**(self.scalars | exprs)))

    # ------------------------------------------------ the numeric API (contract section 5)
    @cached_property
    def numeric(self) -> object:
        """The dynamics' evaluators (built once): plant, model, jacobians (`evaluators.Evaluators` or a robot's)."""
        return self.dynamics.numeric(self)

    def plant_numeric(self, t: float, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r"""The true plant's terms of $\ddot q = f + B u + d$ at a point, A solved out.

        Args:
            t: Time (s).
            q: (n,) positions.
            qd: (n,) velocities.

        Returns:
            ``(f (n,), B (n, n), d (n,))``.
        """
        return self.numeric.plant(t, q, qd)

    def model_numeric(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r"""The controller's model $\ddot q = \hat f + \hat B u$ at a point, $\hat A$ solved out.

        Args:
            q: (n,) positions.
            qd: (n,) velocities.

        Returns:
            $(\hat f, \hat B)$: (n,) and (n, n).
        """
        return self.numeric.model(q, qd)

    def model_jacobians(self, q: np.ndarray, qd: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r"""The model's Jacobians $\partial F/\partial q$, $\partial F/\partial \dot q$ of $F = \hat f + \hat B u$ at a point.

        Args:
            q: (n,) positions.
            qd: (n,) velocities.
            u: (n,) inputs.

        Returns:
            $(\partial F/\partial q, \partial F/\partial \dot q)$, each (n, n).
        """
        return self.numeric.jacobians(q, qd, u)


def model_partials(spec: PlantSpec) -> dict[str, sympy.Expr]:
    r"""The model's $\hat f$, $\hat b$ and their partials in $x_1 = q$, $x_2 = \dot q$, of a one-coordinate spec.

    Args:
        spec: A one-coordinate spec.

    Returns:
        ``{"f", "df_dx1", "df_dx2", "b", "db_dx1", "db_dx2"}``: sympy expressions.
    """
    f, b = spec.f_hat, spec.b_hat
    return {"f": f, "df_dx1": derivative(f, Q), "df_dx2": derivative(f, QD),
            "b": b, "db_dx1": derivative(b, Q), "db_dx2": derivative(b, QD)}
