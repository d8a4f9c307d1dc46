"""The verdict on the sliding surface's error dynamics (11) for ``psmc check``: `analyze`
composes the numbers of M (`analysis.stability.surface_properties`), the ultimate bounds, the
reaching and sampling conditions its gains allow (`analysis.conditions`) and the one-line verdict
into a `StabilityResult`; `format_table` renders that."""
from __future__ import annotations

from ..analysis import stability
from ..analysis.conditions import DEFAULT_C_HAT, DEFAULT_M_HAT, reaching_condition, sampling_condition
from ..analysis.result import StabilityResult
from ..errors import check_number


def analyze(c1: float, c2: float, kappa: float | None = None, *, k: float | None = None, lam: float | None = None,
            P: float | None = None, D: float | None = None, step: float | None = None, dmax: float | None = None,
            m_hat: float = DEFAULT_M_HAT, c_hat: float = DEFAULT_C_HAT) -> StabilityResult:
    r"""Stability and bound analysis of the error dynamics (11) for the surface $(c_1, c_2)$.

    Reports the poles of M, the Hurwitz verdict (`is_hurwitz`), $\omega_n$ and $\zeta$ (`control.damp`), settling time and
    overshoot of the step response of $G_1$ (`control.step_info`), the Lyapunov matrix of $M^\top P + P M = -I$
    (`lyapunov_matrix`) with its eigenvalues and the residual $\max \lvert M^\top P + P M + I \rvert$, $\lVert g \rVert_1$,
    $\lVert g_2 \rVert_1$ (`impulse_l1_norm`) and $\lVert G_1 \rVert_\infty$ (`hinf_norm`), all of `analysis.stability`; with
    ``kappa`` the ultimate bounds (`ultimate_bounds`). The reaching condition is checked when k, D and dmax are given
    (`reaching_condition`; $\lambda$ adds the bound on s), the sampling condition when step, P and D are (`sampling_condition`).

    Args:
        c1: the surface's $c_1$.
        c2: the surface's $c_2$.
        kappa: a bound $\kappa$ on $|\gamma|$ of (11), for the ultimate bounds on $|e_1|, |e_2|$; None: none.
        k: the switching gain.
        lam: $\lambda$ of the reaching law (adds the bound on s).
        P: the PD coupling's stiffness.
        D: the PD coupling's damping.
        step: the controller's sample time $h$ [s].
        dmax: $\sup |d|$, the lumped disturbance's bound.
        m_hat: the controller's nominal mass $\hat m$.
        c_hat: the controller's nominal drag $\hat c$.

    Returns:
        The `StabilityResult`: the numbers of M, the bounds, the conditions checked, ``ok`` and the verdict line.

    Raises:
        ParameterError: c1 or c2 not finite ($\le 0$ is allowed: not Hurwitz); k, lam, P, D, step, m_hat or c_hat not
            finite and $> 0$; kappa or dmax not finite and $\ge 0$.
    """
    c1, c2 = stability.surface_parameters(c1, c2)
    given = {name: check_number(name, value, minimum=0.0, strict=strict) for name, value, strict in (
        ("kappa", kappa, False), ("k", k, True), ("lambda", lam, True), ("P", P, True), ("D", D, True),
        ("step", step, True), ("dmax", dmax, False)) if value is not None}
    m_hat = check_number("m_hat", m_hat, minimum=0.0)
    c_hat = check_number("c_hat", c_hat, minimum=0.0)
    found = stability.surface_properties(c1, c2)
    notes = []
    if found.pop("lyapunov_inaccurate"):
        notes.append("control.lyap is inaccurate here (residual max|M'P+PM+I| = "
                     f"{_g(found['lyapunov_residual'])} > {stability.LYAP_RESIDUAL_LIMIT:g}): the Lyapunov equation is "
                     "ill-conditioned for these c1, c2; P is not reported")
    kappa = given.get("kappa")
    bounds = stability.ultimate_bounds(c1, c2, kappa) if kappa is not None else None
    reaching, reaching_failure = _reaching(c2, given, m_hat, c_hat, notes)
    sampling, sampling_failure = _sampling(given, notes)
    checked = [name for name, c in (("reaching", reaching), ("sampling", sampling)) if c is not None]
    failed = [name for name, f in (("reaching", reaching_failure), ("sampling", sampling_failure)) if f is not None]
    failures = [f for f in (reaching_failure, sampling_failure) if f is not None]
    verdict, not_hurwitz = _verdict(found, failed, checked)
    if not_hurwitz is not None:
        failures.insert(0, not_hurwitz)
    return StabilityResult(
        c1=c1, c2=c2, ok=found["hurwitz"] and not failures, verdict=verdict, **found,
        kappa=kappa, bound_e1=bounds[0] if bounds else None, bound_e2=bounds[1] if bounds else None,
        reaching=reaching, sampling=sampling, warnings=tuple(failures), notes=tuple(notes))


def _reaching(c2, given, m_hat, c_hat, notes):
    """(the reaching condition or None when k, D or dmax is missing, its failure text or None);
    ``notes`` gets what limits it."""
    if all(name in given for name in ("k", "D", "dmax")):
        reaching = reaching_condition(c2, given["k"], given["D"], given["dmax"],
                                      lam=given.get("lambda"), m_hat=m_hat, c_hat=c_hat)
        failure = None
        if not reaching.holds:
            failure = (f"reaching condition fails: k = {reaching.k:.6g} <= |c2 - D/m_hat|*dmax = "
                       f"{reaching.factor:.6g}*{reaching.dmax:.6g} = {reaching.required_k:.6g}")
        if reaching.worst_case_speed is None:
            notes.append("c2 <= D/m_hat: |c2 + df1/dx2| grows with |x2|, the x2 = 0 value "
                         "used for the reaching condition is not an upper bound")
        return reaching, failure
    if any(name in given for name in ("k", "dmax", "lambda")):
        missing = [n for n in ("k", "D", "dmax") if n not in given]
        notes.append(f"reaching condition not checked: needs {', '.join(missing)} as well")
    return None, None


def _sampling(given, notes):
    """(the sampling condition or None when step, P or D is missing, its failure text or None)."""
    if all(name in given for name in ("step", "P", "D")):
        sampling = sampling_condition(given["step"], given["P"], given["D"])
        failure = None
        if not sampling.holds:
            failure = (f"sampling condition fails: step h = {sampling.step:.6g} > D/P = "
                       f"{sampling.limit:.6g} (h*P/D = {sampling.ratio:.6g})")
        return sampling, failure
    if any(name in given for name in ("step", "P")):
        missing = [n for n in ("step", "P", "D") if n not in given]
        notes.append(f"sampling condition not checked: needs {', '.join(missing)} as well")
    return None, None


def _verdict(found, failed, checked):
    """(the one-line verdict, the failure "M is not Hurwitz: ..." or None)."""
    if found["hurwitz"]:
        verdict = f"M is Hurwitz: {found['damping']}, zeta = {found['zeta']:.6g}, wn = {found['omega_n']:.6g} rad/s"
        if failed:
            return (f"FAIL: {verdict}; but the {' and '.join(failed)} condition"
                    + ("s fail" if len(failed) > 1 else " fails")), None
        if checked:
            return (f"OK: {verdict}; the {' and '.join(checked)} condition"
                    + ("s hold" if len(checked) > 1 else " holds")), None
        return f"OK: {verdict}", None
    unstable = found["unstable_eigenvalues"]
    offending = ("eigenvalues " if len(unstable) > 1 else "eigenvalue ") + _format_eigenvalues(list(unstable))
    return (f"NOT HURWITZ: {offending} with Re >= 0, so the error dynamics (11) are "
            f"not asymptotically stable (Hurwitz needs c1 > 0 and c2 > 0)"), f"M is not Hurwitz: {offending} with Re >= 0"


# ---------------------------------------------------------------- human output
def _g(x):
    return "-" if x is None else f"{x:.6g}"


def _format_eigenvalues(values):
    values = [complex(*v) if isinstance(v, tuple) else complex(v) for v in values]
    if len(values) == 2 and values[0].imag != 0.0 and values[0] == values[1].conjugate():
        return f"{_g(values[0].real)} +/- {_g(abs(values[0].imag))}j"
    return ", ".join(_g(v.real) if v.imag == 0.0 else f"{_g(v.real)}{v.imag:+.6g}j"
                     for v in values)


def format_table(result: StabilityResult, verdict: bool = True) -> str:
    """The table of ``psmc check``.

    Args:
        result: What `analyze` found.
        verdict: Begin with the one-line verdict (False: the command prints its overall verdict last).

    Returns:
        The verdict line, then the aligned rows of the numbers and conditions, then the notes.
    """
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
