"""The time responses and norms of the error dynamics (11), computed with python-control.

Numerics in normalised time.  With ``ωn = √c1``, ``ζ = c2/(2√c1)`` and ``τ = ωn t``,
``G1(σ) = Gn(σ/ωn)/c1`` and ``G2(σ) = G2n(σ/ωn)/ωn`` where ``Gn = 1/(σ² + 2ζσ + 1)``,
``G2n = σ/(σ² + 2ζσ + 1)``.  Hence ``‖g‖₁ = ‖gn‖₁/c1``, ``‖g₂‖₁ = ‖g2n‖₁/ωn``,
``‖G1‖∞ = ‖Gn‖∞/c1``, settling times scale by ``1/ωn`` and the overshoot is unchanged.
The time responses and norms are computed for the normalised system (poles of modulus
one), because python-control's tests for poles on the imaginary axis use an absolute
tolerance (1e-8) that would otherwise depend on ωn.

Every function here takes validated gains of a Hurwitz M (`stability` validates them):
`l1_norms` (quadrature of `control.impulse_response` / `control.initial_response`),
`hinf` (`control.norm`), `step_metrics` (`control.step_info`) and
`natural_frequency_damping` (`control.damp`).
"""
from __future__ import annotations

import functools
import math

import numpy as np

import control

from ..errors import ParameterError

SETTLING_THRESHOLD = 0.02        # step_info band for the settling time (2 %)

# Quadrature of the L1 norms (normalised time, see `_normalised_l1_norms`).
_STEPS_PER_RADIAN = 64     # grid step 1/(64 |p|max): quadrature error <~ 2e-7 relative
_HORIZON = 30.0            # time constants of the slowest mode: e^-30 ~ 1e-13 left out
_MAX_STEPS = 40_000        # per segment
_STEP_INFO_STEPS_PER_RADIAN = 100
_STEP_INFO_HORIZON = 10.0  # time constants; the 2 % settling time is < 6 of them
_STEP_INFO_MAX_STEPS = 40_000


def state_space(c1, c2, name="error_dynamics"):
    """(11) as a `control.StateSpace` (input γ, outputs and states e1, e2), unchecked: `stability.error_dynamics`."""
    return control.ss([[0.0, 1.0], [-c1, -c2]], [[0.0], [1.0]], np.eye(2), [[0.0], [0.0]],
                      inputs=["gamma"], outputs=["e1", "e2"], states=["e1", "e2"], name=name)




def transfer_function(c1, c2, output="e1"):
    """G1 (``"e1"``) or G2 (``"e2"``) as a `control.TransferFunction`, unchecked: `stability.surface_transfer_function`."""
    numerator = {"e1": [1.0], "e2": [1.0, 0.0]}.get(output)
    if numerator is None:
        raise ParameterError(f"output must be 'e1' or 'e2', got {output!r}")
    return control.tf(numerator, [1.0, c2, c1])



def normalise(c1, c2):
    """(ωn, ζ) = (√c1, c2/(2√c1)) of a Hurwitz M, the time scale of the numerics."""
    omega_n = math.sqrt(c1)
    return omega_n, c2 / (2.0 * omega_n)


def _pole_rates(poles):
    """Decay rates and fastest frequency of a Hurwitz M_n = [[0, 1], [-1, -2ζ]].

    Returns ``(sigma_fast, sigma_slow, omega_max, omega_d)``: for a complex pair
    ``σ = -Re p`` (both), ``|p|``, ``|Im p|``; for real poles the fast rate ``max |p|``
    and the slow one from the product of the roots, ``1 / max |p|`` (the directly
    computed small root loses digits when ζ >> 1), and ``omega_d = 0``.
    """
    p = poles[np.argmax(np.abs(poles))]
    if p.imag != 0.0:
        sigma = -p.real
        return sigma, sigma, abs(p), abs(p.imag)
    fast = abs(p)
    return fast, 1.0 / fast, fast, 0.0



def _abs_trapezoid(y, dt):
    """∫|y| dt by the trapezoid rule, each sign change split at its linear zero.

    On an interval whose ends ``a, b`` have opposite signs the linear interpolant has
    area ``dt (a² + b²) / (2 (|a| + |b|))`` under its absolute value.
    """
    a, b = y[..., :-1], y[..., 1:]
    size = np.abs(a) + np.abs(b)
    crossing = a * b < 0.0
    area = np.where(crossing, (a * a + b * b) / np.where(crossing, size, 1.0), size)
    return 0.5 * dt * area.sum(axis=-1)


def _abs_integral(y, dt):
    """Richardson-extrapolated `_abs_trapezoid`: ``(4 I(dt) - I(2dt)) / 3``.

    The trapezoid error is ``-(dt²/12) Σ (f'(b) - f'(a))`` over the pieces where |y| is
    smooth, plus O(dt³) at each sign change; the extrapolation removes the dt² term.
    Needs an even number of intervals.
    """
    fine = _abs_trapezoid(y, dt)
    coarse = _abs_trapezoid(y[..., ::2], 2.0 * dt)
    return fine + (fine - coarse) / 3.0


def _even_steps(duration, dt):
    n = int(math.ceil(duration / dt - 1e-9))
    n = min(max(n, 2), _MAX_STEPS)
    return n + (n % 2)


@functools.lru_cache(maxsize=1024)
def _normalised_l1_norms(zeta):
    """(‖gn‖₁, ‖g2n‖₁) of ``M_n = [[0, 1], [-1, -2ζ]]`` by quadrature of its impulse response.

    python-control's `impulse_response` / `initial_response` give exact samples on a
    uniform grid of step ``1/(64 |p|max)``, integrated by `_abs_integral`.

    * Complex poles ``-σ ± jω_d``: both outputs obey ``y(τ + π/ω_d) = -q y(τ)`` with
      ``q = exp(-σπ/ω_d)``.  Integrating over m whole half periods (covering 30 time
      constants 1/σ when at most 4e4 steps allow it, fewer for very light damping) and
      dividing by ``1 - q^m`` gives the integral to infinity with no truncation error.
    * Real poles (or a half period longer than 30 time constants): the impulse response
      on ``[0, 30/σ_fast]`` at the fast step, continued as an initial-condition response
      from the state reached at the slow step up to ``30/σ_slow``; left out: ``< e^-30``.
    """
    system = state_space(1.0, 2.0 * zeta, name="normalised_error_dynamics")
    sigma_fast, sigma_slow, omega_max, omega_d = _pole_rates(system.poles())
    dt_fast = 1.0 / (_STEPS_PER_RADIAN * omega_max)
    horizon = _HORIZON / sigma_slow

    if omega_d > 0.0 and math.pi / omega_d < horizon:
        half_period = math.pi / omega_d
        per_half = _even_steps(half_period, dt_fast)
        halves = max(1, min(math.ceil(horizon / half_period), _MAX_STEPS // per_half))
        dt = half_period / per_half
        resp = control.impulse_response(system, np.arange(halves * per_half + 1) * dt)
        q_m = math.exp(-sigma_slow * halves * half_period)
        total = _abs_integral(resp.outputs[:, 0, :], dt) / (1.0 - q_m)
        return float(total[0]), float(total[1])

    # Segment 1: everything, resolved on the fast time scale.
    first = min(_HORIZON / sigma_fast, horizon)
    n = _even_steps(first, dt_fast)
    dt = first / n
    resp = control.impulse_response(system, np.arange(n + 1) * dt)
    total = _abs_integral(resp.outputs[:, 0, :], dt)
    # Segment 2: only the slow mode is left; continue from the state reached.
    rest = horizon - first
    if rest > 0.0:
        n = _even_steps(rest, 1.0 / (_STEPS_PER_RADIAN * sigma_slow))
        dt = rest / n
        tail = control.initial_response(system, np.arange(n + 1) * dt,
                                        X0=resp.states[:, 0, -1])
        total = total + _abs_integral(np.asarray(tail.outputs), dt)
    return float(total[0]), float(total[1])


def l1_norms(c1, c2):
    """(‖g‖₁, ‖g₂‖₁) of a Hurwitz M, from the cached normalised norms: `stability.impulse_l1_norm`."""
    omega_n, zeta = normalise(c1, c2)
    n1, n2 = _normalised_l1_norms(zeta)
    return n1 / c1, n2 / omega_n



def hinf(c1, c2):
    """‖G1‖∞ of a Hurwitz M, from the cached normalised norm: `stability.hinf_norm`."""
    return _normalised_hinf_norm(normalise(c1, c2)[1]) / c1


@functools.lru_cache(maxsize=1024)
def _normalised_hinf_norm(zeta):
    return float(control.norm(transfer_function(1.0, 2.0 * zeta), p="inf", tol=1e-10,
                              print_warning=False))



@functools.lru_cache(maxsize=1024)
def _normalised_step_metrics(zeta):
    """(settling time, overshoot %) of the step response of Gn via `control.step_info`.

    Settling time: the end of the last excursion outside ±2 % of the final value, from a
    grid over 10 time constants of the slowest mode (at most 4e4 steps, so to within one
    step; the samples themselves are exact).  Overshoot: ``100 (max y - y∞)/y∞``, closed
    form ``100 exp(-πζ/√(1-ζ²))`` for ζ < 1; for a complex pair it comes from a second,
    fine grid (step ``1/(100 |p|)``) up to 1.5 times the first peak at ``π/ω_d``.
    """
    gn = transfer_function(1.0, 2.0 * zeta)
    _, sigma_slow, omega_max, omega_d = _pole_rates(gn.poles())
    horizon = _STEP_INFO_HORIZON / sigma_slow

    def info(duration):
        n = int(min(math.ceil(duration * _STEP_INFO_STEPS_PER_RADIAN * omega_max),
                    _STEP_INFO_MAX_STEPS))
        return control.step_info(gn, timepts=np.linspace(0.0, duration, max(n, 2) + 1),
                                 SettlingTimeThreshold=SETTLING_THRESHOLD)

    long = info(horizon)
    overshoot = long["Overshoot"]
    if omega_d > 0.0:
        overshoot = info(min(horizon, 1.5 * math.pi / omega_d))["Overshoot"]
    return float(long["SettlingTime"]), float(overshoot)


def step_metrics(c1, c2):
    """(settling time, overshoot %) of the step response of G1: ``Ts = Ts_n/ωn``."""
    omega_n, zeta = normalise(c1, c2)
    settling, overshoot = _normalised_step_metrics(zeta)
    return settling / omega_n, overshoot


def natural_frequency_damping(system, c1, c2):
    """(ωn, ζ) of M, None where undefined.

    For a complex pair ``-σ ± jω_d`` they come from `control.damp`: ``ωn = |p|``,
    ``ζ = -Re p / |p|``.  For real poles damp describes each pole as its own first-order
    mode (``ζ = ±1``), so the second-order values of ``σ² + 2ζωn σ + ωn²`` are used:
    ``ωn = √c1 = √(p1 p2)`` and ``ζ = c2/(2√c1) = -(p1 + p2)/(2ωn)``, taken from the
    polynomial because the small root of a stiff M (c1 << c2²) loses its digits.
    Undefined for ``c1 < 0`` (a saddle); ``ζ`` undefined for ``c1 = 0``.
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        wn, zeta, poles = control.damp(system, doprint=False)
    if poles[0].imag != 0.0:
        return float(wn[0]), float(zeta[0]) + 0.0     # + 0.0 turns -0.0 into 0.0
    if c1 < 0.0:
        return None, None
    if c1 == 0.0:
        return 0.0, None
    omega_n = math.sqrt(c1)
    return omega_n, c2 / (2.0 * omega_n)
