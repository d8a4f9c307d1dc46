"""A plant spec with n named coordinates (1 <= n <= MAX_COORDINATES = 12): a robot arm, a vehicle.

A spec is in vector form when it names its coordinates at the top level::

    name = "Arm2"
    q = ["shoulder", "elbow"]                  # the coordinates, in order
    units = { q = "rad", qd = "rad/s", u = ["N.m", "N.m"] }   # one for all, or one per coordinate

Expressions name coordinate i by its name (``shoulder``) and its velocity by ``qd_<name>``
(``qd_shoulder``); the plant's may also use ``t``. A coordinate's name is an identifier that is
not a reserved name of the spec (q, qd, t, u, C keywords, the FMUs' variables, ``q_<k>``,
``qd_<k>``, ``x1_<k>``, ``x2_<k>`` for integers k) nor a parameter's, and does not start
with ``qd_``.

The plant ([plant]) and the controller's model ([model]) are each written in one of two forms,
mapped to the uniform form A·q̈ = f + B·u + d of the generated C (contract section 3):

* general: ``f`` a list of n expressions, ``B`` an n x n list of lists (rows); the plant's ``d``
  (n expressions, default 0) is an acceleration: A = I, q̈ = f + B·u + d;
* manipulator: ``M`` (n x n, of q only in the model), the Coriolis/centrifugal term either as
  the vector ``c`` = C(q, q̇)·q̇ or as the matrix ``C``, gravity ``g`` (each default 0), the
  plant's ``d`` a torque: M·q̈ + c + g = u + d, i.e. A = M, f = −(c + g), B = I
  (so q̈ = −M⁻¹(c + g) + M⁻¹u + M⁻¹d).

Per coordinate, each entry below takes one value for every coordinate or a list of n:
``[operating_range]`` q, qd, u (a [low, high] or a list of n of them), ``[actuator]`` u_min,
u_max, ``[reference]`` (shape, amplitude, period, offset, ...: each joint its own),
``[initial]`` q0, qd0 and ``[controller]`` (the spec's own gains: c1, c2, k, ...).

Checks on the operating range, as for a scalar spec: every entry finite, and the matrices the
law inverts (B̂ in the general form, M̂ in the manipulator form; the plant's M too) with a
determinant of one sign, never 0. The sample: for n = 1 the scalar grid (41 x 41 of q, q̇);
for n = 2 a full grid of 9 values per axis of (q, q̇) (6561 points); for n >= 3 the box's
centre and 4000 uniform random points (seed 0): a sample, not a proof. t takes 5 values in
[0, 10] s. A one-coordinate spec in vector form is the scalar spec it spells (the same
expressions, numbers and C).
"""
from __future__ import annotations

import math
import re

import numpy as np
import sympy

from .spec import RESERVED, T, Form, PlantSpec, _Reader, state_symbols

MAX_COORDINATES = 12
_INTERNAL = re.compile(r"^(q|qd|x1|x2|u)_[0-9]+$")
_FORMS = {"general": {"f", "B", "d"}, "manipulator": {"M", "c", "C", "g", "d"}}
PER_COORDINATE = ("reference", "initial", "controller")


class VectorReader(_Reader):
    """Reads a spec in vector form (``q = [...]`` at the top level); see the module docstring."""

    TOP = _Reader.TOP | {"q"}

    def spec(self):
        self.only_keys(self.data, "", self.TOP)
        name = self.data.get("name")
        if not isinstance(name, str) or not re.match(r"^[A-Z][A-Za-z0-9]{0,31}$", name):
            self.fail("name", f"must be a capitalised identifier such as 'Arm' (letters, digits), got {name!r}")
        plant, model = self.table("plant", required=True), self.table("model", required=True)
        params = self.parameters("parameters", self.table("parameters", required=True), RESERVED["plant"])
        model_params = self.parameters("model.parameters", self.sub(model, "model", "parameters"), RESERVED["model"])
        self.coords = self.coordinates(set(params) | set(model_params))
        for key, names in (("parameters", params), ("model.parameters", model_params)):
            for p in names:
                if _INTERNAL.match(p):
                    self.fail(f"{key}.{p}", "is not a usable parameter name (q_<k>, qd_<k>, x1_<k>, x2_<k> are "
                                            "the generated code's)")
        clash = sorted(set(params) & set(model_params))
        if clash:
            self.fail(f"model.parameters.{clash[0]}", "has the name of a plant parameter: give the estimate its own "
                                                      "name (e.g. m_hat)")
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
        ranges = self.vector_ranges(n)
        limits = self.limits(n)
        units = self.vector_units(n)
        per = {key: self.per_coordinate(key, n) for key in PER_COORDINATE}
        gains = {k: np.array(v, float) for k, v in per["controller"].items() if not isinstance(v, str)}
        # the scalar attributes are the n = 1 spec's; for n > 1 None (a scalar check fails loudly)
        scalar = _scalars(forms) | dict(
            q_range=tuple(ranges["q"][0]), qd_range=tuple(ranges["qd"][0]), actuator=tuple(limits[0]),
            u_range=None if ranges["u"] is None else tuple(ranges["u"][0])) if n == 1 else \
            dict.fromkeys(("f", "b", "d", "f_hat", "b_hat", "q_range", "qd_range", "u_range", "actuator"))
        spec = PlantSpec(
            name=name, description=str(self.data.get("description", "")), path=self.path, parameters=params,
            model_parameters=model_params, **scalar,
            texts=texts, outputs=self.outputs(plant, psym),
            units={k: v[0] for k, v in units.items() if v[0] is not None},
            reference=_first(per["reference"], n), initial=_first(per["initial"], n),
            controller=_first(per["controller"], n), n=n, coordinates=tuple(self.coords), forms=forms,
            coordinate_units=units, ranges=ranges, actuator_limits=limits, gains=gains)
        if n == 1:
            self.check_on_range(spec)
        else:
            from ..verdicts.well_posed import check_on_range

            check_on_range(self, spec)
        return spec

    def coordinates(self, parameters):
        names = self.data.get("q")
        if not isinstance(names, list) or not names:
            self.fail("q", f"must be a list of coordinate names such as [\"shoulder\", \"elbow\"], got {names!r}")
        if len(names) > MAX_COORDINATES:
            self.fail("q", f"{len(names)} coordinates: at most {MAX_COORDINATES} are supported")
        for i, c in enumerate(names):
            where = f"q[{i + 1}]"
            if not isinstance(c, str) or not re.match(r"^[A-Za-z][A-Za-z0-9_]{0,31}$", c):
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
    def form(self, table, key, symbols, texts, extra):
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

    def entry(self, key, text, symbols, texts, hint=""):
        if isinstance(text, (int, float)) and not isinstance(text, bool):
            text = repr(text)
        return self.parsed(key, text, symbols, texts, hint)

    def _hint(self, key):
        c = self.coords[0]
        return (f"coordinates are named {', '.join(self.coords)}, velocities qd_{c}, ...; "
                + ("the model depends on the state and its own parameters only" if key.startswith("model")
                   else "t is time"))

    def exprs(self, table, key, name, symbols, texts, n, default=None):
        where = f"{key}.{name}"
        value = table.get(name, [default] * n if default is not None else None)
        if value is None:
            self.fail(where, f"missing (a list of {n} expressions is required)")
        if not isinstance(value, list) or len(value) != n:
            self.fail(where, f"must be a list of {n} expressions (one per coordinate), got "
                             f"{len(value) if isinstance(value, list) else repr(value)}")
        return sympy.Matrix([self.entry(f"{where}[{i + 1}]", v, symbols, texts, self._hint(key))
                             for i, v in enumerate(value)])

    def matrix(self, table, key, name, symbols, texts, n):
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
    def intervals(self, key, value, n):
        """[low, high] for every coordinate, or a list of n of them: (n, 2)."""
        if isinstance(value, list) and value and all(isinstance(v, list) for v in value):
            if len(value) != n:
                self.fail(key, f"must be [low, high] or a list of {n} of them (one per coordinate), got {len(value)}")
            return np.array([self.interval(f"{key}[{i + 1}]", v) for i, v in enumerate(value)], float)
        return np.array([self.interval(key, value)] * n, float)

    def vector_ranges(self, n):
        table = self.table("operating_range", required=True)
        self.only_keys(table, "operating_range", {"q", "qd", "u"})
        out = {k: self.intervals(f"operating_range.{k}", table.get(k), n) for k in ("q", "qd")}
        out["u"] = None if table.get("u") is None else self.intervals("operating_range.u", table["u"], n)
        return out

    def limits(self, n):
        table = self.table("actuator")
        self.only_keys(table, "actuator", {"u_min", "u_max"})
        lo = self.per("actuator.u_min", table["u_min"], n) if "u_min" in table else [-math.inf] * n
        hi = self.per("actuator.u_max", table["u_max"], n) if "u_max" in table else [math.inf] * n
        for i, (a, b) in enumerate(zip(lo, hi)):
            if not a < b:
                self.fail("actuator.u_min" + (f"[{i + 1}]" if n > 1 else ""),
                          f"{a:g} must be < actuator.u_max{f'[{i + 1}]' if n > 1 else ''} {b:g}")
        return np.array([lo, hi], float).T

    def vector_units(self, n):
        table = self.table("units")
        self.only_keys(table, "units", {"q", "qd", "u"})
        return {k: self.per(f"units.{k}", table[k], n, self.string) if k in table else [None] * n
                for k in ("q", "qd", "u")}

    def per_coordinate(self, key, n):
        table = self.table(key)
        if key == "initial":
            self.only_keys(table, key, {"q0", "qd0"})

        def value(where, v):
            return v if isinstance(v, str) else self.number(where, v)
        # a controller's named choice (surface = "literal") is one for all joints, not per coordinate
        return {k: v if key == "controller" and isinstance(v, str) else self.per(f"{key}.{k}", v, n, value)
                for k, v in table.items()}


def _first(table, n):
    """n = 1: {key: the one value} (the scalar spec's tables); n > 1: {key: [n values]} (a
    controller's named choice stays one string)."""
    if n == 1:
        return {k: v[0] if isinstance(v, list) else v for k, v in table.items()}
    return {k: list(v) if isinstance(v, list) else v for k, v in table.items()}


def _scalars(forms):
    """n = 1: the scalar spec's f, b, d, f̂, b̂ of the uniform forms (A solved out: f/A, b/A)."""
    plant, model = forms["plant"], forms["model"]
    a = plant.A[0, 0] if plant.A is not None else 1
    a_hat = model.A[0, 0] if model.A is not None else 1
    return {"f": plant.f[0] / a, "b": plant.B[0, 0] / a, "d": plant.d[0] / a,
            "f_hat": model.f[0] / a_hat, "b_hat": model.B[0, 0] / a_hat}

