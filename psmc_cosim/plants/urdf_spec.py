"""A plant spec whose plant and controller's model are a robot's URDF (what ``psmc plant import``
writes, `design.spec_writer` and `design.gain_rule`). It reads as a vector spec (`vector`) with the expressions replaced
by the URDF:

```toml
name = "Ur5"
q = ["shoulder_pan_joint", ...]            # the chain's moving joints, in order (checked)
units = { q = ["rad", ...], qd = [...], u = ["N.m", ...] }

[plant]
urdf = "ur5_robot.urdf"     # relative to the spec's folder, and inside it
base = "base_link"          # optional: the root link
tip = "tool0"               # optional: the only massive moving chain's end
gravity = [0, 0, -9.81]     # optional, m/s² in the base frame
lock_branches = false       # optional: hold moving branches off the chain at q = 0

[model]                     # the controller's model: the same chain ...
urdf = "ur5_robot.urdf"     # optional: default plant.urdf (another file of the same joints)
set = { "wrist_3_link.mass" = 0.225 }   # optional: link masses (kg) of the estimate
```

``[operating_range]``, ``[actuator]``, ``[reference]``, ``[initial]`` and ``[controller]`` are
a vector spec's (one value for every joint or a list of n); ``[actuator]`` limits may be ±inf (no
limit on that side of that joint); ``[controller] sample_time`` is the step h the gains were
chosen for (``spec.sample_time``), not a controller parameter. The spec's dynamics is a
`robot_dynamics.Robot` (``spec.dynamics.robot``, ``spec.dynamics.robot_model``). The plant's ``base``, ``tip``,
``gravity`` and ``lock_branches`` hold for the model as well.

Nothing but the two URDF files is read (`robots.urdf`: meshes never). On the operating range the
reader checks what the law needs, as for a vector spec: M(q) and M̂(q) positive definite (a
Cholesky factor exists) and h, ĥ finite, at the box's centre and 64 uniform points (seed 0,
q̇ at the corners of its box in turn): a sample, not a proof.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import PsmcError
from .reader import SpecReader, as_written, numeric_gains
from .robot_dynamics import Robot
from .spec import PlantSpec

SAMPLES = 64
TOP = {"name", "description", "q", "units", "plant", "model", "operating_range", "reference", "initial",
       "controller", "actuator"}


class UrdfReader(SpecReader):
    """Reads a spec in the URDF form; see the module docstring."""
    SWITCHING = True

    def spec(self):
        self.only_keys(self.data, "", TOP)
        name = self.spec_name("Ur5")
        plant = self.table("plant", required=True)
        model = self.table("model")
        self.only_keys(plant, "plant", {"urdf", "base", "tip", "gravity", "lock_branches"})
        self.only_keys(model, "model", {"urdf", "set"})
        chain = self.chain_options(plant)
        urdf_path = self.urdf_path("plant.urdf", plant["urdf"])
        model_path = self.urdf_path("model.urdf", model["urdf"]) if "urdf" in model else urdf_path
        robot = self.robot("plant.urdf", urdf_path, chain)
        changes = self.model_set(model.get("set", {}))
        estimate = self.robot("model.urdf" if "urdf" in model else "plant.urdf", model_path, chain, changes)
        if estimate.names != robot.names:
            self.fail("model.urdf", f"the model's chain has the joints {', '.join(estimate.names)}; the plant's "
                                    f"{', '.join(robot.names)}")
        coords = self.joint_names(robot)
        n = robot.n
        ranges, limits, units = self.vector_ranges(n), self.limits(n), self.vector_units(n)
        per = self.tables(n)
        step = per["controller"].pop("sample_time", None)
        sample_time = None if step is None else self.number("controller.sample_time", step[0], 0.0)
        dynamics = Robot(robot, estimate, urdf_path, model_path, {f"{link}.mass": c["mass"] for link, c in changes.items()})
        spec = PlantSpec(
            name=name, description=str(self.data.get("description", "")), path=self.path, coordinates=tuple(coords),
            dynamics=dynamics, ranges=ranges, actuator_limits=limits, units=units,
            gains=numeric_gains(per["controller"]), sample_time=sample_time,
            reference=as_written(per["reference"], n), initial=as_written(per["initial"], n),
            controller=as_written(per["controller"], n), slices=self.slice_count(), switching=self.switching_entry())
        self.check_robot_on_range(spec)
        self.check_slices(spec)
        return spec

    # ------------------------------------------------------------ the URDF and the chain
    def urdf_path(self, key, text):
        """``text`` relative to the spec's folder; refused when absolute or outside the folder."""
        from ..robots.urdf import UrdfPathError, resolve_urdf

        self.string(key, text)
        try:
            return resolve_urdf(self.path, text)
        except UrdfPathError:
            self.fail(key, f"{text!r}: the path must be relative and stay inside the spec's folder")

    def chain_options(self, plant):
        out = {}
        for key in ("base", "tip"):
            if key in plant:
                out[key] = self.string(f"plant.{key}", plant[key])
        if "gravity" in plant:
            g = plant["gravity"]
            if not isinstance(g, list) or len(g) != 3:
                self.fail("plant.gravity", f"must be 3 numbers [gx, gy, gz] (m/s², base frame), got {g!r}")
            out["gravity"] = [self.number(f"plant.gravity[{i + 1}]", v) for i, v in enumerate(g)]
        lock = plant.get("lock_branches", False)
        if not isinstance(lock, bool):
            self.fail("plant.lock_branches", f"must be true or false, got {lock!r}")
        out["lock_branches"] = lock
        return out

    def model_set(self, table):
        """``{"LINK.mass" = kg}`` -> {link: {"mass": kg}}."""
        if not isinstance(table, dict):
            self.fail("model.set", f"must be a table such as {{\"link3.mass\" = 1.2}}, got {table!r}")
        out = {}
        for key, value in table.items():
            link, dot, what = key.rpartition(".")
            if not dot or not link or what != "mass":
                self.fail(f"model.set.{key!r}", "expected \"LINK.mass\" = kg (only a link's mass can be set)")
            out.setdefault(link, {})["mass"] = self.number(f"model.set.{key!r}", value, 0.0)
        return out

    def robot(self, key, path, chain, overrides=None):
        from ..robots import urdf

        try:
            return urdf.load(path, overrides=overrides, **chain)
        except PsmcError as exc:
            self.fail("model.set" if "model override" in str(exc) else key, str(exc))

    def joint_names(self, robot):
        names = self.data.get("q")
        if names != list(robot.names):
            self.fail("q", f"must list the chain's moving joints in order: {list(robot.names)!r}, got {names!r}")
        return list(names)

    def limits(self, n):
        """[actuator] u_min, u_max per joint; ±inf allowed (no limit on that side)."""
        table = self.table("actuator")
        self.only_keys(table, "actuator", {"u_min", "u_max"})
        lo = self.per("actuator.u_min", table["u_min"], n, self.bound) if "u_min" in table else [-math.inf] * n
        hi = self.per("actuator.u_max", table["u_max"], n, self.bound) if "u_max" in table else [math.inf] * n
        for i, (a, b) in enumerate(zip(lo, hi)):
            if not (a < b and a < math.inf and b > -math.inf):
                self.fail(f"actuator.u_min[{i + 1}]", f"{a:g} must be < actuator.u_max[{i + 1}] {b:g}")
        return np.array([lo, hi], float).T

    # ------------------------------------------------------------ checks on the range
    def check_robot_on_range(self, spec):
        from ..robots.dynamics import Data, crba, nonlinear_effects

        lo, hi = spec.ranges["q"].T
        vlo, vhi = spec.ranges["qd"].T
        rng = np.random.default_rng(0)
        points = [0.5 * (lo + hi)] + list(rng.uniform(lo, hi, (SAMPLES, spec.n)))
        for key, model in (("plant.urdf", spec.dynamics.robot), ("model", spec.dynamics.robot_model)):
            data = Data(model)
            for k, q in enumerate(points):
                corner = np.where((np.arange(spec.n) + k) % 2 == 0, vlo, vhi)
                h = nonlinear_effects(model, data, q, corner)
                M = crba(model, data, q).copy()
                try:
                    np.linalg.cholesky(M)
                    ok = np.isfinite(h).all()
                except np.linalg.LinAlgError:
                    ok = False
                if not ok:
                    self.fail(key, f"M(q) is not positive definite or h(q, q̇) not finite at q = {np.round(q, 6).tolist()} "
                                   "inside the operating range")
