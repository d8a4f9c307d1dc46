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
r"""The controller's nominal mass $\hat m$ (the PSMC FMU's)."""
DEFAULT_C_HAT = 1.0
r"""The controller's nominal drag coefficient $\hat c$."""


@dataclasses.dataclass(frozen=True)
class ReachingCheck:
    r"""Reaching condition $k > \lvert c_2 + \partial \hat f_1/\partial x_2 \rvert d_{max}$ of the surface (`reaching_condition`)."""

    k: float
    """The switching gain."""
    dmax: float
    r"""$\sup \lvert d \rvert$, the bound on the lumped disturbance."""
    D: float
    """The PD coupling's damping."""
    m_hat: float
    r"""The controller's nominal mass $\hat m$."""
    factor: float
    r"""$\lvert c_2 - D/\hat m \rvert$, the factor $a = \lvert c_2 + \partial \hat f_1/\partial x_2 \rvert$ at $x_2 = 0$."""
    required_k: float
    """``factor * dmax``: the $k$ the condition asks for."""
    margin: float
    """``k - required_k``."""
    holds: bool
    """``k > required_k``."""
    lam: float | None = None
    r"""$\lambda$ of the reaching law, or None."""
    s_bound: float | None = None
    r"""$\max(0, k_{req} - k) / \lambda$ ($k_{req}$: ``required_k``), the ultimate bound on $\lvert s \rvert$ (None without $\lambda$)."""
    worst_case_speed: float | None = None
    r"""$x_2 = 0$ is the worst case for $\lvert x_2 \rvert$ up to this speed; None when it is no upper bound."""


def reaching_condition(c2: float, k: float, D: float, dmax: float, *, lam: float | None = None,
                       m_hat: float = DEFAULT_M_HAT, c_hat: float = DEFAULT_C_HAT) -> ReachingCheck:
    r"""Check $k > \left\lvert c_2 + \partial \hat f_1/\partial x_2 \right\rvert d_{max}$ (the reaching condition).

    With the working surface $\dot s = -k\,\mathrm{sgn}\,s - \lambda s + (c_2 + \partial \hat f_1/\partial x_2)\, d$,
    where $d = \ddot q - \hat f_1$ is the lumped disturbance and $|d| \le d_{max}$, the Lyapunov function
    $V = s^2/2$ gives

    $$\dot V \le -|s| \, (k - a\, d_{max}) - \lambda s^2, \qquad a = \left| c_2 + \frac{\partial \hat f_1}{\partial x_2} \right|.$$

    So $s$ reaches 0 in finite time when $k > a\, d_{max}$; otherwise $|s|$ is ultimately bounded
    by $(a\, d_{max} - k)/\lambda$ (``s_bound``, reported when $\lambda$ is given).

    The factor is evaluated at $x_2 = 0$, where $\partial \hat f_1/\partial x_2 = -2(\hat c/\hat m)|x_2| - D/\hat m$ is
    $-D/\hat m$, so $a = |c_2 - D/\hat m|$.  That is the worst case when $c_2 > D/\hat m$: for
    $|x_2| \le (c_2 \hat m - D)/\hat c$ (``worst_case_speed``, 21.4 m/s for the paper's $c_2 = 10$,
    $D = 1$) $c_2 - D/\hat m - 2(\hat c/\hat m)|x_2|$ stays within $\pm(c_2 - D/\hat m)$.  For $c_2 \le D/\hat m$
    the modulus grows with $|x_2|$, the $x_2 = 0$ value is no upper bound and
    ``worst_case_speed`` is None (`analyze` adds a note).

    Args:
        c2: The surface's $c_2$.
        k: The switching gain, $> 0$.
        D: The PD coupling's damping, $> 0$.
        dmax: $\sup \lvert d \rvert$, $\ge 0$.
        lam: $\lambda$ of the reaching law ($> 0$), or None: then no ``s_bound``.
        m_hat: The controller's nominal mass $\hat m$, $> 0$.
        c_hat: The controller's nominal drag $\hat c$, $> 0$.

    Returns:
        ReachingCheck: the factor, the $k$ required, the margin and whether it holds.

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
    r"""Sampling condition $h \le D/P$, see `sampling_condition`."""

    step: float
    """The controller's sample time $h$ (s)."""
    P: float
    """The PD coupling's stiffness."""
    D: float
    """The PD coupling's damping."""
    limit: float
    """$D/P$ (s)."""
    ratio: float
    """$h P / D$."""
    holds: bool
    r"""ratio $\le 1$."""


def sampling_condition(step: float, P: float, D: float) -> SamplingCheck:
    r"""Check the rule of thumb $h \lesssim D/P$ for the sample time $h$ of the controller.

    The PD coupling $f_{PD} = P(x_3 - x_1) + D(x_4 - x_2)$ acts on the time scale $D/P$ (its
    zero is at $-P/D$).  Sampled and held over $h$, after reaching $|s|$ stays of order
    $k h$ and $K$ of (13) drifts within a step by about $k h^2 P/D$ (the sampled-data
    bound); $h \le D/P$ is where that drift is no larger than the $k h$ band itself.
    Reported as the ratio $h P/D$; the condition holds for ratio $\le 1$.

    Args:
        step: The controller's sample time $h$ (s), $> 0$.
        P: The PD coupling's stiffness, $> 0$.
        D: The PD coupling's damping, $> 0$.

    Returns:
        SamplingCheck: the limit $D/P$, the ratio $h P/D$ and whether it holds.

    Raises:
        ParameterError: a number is not finite or not $> 0$.
    """
    step = check_number("step", step, minimum=0.0)
    P = check_number("P", P, minimum=0.0)
    D = check_number("D", D, minimum=0.0)
    ratio = step * P / D
    return SamplingCheck(step=step, P=P, D=D, limit=D / P, ratio=ratio, holds=ratio <= 1.0)
