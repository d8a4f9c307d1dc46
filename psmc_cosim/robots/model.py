r"""A serial chain of rigid bodies: the constants of a robot's dynamics (the `Model`) and the
recursions over it (`algorithms`) and their numbers (`dynamics`), in the style of pinocchio.

Frames and spatial algebra (Featherstone's convention, angular part first):

- Joint $i$ (0-based) connects body $i-1$ (body $-1$ is the fixed base) to body $i$. Its fixed
  placement ``origin`` is the pose of the joint frame in the parent body's frame (URDF
  ``<origin xyz rpy>``, $R = R_z(\text{yaw})\, R_y(\text{pitch})\, R_x(\text{roll})$); body $i$'s frame is the
  joint frame moved by the joint: a rotation by $q_i$ about the unit ``axis`` (revolute, continuous)
  or a translation $q_i\, \text{axis}$ (prismatic).
- A motion vector is $m = [\omega; v]$ ($v$ of the frame's origin), a force vector $f = [n; f]$ (moment
  about the frame's origin). The motion transform from frame $a$ to frame $b$, whose origin sits at
  $p$ (in $a$) and whose axes are $R$ (columns: $b$'s axes in $a$), is
  $X = \begin{bmatrix} E & 0 \\ -E [p]_\times & E \end{bmatrix}$ with $E = R^T$; forces transform from
  $b$ to $a$ with $X^T$.
- A body's spatial inertia about its frame's origin, with mass $m$, centre of mass $c$ and
  rotational inertia $I_c$ about $c$ (body axes):
  $\begin{bmatrix} I_c + m [c]_\times [c]_\times^T & m [c]_\times \\ m [c]_\times^T & m \mathbf{1} \end{bmatrix}$.

Gravity is a vector in the base frame (default $(0, 0, -9.81)\ \mathrm{m/s^2}$); joint damping and friction
of the URDF are not part of the dynamics (as in pinocchio's rnea and aba).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import PsmcError

MAX_JOINTS = 7
"""The most moving joints a chain may have."""
JOINT_TYPES = ("revolute", "continuous", "prismatic")
GRAVITY = (0.0, 0.0, -9.81)
r"""The default gravity, a vector in the base frame [$\mathrm{m/s^2}$]."""
# the relative tolerance of the triangle inequality of principal moments (`inertia_problem`)
TRIANGLE_TOLERANCE = 1e-9


class ModelError(PsmcError):
    """A robot model that cannot be built: names the element and the problem."""


def skew(p):
    """[p]×, the matrix of the cross product p × ·."""
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])


@dataclass(frozen=True)
class Body:
    """A rigid body: mass (kg), centre of mass ``com`` and rotational inertia ``inertia`` about
    the centre of mass, both in the body's frame."""
    mass: float
    """The mass (kg)."""
    com: np.ndarray
    """The centre of mass (m), shape (3,), in the body's frame."""
    inertia: np.ndarray
    r"""The rotational inertia about the centre of mass ($\mathrm{kg\, m^2}$), $3 \times 3$, body axes."""

    @staticmethod
    def empty() -> Body:
        """A body of no mass: zero centre of mass and zero inertia.

        Returns:
            The massless body.
        """
        return Body(0.0, np.zeros(3), np.zeros((3, 3)))

    def moved(self, rotation: np.ndarray, translation: np.ndarray) -> Body:
        r"""The same body expressed in a frame where its frame has axes ``rotation`` and origin
        ``translation``: $c' = R c + p$, $I' = R I R^T$.

        Args:
            rotation: R, 3x3: the body frame's axes in the new frame.
            translation: p, (3,): the body frame's origin in the new frame.

        Returns:
            The body in the new frame.
        """
        return Body(self.mass, rotation @ self.com + translation, rotation @ self.inertia @ rotation.T)

    def merged(self, other: Body) -> Body:
        r"""Two bodies rigidly joined (both in the same frame): $m = m_1 + m_2$,
        $c = (m_1 c_1 + m_2 c_2)/m$, $I = \sum_i I_i + m_i (\lVert d_i \rVert^2 \mathbf{1} - d_i d_i^T)$
        with $d_i = c_i - c$.

        Args:
            other: The other body, in this body's frame.

        Returns:
            The joined body (the massless body when both have no mass).
        """
        mass = self.mass + other.mass
        if mass == 0.0:
            return Body.empty()
        com = (self.mass * self.com + other.mass * other.com) / mass
        inertia = np.zeros((3, 3))
        for body in (self, other):
            d = body.com - com
            inertia += body.inertia + body.mass * (d @ d * np.eye(3) - np.outer(d, d))
        return Body(mass, com, inertia)

    def spatial(self) -> np.ndarray:
        """The 6x6 spatial inertia about the body frame's origin (see the module docstring).

        Returns:
            The 6x6 matrix, angular part first.
        """
        c = skew(self.com)
        out = np.empty((6, 6))
        out[:3, :3] = self.inertia + self.mass * c @ c.T
        out[:3, 3:] = self.mass * c
        out[3:, :3] = self.mass * c.T
        out[3:, 3:] = self.mass * np.eye(3)
        return out


@dataclass(frozen=True)
class Joint:
    """One moving joint and the body it carries (its child link with every link fixed to it)."""
    name: str
    """The joint's URDF name."""
    type: str
    """revolute, continuous or prismatic (JOINT_TYPES)."""
    rotation: np.ndarray
    """Its origin: the joint frame's axes in the parent body's frame (3x3)."""
    translation: np.ndarray
    """Its origin: the joint frame's origin in the parent body's frame (m)."""
    axis: np.ndarray
    """The unit axis, in the joint frame."""
    body: Body
    """The body it carries, in the joint's (child) frame."""
    link: str
    """The child link's name."""
    lower: float | None = None
    """The lower position limit (rad or m; None: not given)."""
    upper: float | None = None
    """The upper position limit (None: not given)."""
    velocity: float | None = None
    r"""The $\lvert \dot{q} \rvert$ limit (None: not given)."""
    effort: float | None = None
    r"""The $\lvert \tau \rvert$ limit (None: not given)."""

    @property
    def prismatic(self) -> bool:
        """The joint translates (rather than rotates)."""
        return self.type == "prismatic"

    def subspace(self) -> np.ndarray:
        """S, the joint's motion subspace (6,): [axis; 0] (rotation) or [0; axis] (prismatic).

        Returns:
            The (6,) vector, angular part first.
        """
        return np.concatenate([np.zeros(3), self.axis] if self.prismatic else [self.axis, np.zeros(3)])


def inertia_problem(mass, inertia, tolerance=TRIANGLE_TOLERANCE):
    """What makes (``mass``, 3x3 ``inertia`` about the centre of mass) no rigid body, or None.

    Refused: a mass or moment that is not finite; mass < 0; mass 0 with a non-zero inertia (mass
    0 and inertia 0 is a massless frame); mass > 0 with principal moments λ1 <= λ2 <= λ3
    (numpy's eigvalsh) not all > 0 (not positive definite), or breaking the triangle inequality
    λ3 <= λ1 + λ2 (each moment at most the sum of the other two: true of every real mass
    distribution) by more than ``tolerance`` · (λ1 + λ2 + λ3). Thin rods and flat plates sit on
    the equality; the tolerance absorbs the rounding of eigvalsh, not of printed values.
    """
    inertia = np.asarray(inertia, dtype=float)
    if not (np.isfinite(mass) and np.all(np.isfinite(inertia))):
        return f"mass and inertia must be finite, got mass {mass!r}, inertia {inertia.tolist()}"
    if mass < 0:
        return f"mass must be >= 0, got {mass:g}"
    if mass == 0:
        return "zero mass with a non-zero inertia" if np.any(inertia != 0) else None
    moments = np.linalg.eigvalsh(inertia)
    shown = ", ".join(f"{m:.6g}" for m in moments)
    if moments[0] <= 0:
        return f"inertia is not positive definite (principal moments {shown})"
    excess = moments[2] - moments[0] - moments[1]
    if excess > tolerance * moments.sum():
        return (f"inertia breaks the triangle inequality: principal moments {shown}, the largest exceeds the sum "
                f"of the other two by {excess:.6g} (relative tolerance {tolerance:g}): no rigid body has them")
    return None


def read_limits(joint_type, lower, upper, velocity, effort):
    """(problem or None, (lower, upper, velocity, effort), notes) of a joint's URDF ``<limit>``:
    None where a limit is not given; lower > upper or a negative velocity or effort is a problem;
    lower == upper and a velocity or effort of 0 (or absent on a revolute or prismatic joint,
    where the URDF spec requires it) are read as no limit, each with a note saying so."""
    notes = []
    if lower is not None and upper is not None:
        if lower > upper:
            return f"lower ({lower:g}) > upper ({upper:g})", (None,) * 4, notes
        if lower == upper and joint_type != "continuous":
            notes.append(f"lower = upper = {lower:g}: no position limit")
    bounds = []
    for name, value in (("velocity", velocity), ("effort", effort)):
        if value is not None and value < 0:
            return f"{name} must be >= 0 (a bound on |{'qdot' if name == 'velocity' else 'u'}|), got {value:g}", (None,) * 4, notes
        if value == 0 or (value is None and joint_type != "continuous"):
            notes.append(f"{name} absent: no {name} limit" if value is None else f'{name}="0": no {name} limit')
        bounds.append(value if value else None)
    if joint_type == "continuous" or lower == upper:
        lower = upper = None
    return None, (lower, upper, *bounds), notes


def rpy_matrix(rpy):
    """URDF's fixed-axis roll, pitch, yaw: R = Rz(yaw)·Ry(pitch)·Rx(roll)."""
    (cr, cp, cy), (sr, sp, sy) = np.cos(rpy), np.sin(rpy)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


@dataclass(frozen=True, eq=False)
class Model:
    """The constants of a serial chain: its moving joints from the base to the tip, gravity.
    Immutable, and equal only to itself (hashable: `recordings` keeps its recordings per Model)."""
    name: str
    """The robot's name (the URDF's)."""
    joints: tuple
    """The moving joints (`Joint`), base to tip."""
    gravity: np.ndarray = field(default_factory=lambda: np.array(GRAVITY))
    r"""Gravity in the base frame ($\mathrm{m/s^2}$)."""
    base: str = ""
    """The base link's name."""
    tip: str = ""
    """The tip link's name."""
    source: str = ""
    """The URDF file it was read from (for messages)."""

    def __post_init__(self):
        if not 1 <= len(self.joints) <= MAX_JOINTS:
            raise ModelError(f"{self.name}: a chain of 1 to {MAX_JOINTS} moving joints is supported, got {len(self.joints)}")

    @property
    def n(self) -> int:
        """The number of moving joints."""
        return len(self.joints)

    @property
    def names(self) -> tuple[str, ...]:
        """The moving joints' names, base to tip."""
        return tuple(j.name for j in self.joints)

    def joint(self, name: str) -> Joint:
        """The moving joint called ``name``.

        Args:
            name: A moving joint's name.

        Returns:
            The joint.

        Raises:
            ModelError: no moving joint has that name (the message names them).
        """
        for j in self.joints:
            if j.name == name:
                return j
        raise ModelError(f"{self.name}: no moving joint {name!r} (joints: {', '.join(self.names)})")

    def with_gravity(self, gravity: Sequence[float]) -> Model:
        r"""A copy of the model with another gravity.

        Args:
            gravity: 3 finite numbers, $\mathrm{m/s^2}$ in the base frame.

        Returns:
            The copy.

        Raises:
            ModelError: not 3 finite numbers.
        """
        g = np.asarray(gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ModelError(f"gravity must be 3 finite numbers, got {gravity!r}")
        return replace(self, gravity=g)
