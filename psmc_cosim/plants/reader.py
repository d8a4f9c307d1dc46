r"""The public base of the plant spec readers: one reader per form, each a `SpecReader`.

`scalar.ScalarReader` reads the scalar form ($\ddot q = f + b u + d$), `vector.VectorReader` the
vector form (``q = [...]``), `urdf_spec.UrdfReader` a robot's URDF; `load.load` picks one.
The base reads what the forms share (the operating range's entries in `range_entries`): the name, the parameters and outputs, an expression
(parsed by `expressions.parse`, which never executes anything), and the tables given per
coordinate (one value for every coordinate or a list of n). A problem raises the spec's
error ``file: key: problem`` (`SpecFile.fail`) at the first one.

A ``[controller]`` entry that sets a PSMC parameter is held to the range the PSMC declares
(``fmus/PSMC/component.toml``: k, lambda, u_max $\ge 0$; P, D, m_p $> 0$; surface 0 or 1; c1, c2
any finite number), as ``psmc check --k`` holds its flag: ``controller.k[2]: must be a finite
number >= 0, got -5``. Other entries (sample_time, ...) are left to their readers.
"""
from __future__ import annotations

import math
from functools import cache
from typing import TYPE_CHECKING

import numpy as np

from ..building import components
from .expressions import ExpressionError, parse
from .range_entries import RangeEntries
from .spec import IDENTIFIER, NAME, RESERVED, Output, Parameter
from .symbols import wording

if TYPE_CHECKING:
    import sympy


PER_COORDINATE = ("reference", "initial", "controller")


class SpecReader(RangeEntries):
    """Reads one spec's tables, raising SpecError(file: key: problem) at the first problem."""

    def spec_name(self, example: str) -> str:
        """The spec's ``name``: a capitalised identifier.

        Args:
            example: A name the error shows as an example.

        Returns:
            The name.

        Raises:
            SpecError: The name is missing or not a capitalised identifier.
        """
        name = self.data.get("name")
        if not isinstance(name, str) or not NAME.match(name):
            self.fail("name", f"must be a capitalised identifier such as {example!r} (letters, digits), got {name!r}")
        return name

    def sub(self, table: dict, key: str, name: str) -> dict:
        """The sub-table ``name`` of ``table``, empty when absent.

        Args:
            table: The enclosing table.
            key: Where ``table`` is in the spec (errors name ``key.name``).
            name: The sub-table's name.

        Returns:
            The sub-table, or {}.

        Raises:
            SpecError: The entry is not a table.
        """
        return self.table(name, table, f"{key}.{name}")

    def parameters(self, key: str, table: dict, reserved: frozenset[str] | set[str]) -> dict[str, Parameter]:
        """The parameters of a table: each a number or a table with value, unit, min, max,
        min_exclusive, max_exclusive, description.

        Args:
            key: Where ``table`` is in the spec.
            table: The parameters' table.
            reserved: Names a parameter may not take (`spec.RESERVED`).

        Returns:
            ``{name: Parameter}``.

        Raises:
            SpecError: A name is unusable, a key unknown, a value missing or outside its range.
        """
        out = {}
        for name, entry in table.items():
            where = f"{key}.{name}"
            if not IDENTIFIER.match(name) or name in reserved:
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

    def distinct(self, params: dict, model_params: dict) -> None:
        """Check that the model's parameters are named apart from the plant's.

        Args:
            params: The plant's parameters, by name.
            model_params: The model's parameters, by name.

        Raises:
            SpecError: A model parameter has a plant parameter's name.
        """
        clash = sorted(set(params) & set(model_params))
        if clash:
            self.fail(f"model.parameters.{clash[0]}", "has the name of a plant parameter: give the estimate its own "
                                                      "name (e.g. m_hat)")

    def expression(self, table: dict, key: str, name: str, symbols: dict, texts: dict,
                   default: str | None = None, hint: str = "") -> sympy.Expr:
        """The expression at ``key.name`` of ``table``, parsed over ``symbols`` as `parsed` does.

        Args:
            table: The table holding the entry.
            key: Where ``table`` is in the spec.
            name: The entry's name.
            symbols: ``{name: sympy.Symbol}`` the expression may use.
            texts: Where the source text is kept (``{where: text}``, updated).
            default: The text when the entry is absent (None: required).
            hint: Added to the error when a symbol is unknown.

        Returns:
            The sympy expression.

        Raises:
            SpecError: The entry is missing (and no default) or does not parse.
        """
        where = f"{key}.{name}"
        text = table.get(name, default)
        if text is None:
            self.fail(where, "missing (an expression is required)")
        return self.parsed(where, text, symbols, texts, hint)

    def parsed(self, where: str, text: str, symbols: dict, texts: dict, hint: str = "") -> sympy.Expr:
        """The expression ``text`` of entry ``where`` parsed by `expressions.parse`.

        Args:
            where: The entry's key (errors name it).
            text: The expression's source.
            symbols: ``{name: sympy.Symbol}`` it may use.
            texts: Where the source is kept (``texts[where] = text``).
            hint: Added to the error when a symbol is unknown.

        Returns:
            The sympy expression.

        Raises:
            SpecError: The text does not parse.
        """
        try:
            expr = parse(text, symbols)
        except ExpressionError as exc:
            self.fail(where, f"{exc}{f' ({hint})' if hint and 'unknown symbol' in str(exc) else ''}")
        texts[where] = text
        return expr

    def outputs(self, plant: dict, symbols: dict) -> tuple[Output, ...]:
        """The [plant.outputs] table: each an expression (or a table with expr, unit, description),
        named apart from the plant's variables and the symbols.

        Args:
            plant: The [plant] table.
            symbols: ``{name: sympy.Symbol}`` the expressions may use.

        Returns:
            The outputs, in the table's order.

        Raises:
            SpecError: A name is unusable or an expression refused.
        """
        table = self.sub(plant, "plant", "outputs")
        out = []
        for name, entry in table.items():
            where = f"plant.outputs.{name}"
            if not IDENTIFIER.match(name) or name in RESERVED["plant"] or name in symbols:
                self.fail(where, "is not a usable output name")
            entry = entry if isinstance(entry, dict) else {"expr": entry}
            self.only_keys(entry, where, {"expr", "unit", "description"})
            texts = {}
            expr = self.expression(entry, where.rpartition(".")[0] + f".{name}", "expr", symbols, texts)
            out.append(Output(name=name, expr=expr, text=entry["expr"], unit=entry.get("unit"),
                              description=str(entry.get("description", ""))))
        return tuple(out)

    # ------------------------------------------------------------ per-coordinate tables
    def vector_units(self, n: int) -> dict[str, list]:
        """The [units] table.

        Args:
            n: The number of coordinates.

        Returns:
            ``{"q", "qd", "u": n unit strings (None where not given)}``.

        Raises:
            SpecError: An unknown key or an entry not a string.
        """
        table = self.table("units")
        self.only_keys(table, "units", {"q", "qd", "u"})
        return {k: self.per(f"units.{k}", table[k], n, self.string) if k in table else [None] * n
                for k in ("q", "qd", "u")}

    def per_coordinate(self, key: str, n: int) -> dict:
        """The table ``key`` read per coordinate, one value meaning every coordinate; a [controller]
        number is held to the PSMC's range, a named choice stays one string.

        Args:
            key: ``"reference"``, ``"initial"`` or ``"controller"``.
            n: The number of coordinates.

        Returns:
            ``{entry: [n values] or a string}``.

        Raises:
            SpecError: An entry is refused.
        """
        table = self.table(key)
        if key == "initial":
            self.only_keys(table, key, {"q0", "qd0"})

        def reader(name):
            def value(where, v):
                if isinstance(v, str):
                    return v
                return self.gain(where, name, v) if key == "controller" else self.number(where, v)
            return value
        # a controller's named choice (surface = "literal") is one for all joints, not per coordinate
        return {k: v if key == "controller" and isinstance(v, str) else self.per(f"{key}.{k}", v, n, reader(k))
                for k, v in table.items()}

    def gain(self, where: str, name: str, value: float) -> float:
        """A [controller] number: finite, and within the PSMC's declared range when ``name`` is
        one of its parameters (`psmc_parameters`).

        Args:
            where: The entry's key.
            name: The PSMC parameter it sets.
            value: The number as written.

        Returns:
            The number.

        Raises:
            SpecError: Not finite, or outside the PSMC's range.
        """
        x = self.number(where, value)
        v = psmc_parameters().get(name)
        if v is None:
            return x
        below = x <= v.min if v.min_exclusive else x < v.min
        above = x >= v.max if v.max_exclusive else x > v.max
        if below or above or (v.type == "Integer" and x != int(x)):
            self.fail(where, f"must be {allowed(v)}, got {x:g}")
        return x

    def tables(self, n: int) -> dict[str, dict]:
        """The per-coordinate tables ([reference], [initial], [controller]).

        Args:
            n: The number of coordinates.

        Returns:
            ``{key: {entry: [n values]}}``.

        Raises:
            SpecError: An entry is refused.
        """
        return {key: self.per_coordinate(key, n) for key in PER_COORDINATE}


@cache
def psmc_parameters():
    """{name: Variable} of the PSMC's parameters a spec's [controller] may set (the built-in
    declaration's, without the plant-specific ones a spec replaces by its model's)."""
    return {v.name: v for v in components.load("PSMC").of("parameter") if not v.plant_specific}


def allowed(variable):
    """A declared parameter's range as a rule: "a finite number >= 0", "a whole number in [0, 1]"."""
    kind = "a whole number" if variable.type == "Integer" else "a finite number"
    lo, hi = variable.min, variable.max
    if math.isfinite(lo) and math.isfinite(hi):
        return f"{kind} in {variable.range_text()}"
    if math.isfinite(lo):
        return f"{kind} {'>' if variable.min_exclusive else '>='} {lo:g}"
    if math.isfinite(hi):
        return f"{kind} {'<' if variable.max_exclusive else '<='} {hi:g}"
    return kind


def as_written(table, n):
    """A per-coordinate table as the FMUs' parameters take it: {key: [n values]}, or the one value
    for one coordinate (a scalar plant's parameters are scalars, `symbols.wording`); a controller's
    named choice stays one string."""
    return {k: wording(n, v[0], list(v)) if isinstance(v, list) else v for k, v in table.items()}


def numeric_gains(controller):
    """{gain: (n,) array} of a [controller] table read per coordinate (named choices left out)."""
    return {k: np.array(v, float) for k, v in controller.items() if not isinstance(v, str)}
