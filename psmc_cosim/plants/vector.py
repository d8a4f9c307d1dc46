r"""A plant spec with n named coordinates ($1 \le n \le 12$, MAX_COORDINATES): a robot arm, a vehicle.

A spec is in vector form when it names its coordinates at the top level:

```toml
name = "Arm2"
q = ["shoulder", "elbow"]                  # the coordinates, in order
units = { q = "rad", qd = "rad/s", u = ["N.m", "N.m"] }   # one for all, or one per coordinate
```

Expressions name coordinate i by its name (``shoulder``) and its velocity by ``qd_<name>``
(``qd_shoulder``); the plant's may also use ``t``. A coordinate's name is an identifier that is
not a reserved name of the spec (q, qd, t, u, C keywords, the FMUs' variables, ``q_<k>``,
``qd_<k>``, ``x1_<k>``, ``x2_<k>`` for integers k) nor a parameter's, and does not start
with ``qd_``.

The plant ([plant]) and the controller's model ([model]) are each written in one of two forms,
mapped to the uniform form $A \ddot q = f + B u + d$ of the generated C (contract section 3):

* general: ``f`` a list of n expressions, ``B`` an $n \times n$ list of lists (rows); the plant's ``d``
  (n expressions, default 0) is an acceleration: $A = I$, $\ddot q = f + B u + d$;
* manipulator: ``M`` ($n \times n$, of q only in the model), the Coriolis/centrifugal term either as
  the vector ``c`` $= C(q, \dot q) \dot q$ or as the matrix ``C``, gravity ``g`` (each default 0), the
  plant's ``d`` a torque: $M \ddot q + c + g = u + d$, i.e. $A = M$, $f = -(c + g)$, $B = I$
  (so $\ddot q = -M^{-1}(c + g) + M^{-1} u + M^{-1} d$).

Per coordinate, each entry below takes one value for every coordinate or a list of n:
``[operating_range]`` q, qd, u (a [low, high] or a list of n of them), ``[actuator]`` u_min,
u_max, ``[reference]`` (shape, amplitude, period, offset, ...: each joint its own),
``[initial]`` q0, qd0 and ``[controller]`` (the spec's own gains: c1, c2, k, ...).

Checks on the operating range, as for a scalar spec: every entry finite, and the matrices the
law inverts ($\hat B$ in the general form, $\hat M$ in the manipulator form; the plant's $M$ too) with a
determinant of one sign, never 0. The sample: for $n = 1$ the scalar grid ($41 \times 41$ of $q, \dot q$);
for $n = 2$ a full grid of 9 values per axis of $(q, \dot q)$ (6561 points); for $n \ge 3$ the box's
centre and 4000 uniform random points (seed 0): a sample, not a proof. t takes 5 values in
[0, 10] s. Then the proofs of `range_proofs`: $M$ and $\hat M$ symmetric as written, and the inverted
matrices nonsingular on the whole range (interval branch and bound: refused with the point
where one is singular, a warning on stderr when neither is shown within 2 s). A
``[controller]`` gain is held to the PSMC's declared range (`reader`). A one-coordinate spec
in vector form is the scalar spec it spells (the same expressions, numbers and C).
"""
from __future__ import annotations

import math
import re
from typing import TYPE_CHECKING

import numpy as np
import sympy

from . import range_checks, scalar
from .dynamics import Expressions
from .reader import SpecReader, as_written, numeric_gains
from .spec import IDENTIFIER, RESERVED, Form, PlantSpec, T
from .symbols import element, state_symbols

if TYPE_CHECKING:
    from collections.abc import Collection, Mapping

MAX_COORDINATES = 12
"""The most coordinates a vector spec may name (its ``q`` list)."""
_INTERNAL = re.compile(r"^(q|qd|x1|x2|u)_[0-9]+$")
_FORMS = {"general": {"f", "B", "d"}, "manipulator": {"M", "c", "C", "g", "d"}}
TOP = scalar.TOP | {"q"}


class VectorReader(SpecReader):
    """Reads a spec in vector form (``q = [...]`` at the top level); see the module docstring."""

    def spec(self) -> PlantSpec:
        """Read the whole spec (SpecError, through `reader.SpecReader.fail`, at its first problem).

        Returns:
            The `PlantSpec` of the file: its tables read, its expressions parsed, the checks on the operating range passed.
        """
        self.only_keys(self.data, "", TOP)
        name = self.spec_name("Arm")
        plant, model = self.table("plant", required=True), self.table("model", required=True)
        params = self.parameters("parameters", self.table("parameters", required=True), RESERVED["plant"])
        model_params = self.parameters("model.parameters", self.sub(model, "model", "parameters"), RESERVED["model"])
        self.coords = self.coordinates(set(params) | set(model_params))
        for key, names in (("parameters", params), ("model.parameters", model_params)):
            for p in names:
                if _INTERNAL.match(p):
                    self.fail(f"{key}.{p}", "is not a usable parameter name (q_<k>, qd_<k>, x1_<k>, x2_<k> are "
                                            "the generated code's)")
        self.distinct(params, model_params)
        n = len(self.coords)
        qs, qds = state_symbols(n)
        state = {c: qs[i] for i, c in enumerate(self.coords)} | {f"qd_{c}": qds[i] for i, c in enumerate(self.coords)}
        psym = state | {"t": T} | {p: sympy.Symbol(p, real=True) for p in params}
        msym = state | {p: sympy.Symbol(p, real=True) for p in model_params}
        texts = {}
        forms = {"plant": self.form(plant, "plant", psym, texts, {"outputs"}),
                 "model": self.form(model, "model", msym, texts, {"parameters"})}
        if forms["model"].A is not None and forms["model"].A.free_symbols & set(qds):
            self.fail("model.M", "depends on a velocity: the model's mass matrix is a function of q only")
        ranges, limits, units = self.vector_ranges(n), self.limits(n), self.vector_units(n)
        per = self.tables(n)
        spec = PlantSpec(
            name=name, description=str(self.data.get("description", "")), path=self.path,
            coordinates=tuple(self.coords), dynamics=Expressions(forms), ranges=ranges, actuator_limits=limits,
            units=units, gains=numeric_gains(per["controller"]), parameters=params, model_parameters=model_params,
            texts=texts, outputs=self.outputs(plant, psym), reference=as_written(per["reference"], n),
            initial=as_written(per["initial"], n), controller=as_written(per["controller"], n), slices=self.slice_count())
        range_checks.check_on_range(self, spec)
        self.check_slices(spec)
        return spec

    def coordinates(self, parameters: Collection[str]) -> list[str]:
        """The top-level ``q`` list, checked.

        Args:
            parameters: The names of the spec's parameters (plant's and model's), which no coordinate may take.

        Returns:
            The coordinates' names: 1 to MAX_COORDINATES distinct identifiers, none reserved.
        """
        names = self.data.get("q")
        if not isinstance(names, list) or not names:
            self.fail("q", f"must be a list of coordinate names such as [\"shoulder\", \"elbow\"], got {names!r}")
        if len(names) > MAX_COORDINATES:
            self.fail("q", f"{len(names)} coordinates: at most {MAX_COORDINATES} are supported")
        for i, c in enumerate(names):
            where = f"q[{i + 1}]"
            if not isinstance(c, str) or not IDENTIFIER.match(c):
                self.fail(where, f"must be an identifier (letters, digits, _), got {c!r}")
            if c in RESERVED["plant"] | RESERVED["model"] or _INTERNAL.match(c) or c.startswith("qd_"):
                self.fail(where, f"{c!r} is a reserved name (q, qd, t, u, C keywords, the FMUs' variables, "
                                 "q_<k>, qd_<k>, x1_<k>, x2_<k>, a name starting with qd_)")
            if c in parameters or f"qd_{c}" in parameters:
                self.fail(where, f"{c!r} is also a parameter's name (or qd_{c} is)")
        if len(set(names)) != len(names):
            self.fail("q", f"names a coordinate twice: {names!r}")
        return list(names)

    # ------------------------------------------------------------ the two forms
    def form(self, table: dict, key: str, symbols: Mapping[str, sympy.Symbol], texts: dict[str, str],
             extra: set[str]) -> Form:
        r"""The [plant] or [model] table as a `spec.Form`: manipulator when it has ``M``, else general.

        Args:
            table: The table's contents.
            key: ``plant`` or ``model``.
            symbols: {name: sympy.Symbol} its expressions may use.
            texts: {entry key: text as written}, filled with each entry read.
            extra: The further keys the table may hold (``outputs``, ``parameters``).

        Returns:
            The side in the uniform form $A \ddot q = f + B u + d$ ($A$ None for the general form).
        """
        kind = "manipulator" if "M" in table else "general"
        allowed = (_FORMS[kind] - ({"d"} if key == "model" else set())) | extra
        self.only_keys(table, key, allowed)
        n = len(self.coords)
        if kind == "general":
            f = self.exprs(table, key, "f", symbols, texts, n)
            B = self.matrix(table, key, "B", symbols, texts, n)
            A = None
        else:
            if "c" in table and "C" in table:
                self.fail(f"{key}.C", "give the Coriolis/centrifugal term either as the vector c or the matrix C")
            A = self.matrix(table, key, "M", symbols, texts, n)
            if "C" in table:
                _, qds = state_symbols(n)
                c = self.matrix(table, key, "C", symbols, texts, n) * sympy.Matrix(qds)
            else:
                c = self.exprs(table, key, "c", symbols, texts, n, default="0")
            g = self.exprs(table, key, "g", symbols, texts, n, default="0")
            f, B = -(c + g), sympy.eye(n)
        d = self.exprs(table, key, "d", symbols, texts, n, default="0") if key == "plant" else None
        return Form(kind, A, f, B, d)

    def entry(self, key: str, text: str | float, symbols: Mapping[str, sympy.Symbol], texts: dict[str, str],
              hint: str = "") -> sympy.Expr:
        """One expression of the spec, parsed.

        Args:
            key: The entry's key (``plant.f[1]``), named by a failure.
            text: The expression (a number is taken as its text).
            symbols: {name: sympy.Symbol} it may use.
            texts: {entry key: text as written}, filled with this entry.
            hint: What a failure adds on the names it may use.

        Returns:
            The sympy expression.
        """
        if isinstance(text, (int, float)) and not isinstance(text, bool):
            text = repr(text)
        return self.parsed(key, text, symbols, texts, hint)

    def _hint(self, key):
        c = self.coords[0]
        return (f"coordinates are named {', '.join(self.coords)}, velocities qd_{c}, ...; "
                + ("the model depends on the state and its own parameters only" if key.startswith("model")
                   else "t is time"))

    def exprs(self, table: dict, key: str, name: str, symbols: Mapping[str, sympy.Symbol], texts: dict[str, str], n: int,
              default: str | None = None) -> sympy.Matrix:
        r"""A list of n expressions of a table.

        Args:
            table: The [plant] or [model] table.
            key: ``plant`` or ``model``.
            name: The list's key in the table (``f``, ``c``, ``g``, ``d``).
            symbols: {name: sympy.Symbol} its expressions may use.
            texts: {entry key: text as written}, filled with each entry.
            n: The number of coordinates.
            default: Each expression when the list is absent (None: the list is required).

        Returns:
            The $n \times 1$ sympy Matrix.
        """
        where = f"{key}.{name}"
        value = table.get(name, [default] * n if default is not None else None)
        if value is None:
            self.fail(where, f"missing (a list of {n} expressions is required)")
        if not isinstance(value, list) or len(value) != n:
            self.fail(where, f"must be a list of {n} expressions (one per coordinate), got "
                             f"{len(value) if isinstance(value, list) else repr(value)}")
        return sympy.Matrix([self.entry(f"{where}[{i + 1}]", v, symbols, texts, self._hint(key))
                             for i, v in enumerate(value)])

    def matrix(self, table: dict, key: str, name: str, symbols: Mapping[str, sympy.Symbol], texts: dict[str, str],
               n: int) -> sympy.Matrix:
        r"""An $n \times n$ matrix of a table, a list of n rows of n expressions.

        Args:
            table: The [plant] or [model] table.
            key: ``plant`` or ``model``.
            name: The matrix's key in the table (``B``, ``M``, ``C``).
            symbols: {name: sympy.Symbol} its expressions may use.
            texts: {entry key: text as written}, filled with each entry.
            n: The number of coordinates.

        Returns:
            The $n \times n$ sympy Matrix.
        """
        where = f"{key}.{name}"
        rows = table.get(name)
        if rows is None:
            self.fail(where, f"missing (a {n} x {n} matrix: a list of {n} rows of {n} expressions)")
        if not isinstance(rows, list) or len(rows) != n:
            self.fail(where, f"must be a {n} x {n} matrix (a list of {n} rows), got "
                             f"{f'{len(rows)} rows' if isinstance(rows, list) else repr(rows)}")
        for i, row in enumerate(rows):
            if not isinstance(row, list) or len(row) != n:
                self.fail(f"{where}[{i + 1}]", f"must be a row of {n} expressions (the matrix is square, "
                                               f"{n} x {n}), got {len(row) if isinstance(row, list) else repr(row)}")
        return sympy.Matrix([[self.entry(f"{where}[{i + 1},{j + 1}]", v, symbols, texts, self._hint(key))
                              for j, v in enumerate(row)] for i, row in enumerate(rows)])

    # ------------------------------------------------------------ per-coordinate tables
    def limits(self, n: int) -> np.ndarray:
        r"""The [actuator] limits, checked ($u_{min} < u_{max}$).

        Args:
            n: The number of coordinates.

        Returns:
            An (n, 2) array of [u_min, u_max] per coordinate ($\pm$ inf when absent).
        """
        table = self.table("actuator")
        self.only_keys(table, "actuator", {"u_min", "u_max"})
        lo = self.per("actuator.u_min", table["u_min"], n) if "u_min" in table else [-math.inf] * n
        hi = self.per("actuator.u_max", table["u_max"], n) if "u_max" in table else [math.inf] * n
        for i, (a, b) in enumerate(zip(lo, hi)):
            if not a < b:
                self.fail(element("actuator.u_min", i, n), f"{a:g} must be < {element('actuator.u_max', i, n)} {b:g}")
        return np.array([lo, hi], float).T
