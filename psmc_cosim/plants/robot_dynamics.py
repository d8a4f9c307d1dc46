"""A spec's dynamics as a robot's chains: the strategy of the URDF form (`urdf_spec`).

The plant is the chain ``robot`` and the controller's model the chain ``robot_model``
(`robots.model.Model`s read from ``urdf`` and ``model_urdf``, the model's link masses changed
by ``model_set``). The same questions as `dynamics.Expressions` answers, answered by the
robot's algorithms: the numeric API by `robots.numeric_api.RobotNumeric`, the C by
`robots.codegen_c` (recursive Newton-Euler and composite rigid body algorithms as
straight-line C). There are no sympy forms (kind "urdf") and no scalar expressions.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..robots import codegen_c
from ..robots.numeric_api import RobotNumeric
from .spec import Form

URDF_FORMS = {"plant": Form("urdf", None, None, None), "model": Form("urdf", None, None, None)}


@dataclass(frozen=True)
class Robot:
    """The chains of the plant and of the controller's estimate, and the files they come from."""
    robot: object                   # robots.model.Model: the plant
    robot_model: object             # robots.model.Model: the controller's estimate
    urdf: Path
    model_urdf: Path
    model_set: dict                 # {"LINK.mass": kg} of [model] set

    @property
    def forms(self):
        return URDF_FORMS

    def scalars(self):
        """No scalar expressions: the chain is not written as sympy."""
        return {}

    def numeric(self, spec):
        return RobotNumeric(self.robot, self.robot_model)

    @staticmethod
    def _limits(spec):
        return [tuple(map(float, row)) for row in spec.actuator_limits]

    def plant_c(self, spec):
        return codegen_c.plant_dynamics_c(self.robot, self._limits(spec))

    def model_c(self, spec):
        return codegen_c.plant_model_c(self.robot_model, self._limits(spec))

    def files(self):
        """The URDF files read besides the spec (the model's, when another, after the plant's)."""
        return tuple(dict.fromkeys((self.urdf, self.model_urdf)))

    def equations(self, spec, side):
        """The chain's equation as the component documents it."""
        source = f"{spec.name} (generated from {spec.path.name})"
        robot = self.robot if side == "plant" else self.robot_model
        chain = f"the chain {robot.base} -> {robot.tip} of {Path(robot.source).name}: joints {', '.join(robot.names)}"
        return ((f"{source}: M(q)·q̈ + C(q, q̇)·q̇ + g(q) = u_applied + f_contact, {chain}" if side == "plant" else
                 f"The controller's model of {source}: M̂·q̈ + Ĉ·q̇ + ĝ = u, {chain}"
                 + (f" with the link masses (kg) {self.model_set}" if self.model_set else "")),
                "dynamics: recursive Newton-Euler and composite rigid body algorithms as straight-line C (robots/codegen_c.py)")
