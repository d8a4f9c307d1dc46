"""Stability and bound analysis of the sliding-surface error dynamics, eq. (11).

Once the state is near the sliding surface (7), ``s = c1 e1 + c2 e2 + e3 = γ`` with
``|γ| <= κ``, and the tracking errors ``E = [e1, e2]`` obey eq. (11)::

    Ė = M E + [0, γ]ᵀ,        M = [[0, 1], [-c1, -c2]],

that is ``ë1 + c2 ė1 + c1 e1 = γ``.  Seen as a system driven by γ, the error dynamics have
the transfer functions (σ the Laplace variable)::

    e1 / γ = G1(σ) = 1 / (σ² + c2 σ + c1),      e2 / γ = G2(σ) = σ / (σ² + c2 σ + c1),

with impulse responses ``g`` and ``g₂ = ġ``.  M is Hurwitz exactly when c1 > 0 and c2 > 0;
then every bounded γ gives bounded errors, and since ``e1 = g * γ``, ``e2 = g₂ * γ``
(convolutions, once the initial error has died out) the ultimate bounds are::

    |e1| <= κ ‖g‖₁,     |e2| <= κ ‖g₂‖₁,      ‖g‖₁ = ∫₀^∞ |g(t)| dt.

Everything is computed with python-control (`control`): poles, `control.damp`,
`control.lyap`, and on explicit time grids `control.impulse_response`,
`control.initial_response`, `control.step_info`, plus `control.norm`.  `analyze` collects
it into a `StabilityResult`; `format_table` renders that for ``psmc check``.

The numerics (normalised time, quadrature of the impulse responses) are `responses`';
supported: ``1e-5 <= ζ <= 1e4`` for a Hurwitz M (outside that `ParameterError`),
``|c1|, |c2| <= 1e12``.  The reaching condition of the surface and the sampling
condition of the PD coupling are checked on request (`conditions`).
"""
from __future__ import annotations

import functools
import math
import warnings

import numpy as np

import control

from ..errors import ParameterError, check_number
from . import responses
from .conditions import DEFAULT_C_HAT, DEFAULT_M_HAT, reaching_condition, sampling_condition
from .result import StabilityResult

__all__ = ["StabilityResult", "analyze", "error_dynamics", "surface_transfer_function", "is_hurwitz",
           "lyapunov_matrix", "impulse_l1_norm", "hinf_norm", "ultimate_bounds", "format_table"]

COEFFICIENT_LIMIT = 1e12         # |c1|, |c2| at most this
ZETA_RANGE = (1e-5, 1e4)         # damping ratios a Hurwitz M may have here
LYAP_RESIDUAL_LIMIT = 1e-8       # max |MᵀP + PM + I| above which P is flagged inaccurate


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


def _surface_parameters(c1, c2):
    """Validated (c1, c2): finite, ``|c| <= 1e12``, and ζ in range when Hurwitz."""
    return _checked_surface(check_number("c1", c1), check_number("c2", c2))


# ---------------------------------------------------------------- systems
def error_dynamics(c1, c2):
    """The error dynamics (11) as a `control.StateSpace`.

    ``A = M = [[0, 1], [-c1, -c2]]``, ``B = [0, 1]ᵀ`` (input γ), ``C = I`` (outputs e1
    and e2), ``D = 0``.  c1 and c2 must be finite; they may be <= 0 (then M is not
    Hurwitz).
    """
    c1, c2 = _surface_parameters(c1, c2)
    return responses.state_space(c1, c2)



def surface_transfer_function(c1, c2, output="e1"):
    """``G1 = 1/(σ² + c2σ + c1)`` (``output='e1'``) or ``G2 = σ/(σ² + c2σ + c1)`` ('e2')."""
    c1, c2 = _surface_parameters(c1, c2)
    return responses.transfer_function(c1, c2, output)



def is_hurwitz(c1, c2):
    """True when both eigenvalues of M have negative real part.

    For the characteristic polynomial ``σ² + c2σ + c1`` this is exactly ``c1 > 0 and
    c2 > 0`` (Routh–Hurwitz; the condition the paper states under (11)).  The exact test
    decides, so that computed poles rounding onto the imaginary axis (c2 → 0, or a slow
    pole ``c1/c2`` below machine precision of the fast one) cannot flip the verdict.
    """
    c1, c2 = check_number("c1", c1), check_number("c2", c2)
    return c1 > 0.0 and c2 > 0.0



# ---------------------------------------------------------------- Lyapunov
def lyapunov_matrix(c1, c2):
    """The solution P of ``MᵀP + PM = -I``, or None when it is not unique.

    `control.lyap(A, Q)` solves ``A X + X Aᵀ + Q = 0``, so it is called with ``A = Mᵀ``
    and ``Q = I``.  The solution is unique unless two eigenvalues of M add up to zero,
    which for (11) happens exactly when ``c1 = 0`` (a zero eigenvalue) or ``c2 = 0``
    (eigenvalues ``±j√c1``, or ``±√-c1``); then None is returned.  In closed form::

        P11 = (c2² + c1 + c1²) / (2 c1 c2),  P12 = 1 / (2 c1),  P22 = (1 + c1) / (2 c1 c2).

    P is positive definite if and only if M is Hurwitz (Lyapunov's theorem).  The
    equation is ill-conditioned for extreme ζ or very large c1; `analyze` reports the
    residual and flags it above 1e-8.
    """
    c1, c2 = _surface_parameters(c1, c2)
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



def impulse_l1_norm(c1, c2, output="e1"):
    """L1 norm ``‖g‖₁ = ∫₀^∞ |g(t)| dt`` of the impulse response of G1 (``'e1'``) or G2.

    None when M is not Hurwitz (the integral diverges).  Computed by quadrature of the
    python-control impulse response in normalised time (see `_normalised_l1_norms`;
    accurate to about 1e-7 relative), cached.  Closed forms for checking, with
    ``ωn = √c1``, ``ζ = c2/(2√c1)``:

    * ζ >= 1: ``g >= 0``, so ``‖g‖₁ = G1(0) = 1/c1``; g rises to one maximum and decays,
      so ``‖g₂‖₁ = ‖ġ‖₁ = 2 max g`` (``2/(e ωn)`` at ζ = 1).
    * ζ < 1: ``‖g‖₁ = coth(πζ / (2√(1-ζ²))) / c1``.

    Always ``‖G1‖∞ <= ‖g‖₁``.
    """
    c1, c2 = _surface_parameters(c1, c2)
    if output not in ("e1", "e2"):
        raise ParameterError(f"output must be 'e1' or 'e2', got {output!r}")
    if not is_hurwitz(c1, c2):
        return None
    return responses.l1_norms(c1, c2)[0 if output == "e1" else 1]


def hinf_norm(c1, c2):
    """H∞ norm ``sup_ω |G1(jω)|`` of ``G1 = 1/(σ² + c2σ + c1)``, None if not Hurwitz.

    ``control.norm(Gn, p='inf') / c1`` (normalised time, see the module docstring).
    Closed form: ``1/(c2 √(c1 - c2²/4))`` for ``ζ < 1/√2`` (resonance peak), else ``1/c1``.
    """
    c1, c2 = _surface_parameters(c1, c2)
    if not is_hurwitz(c1, c2):
        return None
    return responses.hinf(c1, c2)



def ultimate_bounds(c1, c2, kappa):
    """Ultimate bounds ``(κ‖g‖₁, κ‖g₂‖₁)`` on ``(|e1|, |e2|)`` for ``|γ| <= κ``.

    From (11): ``e1 = g * γ`` and ``e2 = g₂ * γ`` (convolutions, after the transient of
    the initial error), so ``|e1| <= ‖g‖₁ sup|γ|``.  None when M is not Hurwitz.  Cheap
    to call repeatedly (the norms are cached).
    """
    c1, c2 = _surface_parameters(c1, c2)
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


def analyze(c1, c2, kappa=None, *, k=None, lam=None, P=None, D=None, step=None, dmax=None,
            m_hat=DEFAULT_M_HAT, c_hat=DEFAULT_C_HAT):
    """Stability and bound analysis of the error dynamics (11) for the surface (c1, c2).

    Reports the poles of M, the Hurwitz verdict (`is_hurwitz`), ωn and ζ (`control.damp`),
    settling time and overshoot of the step response of G1 (`control.step_info`), the
    Lyapunov matrix of ``MᵀP + PM = -I`` (`lyapunov_matrix`) with its eigenvalues and the
    residual ``max |MᵀP + PM + I|``, ``‖g‖₁``, ``‖g₂‖₁`` (`impulse_l1_norm`) and ``‖G1‖∞``
    (`hinf_norm`); with ``kappa`` the ultimate bounds (`ultimate_bounds`).

    The reaching condition is checked when k, D and dmax are given (`reaching_condition`,
    λ adds the bound on s), the sampling condition when step, P and D are given
    (`sampling_condition`).  c1 and c2 must be finite (<= 0 is allowed and reported as
    not Hurwitz); k, lam, P, D, step, m_hat must be finite and > 0, kappa and dmax
    finite and >= 0; otherwise `ParameterError` names the parameter.
    """
    c1, c2 = _surface_parameters(c1, c2)
    given = {name: check_number(name, value, minimum=0.0, strict=strict) for name, value, strict in (
        ("kappa", kappa, False), ("k", k, True), ("lambda", lam, True), ("P", P, True), ("D", D, True),
        ("step", step, True), ("dmax", dmax, False)) if value is not None}
    m_hat = check_number("m_hat", m_hat, minimum=0.0)
    c_hat = check_number("c_hat", c_hat, minimum=0.0)

    system = error_dynamics(c1, c2)
    poles = system.poles()
    hurwitz = is_hurwitz(c1, c2)
    unstable = [p for p in poles if p.real >= 0.0]
    if not hurwitz and not unstable:          # rounding put an axis pole just left of it
        unstable = [p for p in poles if p.real == max(poles.real)]
    omega_n, zeta = responses.natural_frequency_damping(system, c1, c2)
    lyap = _lyapunov_summary(c1, c2)
    notes = []
    if lyap is not None and lyap[0] is None:
        notes.append("control.lyap is inaccurate here (residual max|M'P+PM+I| = "
                     f"{_g(lyap[2])} > {LYAP_RESIDUAL_LIMIT:g}): the Lyapunov equation is "
                     "ill-conditioned for these c1, c2; P is not reported")
    settling = overshoot = l1_e1 = l1_e2 = hinf = None
    if hurwitz:
        settling, overshoot = responses.step_metrics(c1, c2)
        l1_e1, l1_e2 = responses.l1_norms(c1, c2)
        hinf = responses.hinf(c1, c2)

    kappa = given.get("kappa")
    bounds = ultimate_bounds(c1, c2, kappa) if kappa is not None else None

    failures, failed, checked = [], [], []
    reaching = sampling = None
    if all(name in given for name in ("k", "D", "dmax")):
        reaching = reaching_condition(c2, given["k"], given["D"], given["dmax"],
                                      lam=given.get("lambda"), m_hat=m_hat, c_hat=c_hat)
        checked.append("reaching")
        if not reaching.holds:
            failed.append("reaching")
            failures.append(
                f"reaching condition fails: k = {reaching.k:.6g} <= |c2 - D/m_hat|*dmax = "
                f"{reaching.factor:.6g}*{reaching.dmax:.6g} = {reaching.required_k:.6g}")
        if reaching.worst_case_speed is None:
            notes.append("c2 <= D/m_hat: |c2 + df1/dx2| grows with |x2|, the x2 = 0 value "
                         "used for the reaching condition is not an upper bound")
    elif any(name in given for name in ("k", "dmax", "lambda")):
        missing = [n for n in ("k", "D", "dmax") if n not in given]
        notes.append(f"reaching condition not checked: needs {', '.join(missing)} as well")
    if all(name in given for name in ("step", "P", "D")):
        sampling = sampling_condition(given["step"], given["P"], given["D"])
        checked.append("sampling")
        if not sampling.holds:
            failed.append("sampling")
            failures.append(
                f"sampling condition fails: step h = {sampling.step:.6g} > D/P = "
                f"{sampling.limit:.6g} (h*P/D = {sampling.ratio:.6g})")
    elif any(name in given for name in ("step", "P")):
        missing = [n for n in ("step", "P", "D") if n not in given]
        notes.append(f"sampling condition not checked: needs {', '.join(missing)} as well")

    damping = _damping_class(hurwitz, c1, c2, zeta)
    if hurwitz:
        verdict = f"M is Hurwitz: {damping}, zeta = {zeta:.6g}, wn = {omega_n:.6g} rad/s"
        if failed:
            verdict = (f"FAIL: {verdict}; but the {' and '.join(failed)} condition"
                       + ("s fail" if len(failed) > 1 else " fails"))
        elif checked:
            verdict = (f"OK: {verdict}; the {' and '.join(checked)} condition"
                       + ("s hold" if len(checked) > 1 else " holds"))
        else:
            verdict = f"OK: {verdict}"
    else:
        offending = ("eigenvalues " if len(unstable) > 1 else "eigenvalue ") + \
            _format_eigenvalues([_pair(p) for p in unstable])
        verdict = (f"NOT HURWITZ: {offending} with Re >= 0, so the error dynamics (11) are "
                   f"not asymptotically stable (Hurwitz needs c1 > 0 and c2 > 0)")
        failures.insert(0, f"M is not Hurwitz: {offending} with Re >= 0")

    return StabilityResult(
        c1=c1, c2=c2, hurwitz=hurwitz, ok=hurwitz and not failures, verdict=verdict,
        eigenvalues=tuple(_pair(p) for p in poles),
        unstable_eigenvalues=tuple(_pair(p) for p in unstable),
        omega_n=omega_n, zeta=zeta, damping=damping,
        settling_time=settling, overshoot_percent=overshoot,
        lyapunov_P=lyap[0] if lyap else None, lyapunov_eigenvalues=lyap[1] if lyap else None,
        lyapunov_residual=lyap[2] if lyap else None, lyapunov_positive_definite=lyap[3] if lyap else None,
        l1_norm_e1=l1_e1, l1_norm_e2=l1_e2, hinf_norm=hinf,
        kappa=kappa, bound_e1=bounds[0] if bounds else None, bound_e2=bounds[1] if bounds else None,
        reaching=reaching, sampling=sampling, warnings=tuple(failures), notes=tuple(notes))


# ---------------------------------------------------------------- human output
def _g(x):
    return "-" if x is None else f"{x:.6g}"


def _format_eigenvalues(values):
    values = [complex(*v) if isinstance(v, tuple) else complex(v) for v in values]
    if len(values) == 2 and values[0].imag != 0.0 and values[0] == values[1].conjugate():
        return f"{_g(values[0].real)} +/- {_g(abs(values[0].imag))}j"
    return ", ".join(_g(v.real) if v.imag == 0.0 else f"{_g(v.real)}{v.imag:+.6g}j"
                     for v in values)


def format_table(result, verdict=True):
    """The table of ``psmc check``: the one-line verdict (unless ``verdict`` is False: the
    command prints its overall verdict last), then the aligned rows."""
    r = result
    rows = [("eigenvalues of M", _format_eigenvalues(r.eigenvalues)),
            ("natural frequency wn", "-" if r.omega_n is None else f"{r.omega_n:.6g} rad/s"),
            ("damping ratio zeta", f"{_g(r.zeta)} ({r.damping})"),
            ("settling time (2 %)", "-" if r.settling_time is None else f"{r.settling_time:.6g} s"),
            ("overshoot", "-" if r.overshoot_percent is None else f"{r.overshoot_percent:.6g} %")]
    if r.lyapunov_P is None:
        rows.append(("Lyapunov P, M'P+PM=-I", "no unique solution (c1 = 0 or c2 = 0)"
                     if r.lyapunov_residual is None else
                     f"inaccurate, residual {r.lyapunov_residual:.3g} (see note)"))
    else:
        (p11, p12), (_, p22) = r.lyapunov_P
        definite = "positive definite" if r.lyapunov_positive_definite else "NOT positive definite"
        rows += [("Lyapunov P, M'P+PM=-I", f"P11 = {p11:.6g}, P12 = {p12:.6g}, P22 = {p22:.6g}"),
                 ("eig(P)", ", ".join(_g(v) for v in r.lyapunov_eigenvalues) + f" ({definite})"),
                 ("lyap residual", f"{r.lyapunov_residual:.3g}")]
    rows += [("||g||_1, G1 = 1/(s^2+c2 s+c1)", _g(r.l1_norm_e1)),
             ("||g2||_1, G2 = s/(s^2+c2 s+c1)", _g(r.l1_norm_e2)),
             ("H-inf norm of G1", _g(r.hinf_norm))]
    if r.kappa is not None:
        rows += [("kappa = sup|gamma|", _g(r.kappa)),
                 ("bound |e1| <= kappa ||g||_1", _g(r.bound_e1)),
                 ("bound |e2| <= kappa ||g2||_1", _g(r.bound_e2))]
    if r.reaching is not None:
        c = r.reaching
        rows.append(("reaching k > |c2-D/m_hat| dmax",
                     f"{c.k:.6g} {'>' if c.holds else '<='} {c.factor:.6g} * {c.dmax:.6g} = "
                     f"{c.required_k:.6g}: {'holds' if c.holds else 'FAILS'}"))
        if c.s_bound is not None:
            rows.append(("bound |s| (continuous time)", _g(c.s_bound)))
    if r.sampling is not None:
        c = r.sampling
        rows.append(("sampling h <= D/P",
                     f"{c.step:.6g} {'<=' if c.holds else '>'} {c.limit:.6g} (h P/D = "
                     f"{c.ratio:.6g}): {'holds' if c.holds else 'FAILS'}"))
    width = max(len(label) for label, _ in rows)
    lines = [r.verdict] * bool(verdict) + [f"  {label:<{width}}  {value}" for label, value in rows]
    lines += [f"  note: {note}" for note in r.notes]
    return "\n".join(lines)
