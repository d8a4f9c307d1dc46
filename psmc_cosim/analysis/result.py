"""`StabilityResult`: what `verdicts.surface.analyze` found, as plain numbers (JSON via `to_dict`)."""
from __future__ import annotations

import dataclasses
import math

from .conditions import ReachingCheck, SamplingCheck


@dataclasses.dataclass(frozen=True)
class StabilityResult:
    """Everything `verdicts.surface.analyze` found; plain floats, tuples and None (JSON via `to_dict`).

    Eigenvalues are ``(re, im)`` pairs.  Quantities that do not exist for a non-Hurwitz M
    (norms, bounds, step metrics) are None.  ``ok`` is the exit verdict of ``psmc check``:
    M Hurwitz and every condition that was checked holds.
    """

    c1: float
    c2: float
    hurwitz: bool
    ok: bool
    verdict: str
    eigenvalues: tuple
    unstable_eigenvalues: tuple
    omega_n: float | None
    zeta: float | None
    damping: str
    settling_time: float | None
    overshoot_percent: float | None
    lyapunov_P: tuple | None
    lyapunov_eigenvalues: tuple | None
    lyapunov_residual: float | None
    lyapunov_positive_definite: bool | None
    l1_norm_e1: float | None
    l1_norm_e2: float | None
    hinf_norm: float | None
    kappa: float | None = None
    bound_e1: float | None = None
    bound_e2: float | None = None
    reaching: ReachingCheck | None = None
    sampling: SamplingCheck | None = None
    warnings: tuple = ()
    notes: tuple = ()

    def to_dict(self):
        """A JSON-ready dict: tuples become lists, a non-finite float (never expected) None."""
        def plain(value):
            if isinstance(value, float):
                return value if math.isfinite(value) else None
            if isinstance(value, (tuple, list)):
                return [plain(v) for v in value]
            if isinstance(value, dict):
                return {k: plain(v) for k, v in value.items()}
            return value
        return plain(dataclasses.asdict(self))
