"""`StabilityResult`: what `verdicts.surface.analyze` found, as plain numbers (JSON via `to_dict`)."""
from __future__ import annotations

import dataclasses
import math

from .conditions import ReachingCheck, SamplingCheck


@dataclasses.dataclass(frozen=True)
class StabilityResult:
    """Everything `verdicts.surface.analyze` found; plain floats, tuples and None (JSON via `to_dict`).

    Eigenvalues are ``(re, im)`` pairs.  Quantities that do not exist for a non-Hurwitz $M$
    (norms, bounds, step metrics) are None.  ``ok`` is the exit verdict of ``psmc check``:
    $M$ Hurwitz and every condition that was checked holds.
    """

    c1: float
    """The surface's $c_1$."""
    c2: float
    """The surface's $c_2$."""
    hurwitz: bool
    r"""$M = \begin{bmatrix} 0 & 1 \\ -c_1 & -c_2 \end{bmatrix}$ is Hurwitz ($c_1 > 0$ and $c_2 > 0$)."""
    ok: bool
    """The exit verdict of ``psmc check``: $M$ Hurwitz and every condition checked holds."""
    verdict: str
    """The one-line verdict."""
    eigenvalues: tuple
    """The eigenvalues of $M$ as ``(re, im)`` pairs."""
    unstable_eigenvalues: tuple
    r"""Those with $\operatorname{Re} \lambda \ge 0$."""
    omega_n: float | None
    r"""The natural frequency $\omega_n = \sqrt{c_1}$ (rad/s); None where undefined."""
    zeta: float | None
    r"""The damping ratio $\zeta = c_2 / (2 \sqrt{c_1})$; None where undefined."""
    damping: str
    """underdamped, critically damped, overdamped, undamped, negatively damped or unstable."""
    settling_time: float | None
    """The 2 % settling time of $G_1$'s step response (s)."""
    overshoot_percent: float | None
    """The overshoot of $G_1$'s step response (%)."""
    lyapunov_P: tuple | None
    r"""$P$ of $M^\top P + P M = -I$ as rows, or None."""
    lyapunov_eigenvalues: tuple | None
    """The eigenvalues of $P$."""
    lyapunov_residual: float | None
    r"""$\max \lvert M^\top P + P M + I \rvert$ of the computed $P$."""
    lyapunov_positive_definite: bool | None
    """$P$ is positive definite (Lyapunov: exactly when $M$ is Hurwitz)."""
    l1_norm_e1: float | None
    r"""$\lVert g \rVert_1$ of $G_1 = e_1/\gamma$."""
    l1_norm_e2: float | None
    r"""$\lVert g_2 \rVert_1$ of $G_2 = e_2/\gamma$."""
    hinf_norm: float | None
    r"""$\lVert G_1 \rVert_\infty$."""
    kappa: float | None = None
    r"""$\kappa$, the bound on $\lvert \gamma \rvert = \lvert s \rvert$ the bounds assume, when given."""
    bound_e1: float | None = None
    r"""$\kappa \lVert g \rVert_1$, the ultimate bound on $\lvert e_1 \rvert$."""
    bound_e2: float | None = None
    r"""$\kappa \lVert g_2 \rVert_1$, the ultimate bound on $\lvert e_2 \rvert$."""
    reaching: ReachingCheck | None = None
    """The reaching condition, when $k$, $D$ and dmax were given."""
    sampling: SamplingCheck | None = None
    """The sampling condition, when the step, $P$ and $D$ were given."""
    warnings: tuple = ()
    """Warnings on the numerics (e.g. an inaccurate Lyapunov solution)."""
    notes: tuple = ()
    """Notes on what the verdict assumes."""

    def to_dict(self) -> dict:
        """A JSON-ready dict: tuples become lists, a non-finite float (never expected) None.

        Returns:
            {field name: value}, of plain floats, bools, strings, lists and dicts.
        """
        def plain(value):
            if isinstance(value, float):
                return value if math.isfinite(value) else None
            if isinstance(value, (tuple, list)):
                return [plain(v) for v in value]
            if isinstance(value, dict):
                return {k: plain(v) for k, v in value.items()}
            return value
        return plain(dataclasses.asdict(self))
