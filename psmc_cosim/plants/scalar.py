"""The reader of the scalar form (one coordinate q, the module docstring of `spec`).

``[plant]`` f, b, d and ``[model]`` f, b are expressions of q, qd (and t in the plant's);
``[operating_range]`` q, qd (and u) one [low, high] each, and ``slices`` (`plants.slices`); ``[actuator]`` u_min, u_max;
``[units]`` q, qd, u one string each; ``[reference]``, ``[initial]``, ``[controller]`` numbers
(or a controller's named choice; a PSMC parameter's within its declared range, `reader`).
The spec it returns is the n-coordinate `PlantSpec` with n = 1 (coordinate ``q``).
"""
from __future__ import annotations

import math

import numpy as np
import sympy

from . import range_checks
from .dynamics import Expressions
from .reader import SpecReader, numeric_gains
from .spec import RESERVED, STATE, PlantSpec, T

TOP = {"name", "description", "parameters", "plant", "model", "operating_range", "units", "reference",
       "initial", "controller", "actuator"}


class ScalarReader(SpecReader):
    """Reads a spec in the scalar form; see the module docstring."""

    def spec(self):
        self.only_keys(self.data, "", TOP)
        name = self.spec_name("Maglev")
        plant, model = self.table("plant", required=True), self.table("model", required=True)
        params = self.parameters("parameters", self.table("parameters", required=True), RESERVED["plant"])
        model_params = self.parameters("model.parameters", self.sub(model, "model", "parameters"), RESERVED["model"])
        self.distinct(params, model_params)
        plant_symbols = {**STATE, "t": T, **{n: sympy.Symbol(n, real=True) for n in params}}
        model_symbols = {**STATE, **{n: sympy.Symbol(n, real=True) for n in model_params}}
        texts = {}
        exprs = {k: self.expression(plant, "plant", k, plant_symbols, texts, default="0" if k == "d" else None)
                 for k in ("f", "b", "d")}
        self.only_keys(plant, "plant", {"f", "b", "d", "outputs"})
        self.only_keys(model, "model", {"f", "b", "parameters"})
        for k in ("f", "b"):
            exprs[f"{k}_hat"] = self.expression(model, "model", k, model_symbols, texts, hint=(
                "the controller's model depends on q, qd and its own parameters only (not on t or the plant's)"))
        ranges = self.ranges()
        actuator = self.actuator()
        outputs, units = self.outputs(plant, plant_symbols), self.units()
        reference, initial = self.numbers("reference"), self.numbers("initial", allowed={"q0", "qd0"})
        controller = {k: v if isinstance(v, str) else self.gain(f"controller.{k}", k, v)
                      for k, v in self.numbers("controller").items()}
        spec = PlantSpec(
            name=name, description=str(self.data.get("description", "")), path=self.path, coordinates=("q",),
            dynamics=Expressions.scalar(**exprs), ranges=ranges, actuator_limits=np.array([actuator], float),
            units={k: [units.get(k)] for k in ("q", "qd", "u")},
            gains=numeric_gains({k: [v] for k, v in controller.items()}),
            parameters=params, model_parameters=model_params, texts=texts, outputs=outputs,
            reference=reference, initial=initial, controller=controller, slices=self.slice_count())
        range_checks.check_on_range(self, spec)
        self.check_slices(spec)
        return spec

    def ranges(self):
        """[operating_range] q, qd (and u: optional, psmc check then skips the reaching condition), as (1, 2), and
        ``slices``: the vector form's reader (`range_entries.RangeEntries.vector_ranges`) with one coordinate."""
        return self.vector_ranges(1)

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
