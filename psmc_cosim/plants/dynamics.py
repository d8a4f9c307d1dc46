"""A spec's dynamics as sympy expressions: the strategy of the scalar and the vector forms.

A `PlantSpec` holds its dynamics as a strategy object, asked for what depends on how the
dynamics is written: its uniform forms (``forms``), a one-coordinate spec's scalars, the
numeric evaluators, the generated C, the files it reads and the equations the FMUs document.
`Expressions` is the strategy of the expressions a spec writes (`spec.Form` per side);
`robot_dynamics.Robot` is a URDF's. Calling code asks the strategy, never for its type.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy

from . import codegen
from .evaluators import Evaluators
from .spec import Form

_LAWS = {("plant", "general"): "q̈ = f + B·(u_applied + f_contact) + d",
         ("plant", "manipulator"): "M·q̈ + c + g = u_applied + f_contact + d  (c = C·q̇)",
         ("model", "general"): "q̈ = f̂ + B̂·u", ("model", "manipulator"): "M̂·q̈ + ĉ + ĝ = u  (ĉ = Ĉ·q̇)"}


@dataclass(frozen=True)
class Expressions:
    """The plant's and the model's uniform forms A·q̈ = f + B·u + d, as sympy matrices."""
    forms: dict     # {"plant": Form, "model": Form}

    @classmethod
    def scalar(cls, f, b, d, f_hat, b_hat):
        """A scalar spec's q̈ = f + b·u + d and q̈ = f̂ + b̂·u as the one-coordinate general form."""
        return cls({"plant": Form("general", None, sympy.Matrix([f]), sympy.Matrix([[b]]), sympy.Matrix([d])),
                    "model": Form("general", None, sympy.Matrix([f_hat]), sympy.Matrix([[b_hat]]))})

    def scalars(self):
        """One coordinate: f, b, d, f̂, b̂ of the forms (A solved out: f/A, b/A)."""
        plant, model = self.forms["plant"], self.forms["model"]
        a = plant.A[0, 0] if plant.A is not None else 1
        a_hat = model.A[0, 0] if model.A is not None else 1
        return {"f": plant.f[0] / a, "b": plant.B[0, 0] / a, "d": plant.d[0] / a,
                "f_hat": model.f[0] / a_hat, "b_hat": model.B[0, 0] / a_hat}

    def numeric(self, spec):
        """The lambdified plant, model and Jacobians (`evaluators.Evaluators`)."""
        return Evaluators(spec)

    def plant_c(self, spec):
        """plant_dynamics.c of the Plant FMU (`codegen`)."""
        return codegen.plant_dynamics_c(spec)

    def model_c(self, spec):
        """plant_model.c of the PSMC and SMC FMUs (`codegen`)."""
        return codegen.plant_model_c(spec)

    def files(self):
        """The files read besides the spec itself: none."""
        return ()

    def equations(self, spec, side):
        """The equations the component documents: a scalar spec's f, b, d (f̂, b̂) as written; a
        vector-form spec's form and each entry as written."""
        source = f"{spec.name} (generated from {spec.path.name})"
        texts = spec.texts
        if "plant.f" in texts:  # the scalar form's entries
            if side == "plant":
                return (f"{source}: q̈ = f + b·(u_applied + f_contact) + d", f"f = {texts['plant.f']}",
                        f"b = {texts['plant.b']}", f"d = {texts['plant.d']}")
            return (f"The controller's model of {source}: q̈ = f̂ + b̂·u", f"f̂ = {texts['model.f']}",
                    f"b̂ = {texts['model.b']}")
        law = _LAWS[side, self.forms[side].kind]
        coords = ", ".join(f"q[{i + 1}] = {c}" for i, c in enumerate(spec.coordinates))
        head = f"{source}: {law}" if side == "plant" else f"The controller's model of {source}: {law}"
        return (head, f"coordinates: {coords}; their velocities qd_<name>",
                *(f"{key.partition('.')[2]} = {text}" for key, text in texts.items() if key.startswith(f"{side}.")))
