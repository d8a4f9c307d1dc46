"""The controller conditions `psmc check` adds to the error dynamics (11): the reaching
condition of the surface and the sampling condition of the PD coupling (derived on the
documentation's Concepts pages, "Bounds of the sampled loop"); `verdicts.surface.analyze`
checks those its gains allow.
"""
from __future__ import annotations

import dataclasses
import math

from ..errors import check_number

DEFAULT_M_HAT = math.sqrt(5.0)
"""The controller's nominal mass m̂ (the PSMC FMU's)."""
DEFAULT_C_HAT = 1.0
"""The controller's nominal drag coefficient ĉ."""


@dataclasses.dataclass(frozen=True)
class ReachingCheck:
    """Reaching condition ``k > |c2 + ∂f̂1/∂x2| dmax`` of the surface, see `reaching_condition`."""

    k: float
    """The switching gain."""
    dmax: float
    """sup |d|, the bound on the lumped disturbance."""
    D: float
    """The PD coupling's damping."""
    m_hat: float
    """The controller's nominal mass m̂."""
    factor: float
    """|c2 - D/m̂|, the factor a = |c2 + ∂f̂1/∂x2| at x2 = 0."""
    required_k: float
    """factor * dmax: the k the condition asks for."""
    margin: float
    """k - required_k."""
    holds: bool
    """k > required_k."""
    lam: float | None = None
    """λ of the reaching law, or None."""
    s_bound: float | None = None
    """max(0, required_k - k) / λ, the ultimate bound on |s| (None without λ)."""
    worst_case_speed: float | None = None
    """x2 = 0 is the worst case for |x2| up to this speed; None when it is no upper bound."""


def reaching_condition(c2: float, k: float, D: float, dmax: float, *, lam: float | None = None,
                       m_hat: float = DEFAULT_M_HAT, c_hat: float = DEFAULT_C_HAT) -> ReachingCheck:
    """Check ``k > |c2 + ∂f̂1/∂x2| dmax`` (the reaching condition).

    With the working surface ``ṡ = -k sgn s - λ s + (c2 + ∂f̂1/∂x2) d``, where
    ``d = q̈ - f̂1`` is the lumped disturbance and ``|d| <= dmax``, the Lyapunov function
    ``V = s²/2`` gives ``V̇ <= -|s| (k - a dmax) - λ s²`` with ``a = |c2 + ∂f̂1/∂x2|``.  So
    s reaches 0 in finite time when ``k > a dmax``; otherwise |s| is ultimately bounded
    by ``(a dmax - k)/λ`` (``s_bound``, reported when λ is given).

    The factor is evaluated at ``x2 = 0``, where ``∂f̂1/∂x2 = -2(ĉ/m̂)|x2| - D/m̂`` is
    ``-D/m̂``, so ``a = |c2 - D/m̂|``.  That is the worst case when ``c2 > D/m̂``: for
    ``|x2| <= (c2 m̂ - D)/ĉ`` (``worst_case_speed``, 21.4 m/s for the paper's c2 = 10,
    D = 1) ``c2 - D/m̂ - 2(ĉ/m̂)|x2|`` stays within ``±(c2 - D/m̂)``.  For ``c2 <= D/m̂``
    the modulus grows with |x2|, the x2 = 0 value is no upper bound and
    ``worst_case_speed`` is None (`analyze` adds a note).

    Args:
        c2: The surface's c2.
        k: The switching gain, > 0.
        D: The PD coupling's damping, > 0.
        dmax: sup |d|, >= 0.
        lam: λ of the reaching law (> 0), or None: then no ``s_bound``.
        m_hat: The controller's nominal mass m̂, > 0.
        c_hat: The controller's nominal drag ĉ, > 0.

    Returns:
        ReachingCheck: the factor, the k required, the margin and whether it holds.

    Raises:
        ParameterError: a number is not finite or not in its range.
    """
    c2 = check_number("c2", c2)
    k = check_number("k", k, minimum=0.0)
    D = check_number("D", D, minimum=0.0)
    dmax = check_number("dmax", dmax, minimum=0.0, strict=False)
    m_hat = check_number("m_hat", m_hat, minimum=0.0)
    c_hat = check_number("c_hat", c_hat, minimum=0.0)
    if lam is not None:
        lam = check_number("lambda", lam, minimum=0.0)
    factor = abs(c2 - D / m_hat)
    required = factor * dmax
    speed = (c2 * m_hat - D) / c_hat if c2 * m_hat > D else None
    s_bound = None if lam is None else max(0.0, required - k) / lam
    return ReachingCheck(k=k, dmax=dmax, D=D, m_hat=m_hat, factor=factor, required_k=required,
                         margin=k - required, holds=k > required, lam=lam, s_bound=s_bound,
                         worst_case_speed=speed)


@dataclasses.dataclass(frozen=True)
class SamplingCheck:
    """Sampling condition ``h <= D/P``, see `sampling_condition`."""

    step: float
    """The controller's sample time h (s)."""
    P: float
    """The PD coupling's stiffness."""
    D: float
    """The PD coupling's damping."""
    limit: float
    """D/P (s)."""
    ratio: float
    """h P / D."""
    holds: bool
    """ratio <= 1."""


def sampling_condition(step: float, P: float, D: float) -> SamplingCheck:
    """Check the rule of thumb ``h ≲ D/P`` for the sample time h of the controller.

    The PD coupling ``f_PD = P(x3 - x1) + D(x4 - x2)`` acts on the time scale D/P (its
    zero is at ``-P/D``).  Sampled and held over h, after reaching |s| stays of order
    ``k h`` and K of (13) drifts within a step by about ``k h² P/D`` (the sampled-data
    bound); ``h <= D/P`` is where that drift is no larger than the ``k h`` band itself.
    Reported as the ratio ``h P/D``; the condition holds for ratio <= 1.

    Args:
        step: The controller's sample time h (s), > 0.
        P: The PD coupling's stiffness, > 0.
        D: The PD coupling's damping, > 0.

    Returns:
        SamplingCheck: the limit D/P, the ratio h P/D and whether it holds.

    Raises:
        ParameterError: a number is not finite or not > 0.
    """
    step = check_number("step", step, minimum=0.0)
    P = check_number("P", P, minimum=0.0)
    D = check_number("D", D, minimum=0.0)
    ratio = step * P / D
    return SamplingCheck(step=step, P=P, D=D, limit=D / P, ratio=ratio, holds=ratio <= 1.0)
