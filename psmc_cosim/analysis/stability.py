r"""Stability and bound analysis of the sliding-surface error dynamics, eq. (11).

Once the state is near the sliding surface (7), $s = c_1 e_1 + c_2 e_2 + e_3 = \gamma$ with
$|\gamma| \le \kappa$, and the tracking errors $E = [e_1, e_2]$ obey eq. (11):

$$\dot E = M E + \begin{bmatrix} 0 \\ \gamma \end{bmatrix}, \qquad
M = \begin{bmatrix} 0 & 1 \\ -c_1 & -c_2 \end{bmatrix},$$

that is $\ddot e_1 + c_2 \dot e_1 + c_1 e_1 = \gamma$.  Seen as a system driven by $\gamma$, the error dynamics have
the transfer functions ($\sigma$ the Laplace variable):

$$\frac{e_1}{\gamma} = G_1(\sigma) = \frac{1}{\sigma^2 + c_2 \sigma + c_1}, \qquad
\frac{e_2}{\gamma} = G_2(\sigma) = \frac{\sigma}{\sigma^2 + c_2 \sigma + c_1},$$

with impulse responses $g$ and $g_2 = \dot g$.  $M$ is Hurwitz exactly when $c_1 > 0$ and $c_2 > 0$;
then every bounded $\gamma$ gives bounded errors, and since $e_1 = g * \gamma$, $e_2 = g_2 * \gamma$
(convolutions, once the initial error has died out) the ultimate bounds are:

$$|e_1| \le \kappa \lVert g \rVert_1, \qquad |e_2| \le \kappa \lVert g_2 \rVert_1, \qquad
\lVert g \rVert_1 = \int_0^\infty |g(t)| \, dt.$$

Everything is computed with python-control (`control`): poles, `control.damp`,
`control.lyap`, and on explicit time grids `control.impulse_response`,
`control.initial_response`, `control.step_info`, plus `control.norm`.  `surface_properties`
collects them for a verdict (`verdicts.surface.analyze` composes it into a `StabilityResult`).

The numerics (normalised time, quadrature of the impulse responses) are `responses`';
supported: $10^{-5} \le \zeta \le 10^4$ for a Hurwitz $M$ (outside that `ParameterError`),
$|c_1|, |c_2| \le 10^{12}$.  The reaching condition of the surface and the sampling
condition of the PD coupling are in `conditions`.
"""
from __future__ import annotations

import functools
import math
import warnings

import numpy as np

import control

from ..errors import ParameterError, check_number
from . import responses

__all__ = ["surface_parameters", "surface_properties", "error_dynamics", "surface_transfer_function", "is_hurwitz",
           "lyapunov_matrix", "impulse_l1_norm", "hinf_norm", "ultimate_bounds"]

COEFFICIENT_LIMIT = 1e12
r"""$\lvert c_1 \rvert$, $\lvert c_2 \rvert$ at most this."""
ZETA_RANGE = (1e-5, 1e4)
r"""The damping ratios $\zeta$ a Hurwitz $M$ may have here."""
LYAP_RESIDUAL_LIMIT = 1e-8
r"""$\max \lvert M^\top P + P M + I \rvert$ above which $P$ is flagged inaccurate."""


# ---------------------------------------------------------------- validation
@functools.lru_cache(maxsize=4096)
def _checked_surface(c1, c2):
    for name, value in (("c1", c1), ("c2", c2)):
        if abs(value) > COEFFICIENT_LIMIT:
            raise ParameterError(f"{name} must be a finite number with |{name}| <= "
                                 f"{COEFFICIENT_LIMIT:g}, got {value!r}")
    if c1 > 0.0 and c2 > 0.0:
        zeta = c2 / (2.0 * math.sqrt(c1))
        low, high = ZETA_RANGE
        if not low <= zeta <= high:
            raise ParameterError(
                f"c1 = {c1:g}, c2 = {c2:g} give the damping ratio zeta = c2/(2 sqrt(c1)) = "
                f"{zeta:.3g}; supported is {low:g} <= zeta <= {high:g}")
    return c1, c2


def surface_parameters(c1: float, c2: float) -> tuple[float, float]:
    r"""Validated (c1, c2): finite, $\lvert c \rvert \le 10^{12}$, and $\zeta$ in range when Hurwitz.

    Args:
        c1: The surface's $c_1$ (finite, $\lvert c_1 \rvert \le 10^{12}$).
        c2: The surface's $c_2$ (finite, $\lvert c_2 \rvert \le 10^{12}$).

    Returns:
        (c1, c2) as floats.

    Raises:
        ParameterError: a value is not finite, beyond $10^{12}$, or $\zeta$ is outside ZETA_RANGE.
    """
    return _checked_surface(check_number("c1", c1), check_number("c2", c2))


# ---------------------------------------------------------------- systems
def error_dynamics(c1: float, c2: float) -> control.StateSpace:
    r"""The error dynamics (11) as a `control.StateSpace`.

    $A = M = \begin{bmatrix} 0 & 1 \\ -c_1 & -c_2 \end{bmatrix}$, $B = [0, 1]^T$ (input $\gamma$),
    $C = I$ (outputs $e_1$ and $e_2$), $D = 0$.  $c_1$ and $c_2$ must be finite; they may be $\le 0$ (then $M$ is
    not Hurwitz).

    Args:
        c1: The surface's $c_1$ (finite, $\lvert c_1 \rvert \le 10^{12}$).
        c2: The surface's $c_2$ (finite, $\lvert c_2 \rvert \le 10^{12}$).

    Returns:
        control.StateSpace: the system with input $\gamma$ and outputs $(e_1, e_2)$.
    """
    c1, c2 = surface_parameters(c1, c2)
    return responses.state_space(c1, c2)



def surface_transfer_function(c1: float, c2: float, output: str = "e1") -> control.TransferFunction:
    r"""$G_1 = 1/(\sigma^2 + c_2 \sigma + c_1)$ (``output='e1'``) or $G_2 = \sigma/(\sigma^2 + c_2 \sigma + c_1)$ ('e2').

    Args:
        c1: The surface's $c_1$ (finite, $\lvert c_1 \rvert \le 10^{12}$).
        c2: The surface's $c_2$ (finite, $\lvert c_2 \rvert \le 10^{12}$).
        output: ``"e1"`` ($G_1$) or ``"e2"`` ($G_2$).

    Returns:
        control.TransferFunction: $G_1$ or $G_2$.
    """
    c1, c2 = surface_parameters(c1, c2)
    return responses.transfer_function(c1, c2, output)



def is_hurwitz(c1: float, c2: float) -> bool:
    r"""True when both eigenvalues of $M$ have negative real part.

    For the characteristic polynomial $\sigma^2 + c_2 \sigma + c_1$ this is exactly $c_1 > 0$ and
    $c_2 > 0$ (Routh–Hurwitz; the condition the paper states under (11)).  The exact test
    decides, so that computed poles rounding onto the imaginary axis ($c_2 \to 0$, or a slow
    pole $c_1/c_2$ below machine precision of the fast one) cannot flip the verdict.

    Args:
        c1: The surface's $c_1$ (finite, $\lvert c_1 \rvert \le 10^{12}$).
        c2: The surface's $c_2$ (finite, $\lvert c_2 \rvert \le 10^{12}$).

    Returns:
        ``c1 > 0 and c2 > 0``.
    """
    c1, c2 = check_number("c1", c1), check_number("c2", c2)
    return c1 > 0.0 and c2 > 0.0



# ---------------------------------------------------------------- Lyapunov
def lyapunov_matrix(c1: float, c2: float) -> np.ndarray | None:
    r"""The solution $P$ of $M^T P + P M = -I$, or None when it is not unique.

    `control.lyap(A, Q)` solves $A X + X A^T + Q = 0$, so it is called with $A = M^T$
    and $Q = I$.  The solution is unique unless two eigenvalues of $M$ add up to zero,
    which for (11) happens exactly when $c_1 = 0$ (a zero eigenvalue) or $c_2 = 0$
    (eigenvalues $\pm j\sqrt{c_1}$, or $\pm\sqrt{-c_1}$); then None is returned.  In closed form:

    $$P_{11} = \frac{c_2^2 + c_1 + c_1^2}{2 c_1 c_2}, \quad P_{12} = \frac{1}{2 c_1}, \quad
    P_{22} = \frac{1 + c_1}{2 c_1 c_2}.$$

    $P$ is positive definite if and only if $M$ is Hurwitz (Lyapunov's theorem).  The
    equation is ill-conditioned for extreme $\zeta$ or very large $c_1$; `surface_properties` reports the
    residual and flags it above $10^{-8}$.

    Args:
        c1: The surface's $c_1$ (finite, $\lvert c_1 \rvert \le 10^{12}$).
        c2: The surface's $c_2$ (finite, $\lvert c_2 \rvert \le 10^{12}$).

    Returns:
        numpy.ndarray | None: $P$ ($2 \times 2$), or None when $c_1 = 0$ or $c_2 = 0$.
    """
    c1, c2 = surface_parameters(c1, c2)
    if c1 == 0.0 or c2 == 0.0:
        return None
    m = np.array([[0.0, 1.0], [-c1, -c2]])
    with warnings.catch_warnings():   # scipy warns when it has to perturb a near-singular
        warnings.simplefilter("ignore", RuntimeWarning)   # case; the residual shows it
        p = np.asarray(control.lyap(m.T, np.eye(2)), dtype=float)
    return 0.5 * (p + p.T)     # symmetric up to rounding; make it exactly so


def _lyapunov_summary(c1, c2):
    """(P, eig P, residual, P > 0), None when there is no unique P.

    P and its eigenvalues are None (residual kept) when ``max |MᵀP + PM + I| > 1e-8``:
    then lyap's answer is not accurate enough to judge definiteness by.
    """
    p = lyapunov_matrix(c1, c2)
    if p is None:
        return None
    m = np.array([[0.0, 1.0], [-c1, -c2]])
    with np.errstate(all="ignore"):
        residual = float(np.max(np.abs(m.T @ p + p @ m + np.eye(2))))
    if not residual <= LYAP_RESIDUAL_LIMIT:
        return None, None, residual if math.isfinite(residual) else None, None
    eig = np.linalg.eigvalsh(p)
    return (tuple(tuple(float(v) for v in row) for row in p), tuple(float(v) for v in eig),
            residual, bool(eig[0] > 0.0))



def impulse_l1_norm(c1: float, c2: float, output: str = "e1") -> float | None:
    r"""L1 norm $\lVert g \rVert_1 = \int_0^\infty \lvert g(t) \rvert \, dt$ of the impulse response of $G_1$ (``'e1'``) or $G_2$.

    None when $M$ is not Hurwitz (the integral diverges).  Computed by quadrature of the
    python-control impulse response in normalised time (see `_normalised_l1_norms`;
    accurate to about $10^{-7}$ relative), cached.  Closed forms for checking, with
    $\omega_n = \sqrt{c_1}$, $\zeta = c_2/(2\sqrt{c_1})$:

    * $\zeta \ge 1$: $g \ge 0$, so $\lVert g \rVert_1 = G_1(0) = 1/c_1$; $g$ rises to one maximum and decays,
      so $\lVert g_2 \rVert_1 = \lVert \dot g \rVert_1 = 2 \max g$ ($2/(e\, \omega_n)$ at $\zeta = 1$).
    * $\zeta < 1$: $\lVert g \rVert_1 = \coth\left(\frac{\pi\zeta}{2\sqrt{1-\zeta^2}}\right) / c_1$.

    Always $\lVert G_1 \rVert_\infty \le \lVert g \rVert_1$.

    Args:
        c1: The surface's $c_1$ (finite, $\lvert c_1 \rvert \le 10^{12}$).
        c2: The surface's $c_2$ (finite, $\lvert c_2 \rvert \le 10^{12}$).
        output: ``"e1"`` ($\lVert g \rVert_1$ of $G_1$) or ``"e2"`` ($\lVert g_2 \rVert_1$ of $G_2$).

    Returns:
        The norm, or None when $M$ is not Hurwitz.

    Raises:
        ParameterError: ``output`` is neither ``"e1"`` nor ``"e2"``, or $c_1$, $c_2$ out of range.
    """
    c1, c2 = surface_parameters(c1, c2)
    if output not in ("e1", "e2"):
        raise ParameterError(f"output must be 'e1' or 'e2', got {output!r}")
    if not is_hurwitz(c1, c2):
        return None
    return responses.l1_norms(c1, c2)[0 if output == "e1" else 1]


def hinf_norm(c1: float, c2: float) -> float | None:
    r"""$H_\infty$ norm $\sup_\omega \lvert G_1(j\omega) \rvert$ of $G_1 = 1/(\sigma^2 + c_2 \sigma + c_1)$, None if not Hurwitz.

    ``control.norm(Gn, p='inf') / c1`` (normalised time, see the module docstring).
    Closed form: $1/(c_2 \sqrt{c_1 - c_2^2/4})$ for $\zeta < 1/\sqrt{2}$ (resonance peak), else $1/c_1$.

    Args:
        c1: The surface's $c_1$ (finite, $\lvert c_1 \rvert \le 10^{12}$).
        c2: The surface's $c_2$ (finite, $\lvert c_2 \rvert \le 10^{12}$).

    Returns:
        $\lVert G_1 \rVert_\infty$, or None when $M$ is not Hurwitz.
    """
    c1, c2 = surface_parameters(c1, c2)
    if not is_hurwitz(c1, c2):
        return None
    return responses.hinf(c1, c2)



def ultimate_bounds(c1: float, c2: float, kappa: float) -> tuple[float, float] | None:
    r"""Ultimate bounds $\kappa \lVert g \rVert_1$, $\kappa \lVert g_2 \rVert_1$ on $\lvert e_1 \rvert$, $\lvert e_2 \rvert$
    for $\lvert\gamma\rvert \le \kappa$.

    From (11): $e_1 = g * \gamma$ and $e_2 = g_2 * \gamma$ (convolutions, after the transient of
    the initial error), so $|e_1| \le \lVert g \rVert_1 \sup|\gamma|$.  None when $M$ is not Hurwitz.  Cheap
    to call repeatedly (the norms are cached).

    Args:
        c1: The surface's $c_1$ (finite, $\lvert c_1 \rvert \le 10^{12}$).
        c2: The surface's $c_2$ (finite, $\lvert c_2 \rvert \le 10^{12}$).
        kappa: $\kappa \ge 0$, the bound on $\lvert \gamma \rvert = \lvert s \rvert$ once the state is near the surface.

    Returns:
        (bound on $\lvert e_1 \rvert$, bound on $\lvert e_2 \rvert$), or None when $M$ is not Hurwitz.
    """
    c1, c2 = surface_parameters(c1, c2)
    kappa = check_number("kappa", kappa, minimum=0.0, strict=False)
    if not is_hurwitz(c1, c2):
        return None
    n1, n2 = responses.l1_norms(c1, c2)
    return kappa * n1, kappa * n2



# ---------------------------------------------------------------- analysis
def _damping_class(hurwitz, c1, c2, zeta):
    if not hurwitz:
        if c1 > 0.0:
            return "undamped" if c2 == 0.0 else "negatively damped"
        return "unstable"
    if abs(zeta - 1.0) <= 1e-9:
        return "critically damped"
    return "underdamped" if zeta < 1.0 else "overdamped"


def _pair(z):
    return (float(np.real(z)) + 0.0, float(np.imag(z)) + 0.0)   # no -0.0


def surface_properties(c1: float, c2: float) -> dict:
    r"""The numbers of $M = \begin{bmatrix} 0 & 1 \\ -c_1 & -c_2 \end{bmatrix}$ that a verdict on (11) reports, by the
    names of `StabilityResult`'s fields: the poles (``eigenvalues``, ``unstable_eigenvalues``: those with
    $\operatorname{Re} \ge 0$), ``hurwitz`` (`is_hurwitz`), ``omega_n``, ``zeta`` and ``damping`` (`control.damp`),
    settling time and overshoot of $G_1$'s step response (`control.step_info`), the Lyapunov matrix
    of $M^\top P + P M = -I$ with its eigenvalues and residual, $\lVert g \rVert_1$, $\lVert g_2 \rVert_1$ and
    $\lVert G_1 \rVert_\infty$ (None where $M$ is not Hurwitz); and ``lyapunov_inaccurate``: True when lyap's
    residual is above LYAP_RESIDUAL_LIMIT ($P$ is then not reported). $c_1$, $c_2$ as `surface_parameters` gives them.

    Args:
        c1: The surface's $c_1$ (finite, $\lvert c_1 \rvert \le 10^{12}$).
        c2: The surface's $c_2$ (finite, $\lvert c_2 \rvert \le 10^{12}$).

    Returns:
        {field name of `StabilityResult`: value} (plus ``lyapunov_inaccurate``).
    """
    system = error_dynamics(c1, c2)
    poles = system.poles()
    hurwitz = is_hurwitz(c1, c2)
    unstable = [p for p in poles if p.real >= 0.0]
    if not hurwitz and not unstable:          # rounding put an axis pole just left of it
        unstable = [p for p in poles if p.real == max(poles.real)]
    omega_n, zeta = responses.natural_frequency_damping(system, c1, c2)
    lyap = _lyapunov_summary(c1, c2)
    settling = overshoot = l1_e1 = l1_e2 = hinf = None
    if hurwitz:
        settling, overshoot = responses.step_metrics(c1, c2)
        l1_e1, l1_e2 = responses.l1_norms(c1, c2)
        hinf = responses.hinf(c1, c2)
    return dict(
        hurwitz=hurwitz, eigenvalues=tuple(_pair(p) for p in poles),
        unstable_eigenvalues=tuple(_pair(p) for p in unstable),
        omega_n=omega_n, zeta=zeta, damping=_damping_class(hurwitz, c1, c2, zeta),
        settling_time=settling, overshoot_percent=overshoot,
        lyapunov_P=lyap[0] if lyap else None, lyapunov_eigenvalues=lyap[1] if lyap else None,
        lyapunov_residual=lyap[2] if lyap else None, lyapunov_positive_definite=lyap[3] if lyap else None,
        l1_norm_e1=l1_e1, l1_norm_e2=l1_e2, hinf_norm=hinf,
        lyapunov_inaccurate=lyap is not None and lyap[0] is None)
