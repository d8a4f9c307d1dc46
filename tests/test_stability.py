"""psmc_cosim.analysis.stability and verdicts.surface.analyze against closed forms of the second-order error dynamics (11).

Every expected number is derived here from the formulas for σ² + c2σ + c1, independently
of the python-control computation in the library.
"""
import json
import math
import re
import time

import numpy as np
import pytest
from scipy.optimize import brentq

from psmc_cosim.analysis import conditions, stability
from psmc_cosim.errors import ParameterError
from psmc_cosim.verdicts import surface

PAPER = (1e4, 10.0)           # the paper's surface gains
M_HAT = math.sqrt(5.0)


# ---------------------------------------------------------------- closed forms
def wn_zeta(c1, c2):
    return math.sqrt(c1), c2 / (2.0 * math.sqrt(c1))


def l1_e1_exact(c1, c2):
    """‖g‖₁: 1/c1 when g >= 0 (ζ >= 1); coth(πζ/(2√(1-ζ²)))/c1 for ζ < 1."""
    _, z = wn_zeta(c1, c2)
    if z >= 1.0:
        return 1.0 / c1
    return 1.0 / math.tanh(math.pi * z / (2.0 * math.sqrt(1.0 - z * z))) / c1


def l1_e2_exact(c1, c2):
    """‖ġ‖₁ = total variation of g = 2 Σ |extrema of g|."""
    wn, z = wn_zeta(c1, c2)
    if z < 1.0:
        r = math.sqrt(1.0 - z * z)
        q = math.exp(-math.pi * z / r)
        return 2.0 * math.exp(-z * math.acos(z) / r) / (wn * (1.0 - q))
    if z == 1.0:
        return 2.0 / (math.e * wn)
    root = math.sqrt(z * z - 1.0)
    p1, p2 = -wn * (z - root), -wn * (z + root)        # slow, fast
    t_peak = math.log(p2 / p1) / (p1 - p2)
    return 2.0 * (math.exp(p1 * t_peak) - math.exp(p2 * t_peak)) / (p1 - p2)


def hinf_exact(c1, c2):
    _, z = wn_zeta(c1, c2)
    if z < 1.0 / math.sqrt(2.0):
        return 1.0 / (c2 * math.sqrt(c1 - c2 * c2 / 4.0))
    return 1.0 / c1


def lyap_exact(c1, c2):
    p11 = (c2 ** 2 + c1 + c1 ** 2) / (2 * c1 * c2)
    p12 = 1.0 / (2 * c1)
    p22 = (1 + c1) / (2 * c1 * c2)
    return np.array([[p11, p12], [p12, p22]])


def char_roots(c1, c2):
    return np.roots([1.0, c2, c1])


# ---------------------------------------------------------------- analytic cases
def test_c1_4_c2_2_gives_wn_2_zeta_half():
    r = surface.analyze(4.0, 2.0)
    assert r.hurwitz and r.ok
    assert r.omega_n == pytest.approx(2.0, rel=1e-12)
    assert r.zeta == pytest.approx(0.5, rel=1e-12)
    assert r.damping == "underdamped"
    eig = sorted(r.eigenvalues, key=lambda p: p[1])
    assert eig[0] == pytest.approx((-1.0, -math.sqrt(3.0)), rel=1e-12)
    assert eig[1] == pytest.approx((-1.0, math.sqrt(3.0)), rel=1e-12)


def test_paper_gains_are_hurwitz_with_zeta_005():
    r = surface.analyze(*PAPER)
    assert r.hurwitz and r.ok and r.verdict.startswith("OK")
    assert r.zeta == pytest.approx(0.05, rel=1e-12)
    assert r.omega_n == pytest.approx(100.0, rel=1e-12)
    assert all(re < 0 for re, _ in r.eigenvalues)
    assert r.unstable_eigenvalues == ()


@pytest.mark.parametrize("c1, c2", [(4.0, 2.0), PAPER, (1e4, 200.0), (2.5, 0.3), (1.0, 7.0),
                                    (1e6, 50.0), (-1.0, 2.0), (4.0, -1.0), (-3.0, -0.5)])
def test_lyapunov_matches_closed_form(c1, c2):
    exact = lyap_exact(c1, c2)
    p = stability.lyapunov_matrix(c1, c2)
    scale = np.max(np.abs(exact))
    assert np.allclose(p, exact, rtol=1e-10, atol=1e-10 * scale)
    m = np.array([[0.0, 1.0], [-c1, -c2]])
    # the sign convention: Mᵀ P + P M = -I (not M P + P Mᵀ)
    assert np.allclose(m.T @ p + p @ m, -np.eye(2), atol=1e-9 * max(1.0, scale))
    r = surface.analyze(c1, c2)
    assert r.lyapunov_residual < 1e-9 * max(1.0, scale)
    assert r.lyapunov_eigenvalues == pytest.approx(sorted(np.linalg.eigvalsh(exact)),
                                                   rel=1e-9, abs=1e-9 * scale)
    # Lyapunov's theorem: P > 0 exactly when M is Hurwitz
    assert r.lyapunov_positive_definite == (c1 > 0 and c2 > 0)


@pytest.mark.parametrize("c1, c2", [(4.0, 0.0), (0.0, 3.0), (0.0, 0.0)])
def test_lyapunov_not_unique_on_the_axis(c1, c2):
    assert stability.lyapunov_matrix(c1, c2) is None
    r = surface.analyze(c1, c2)
    assert r.lyapunov_P is None and r.lyapunov_positive_definite is None


@pytest.mark.parametrize("c1", [1.0, 4.0, 1e4, 2.5e7])
def test_critically_damped_l1_norm_is_one_over_c1(c1):
    c2 = 2.0 * math.sqrt(c1)
    r = surface.analyze(c1, c2)
    assert r.damping == "critically damped"
    assert r.l1_norm_e1 == pytest.approx(1.0 / c1, rel=1e-6)
    assert stability.impulse_l1_norm(c1, c2) == pytest.approx(1.0 / c1, rel=1e-6)
    assert r.l1_norm_e2 == pytest.approx(2.0 / (math.e * math.sqrt(c1)), rel=1e-6)


@pytest.mark.parametrize("c1, c2", [(1e4, 300.0), (1.0, 50.0), (1e4, 2e4), (9.0, 6.5)])
def test_overdamped_l1_norms(c1, c2):
    assert surface.analyze(c1, c2).damping == "overdamped"
    assert stability.impulse_l1_norm(c1, c2, "e1") == pytest.approx(1.0 / c1, rel=1e-6)
    assert stability.impulse_l1_norm(c1, c2, "e2") == pytest.approx(l1_e2_exact(c1, c2), rel=1e-6)


@pytest.mark.parametrize("c1, c2", [PAPER, (4.0, 2.0), (1e4, 1.0), (1.0, 1.9), (1e4, 0.05),
                                    (25.0, 0.001)])
def test_underdamped_l1_norms(c1, c2):
    assert stability.impulse_l1_norm(c1, c2, "e1") == pytest.approx(l1_e1_exact(c1, c2), rel=1e-6)
    assert stability.impulse_l1_norm(c1, c2, "e2") == pytest.approx(l1_e2_exact(c1, c2), rel=1e-6)


@pytest.mark.parametrize("c1, c2", [PAPER, (4.0, 2.0), (1e4, 200.0), (1e4, 100.0), (1.0, 1.0),
                                    (1e4, 141.0), (1e4, 142.0)])
def test_hinf_norm_closed_form_and_below_l1(c1, c2):
    h = stability.hinf_norm(c1, c2)
    assert h == pytest.approx(hinf_exact(c1, c2), rel=1e-6)
    assert h <= stability.impulse_l1_norm(c1, c2) * (1 + 1e-6)     # ‖G‖∞ <= ‖g‖₁


@pytest.mark.parametrize("c1, c2", [PAPER, (4.0, 2.0), (1e4, 100.0), (1.0, 0.2)])
def test_overshoot_and_settling_time_underdamped(c1, c2):
    wn, z = wn_zeta(c1, c2)
    r = surface.analyze(c1, c2)
    assert r.overshoot_percent == pytest.approx(
        100 * math.exp(-math.pi * z / math.sqrt(1 - z * z)), rel=1e-3)
    # |y/y∞ - 1| has its extrema e^{-σ t_k} at t_k = kπ/ω_d under the envelope
    # e^{-σt}/√(1-ζ²), so the last exit from the 2 % band lies between these two times.
    sigma, wd = z * wn, wn * math.sqrt(1 - z * z)
    assert math.log(50.0) / sigma - math.pi / wd <= r.settling_time
    assert r.settling_time <= math.log(50.0 / math.sqrt(1 - z * z)) / sigma * (1 + 1e-6)


def test_settling_time_critically_damped():
    c1, c2 = 1e4, 200.0
    x = brentq(lambda x: (1 + x) * math.exp(-x) - 0.02, 1.0, 20.0)  # y/y∞ = 1 - (1+x)e^-x
    r = surface.analyze(c1, c2)
    assert r.settling_time == pytest.approx(x / math.sqrt(c1), rel=2e-3)   # grid 1/(100 ωn)
    assert r.overshoot_percent == pytest.approx(0.0, abs=1e-9)


# ---------------------------------------------------------------- not Hurwitz
@pytest.mark.parametrize("c1, c2", [(-1.0, 2.0), (0.0, 3.0), (4.0, 0.0), (4.0, -1.0),
                                    (-4.0, -1.0), (-1e4, 10.0), (1e4, -10.0), (0.0, 0.0)])
def test_non_hurwitz_reported_with_offending_eigenvalue(c1, c2):
    r = surface.analyze(c1, c2, kappa=1.0)
    assert not r.hurwitz and not r.ok
    assert r.verdict.startswith("NOT HURWITZ")
    roots = char_roots(c1, c2)
    bad = sorted((v.real, v.imag) for v in roots if v.real >= -1e-12)
    assert bad, "test case must have a root in the closed right half plane"
    got = sorted(r.unstable_eigenvalues)
    assert len(got) == len(bad)
    for (re_got, im_got), (re_bad, im_bad) in zip(got, bad):
        assert re_got == pytest.approx(re_bad, abs=1e-9 * max(1.0, abs(c1), abs(c2)))
        assert im_got == pytest.approx(im_bad, abs=1e-9 * max(1.0, abs(c1), abs(c2)))
    assert all(re >= 0.0 for re, _ in r.unstable_eigenvalues)
    # quantities that do not exist are None, not garbage
    for name in ("l1_norm_e1", "l1_norm_e2", "hinf_norm", "bound_e1", "bound_e2",
                 "settling_time", "overshoot_percent"):
        assert getattr(r, name) is None, name
    assert stability.impulse_l1_norm(c1, c2) is None
    assert stability.ultimate_bounds(c1, c2, 1.0) is None
    assert r.warnings[0].startswith("M is not Hurwitz")


def test_negative_c1_names_the_positive_eigenvalue():
    c1, c2 = -1.0, 2.0
    r = surface.analyze(c1, c2)
    positive = (-c2 + math.sqrt(c2 * c2 - 4 * c1)) / 2          # √2 - 1
    assert r.unstable_eigenvalues == (pytest.approx((positive, 0.0)),)
    assert f"{positive:.6g}" in r.verdict


# ---------------------------------------------------------------- bounds
def test_ultimate_bounds_scale_with_kappa_and_are_cached():
    c1, c2 = PAPER
    b1, b2 = stability.ultimate_bounds(c1, c2, 2.5)
    assert b1 == pytest.approx(2.5 * l1_e1_exact(c1, c2), rel=1e-6)
    assert b2 == pytest.approx(2.5 * l1_e2_exact(c1, c2), rel=1e-6)
    assert stability.ultimate_bounds(c1, c2, 0.0) == (0.0, 0.0)
    r = surface.analyze(c1, c2, kappa=2.5)
    assert (r.bound_e1, r.bound_e2) == (b1, b2)
    start = time.perf_counter()
    for i in range(2000):
        stability.ultimate_bounds(c1, c2, 0.001 * i)
    assert time.perf_counter() - start < 1.0


# ---------------------------------------------------------------- reaching / sampling
def test_reaching_condition_factor_at_x2_zero():
    c2, D = 10.0, 1.0
    factor = abs(c2 - D / M_HAT)
    ok = surface.analyze(*PAPER, k=1e5, D=D, dmax=10.0)
    assert ok.ok and ok.reaching.holds
    assert ok.reaching.factor == pytest.approx(factor, rel=1e-12)
    assert ok.reaching.required_k == pytest.approx(10.0 * factor, rel=1e-12)
    assert ok.reaching.worst_case_speed == pytest.approx(c2 * M_HAT - D, rel=1e-12)

    bad = surface.analyze(*PAPER, k=1.0, lam=2.0, D=D, dmax=10.0)
    assert bad.hurwitz and not bad.ok and not bad.reaching.holds
    assert bad.verdict.startswith("FAIL") and "reaching" in bad.verdict
    assert any("reaching condition fails" in w for w in bad.warnings)
    assert bad.reaching.s_bound == pytest.approx((10.0 * factor - 1.0) / 2.0, rel=1e-12)
    # k just above / below the threshold
    assert conditions.reaching_condition(c2, 10 * factor * 1.001, D, 10.0).holds
    assert not conditions.reaching_condition(c2, 10 * factor * 0.999, D, 10.0).holds


def test_reaching_condition_m_hat_and_non_conservative_note():
    r = surface.analyze(*PAPER, k=1.0, D=30.0, dmax=0.01, m_hat=2.0)
    assert r.reaching.factor == pytest.approx(abs(10.0 - 30.0 / 2.0), rel=1e-12)
    assert r.reaching.worst_case_speed is None          # c2 < D/m̂
    assert any("not an upper bound" in n for n in r.notes)


def test_sampling_condition_paper_step_fails():
    r = surface.analyze(*PAPER, P=1e4, D=1.0, step=1e-3)
    assert not r.ok and not r.sampling.holds
    assert r.sampling.limit == pytest.approx(1e-4, rel=1e-12)
    assert r.sampling.ratio == pytest.approx(10.0, rel=1e-12)
    assert "sampling" in r.verdict
    good = surface.analyze(*PAPER, P=1e4, D=1.0, step=5e-5)
    assert good.ok and good.sampling.holds


def test_both_conditions_fail_and_hold():
    both = surface.analyze(*PAPER, k=1.0, D=1.0, dmax=10.0, P=1e4, step=1e-3)
    assert not both.ok and len(both.warnings) == 2 and "conditions fail" in both.verdict
    fine = surface.analyze(*PAPER, k=1e5, D=1.0, dmax=10.0, P=1e4, step=5e-5)
    assert fine.ok and "conditions hold" in fine.verdict


def test_partial_controller_figures_are_noted_not_checked():
    r = surface.analyze(*PAPER, k=1e5, step=1e-3)
    assert r.ok and r.reaching is None and r.sampling is None
    assert any("reaching condition not checked" in n for n in r.notes)
    assert any("sampling condition not checked" in n for n in r.notes)


# ---------------------------------------------------------------- validation
@pytest.mark.parametrize("kwargs, name", [
    (dict(c1=math.nan, c2=1.0), "c1"), (dict(c1=1.0, c2=math.inf), "c2"),
    (dict(c1="abc", c2=1.0), "c1"), (dict(c1=True, c2=1.0), "c1"),
    (dict(c1=1.0, c2=1.0, kappa=-1.0), "kappa"), (dict(c1=1.0, c2=1.0, kappa=math.nan), "kappa"),
    (dict(c1=1.0, c2=1.0, k=0.0), "k"), (dict(c1=1.0, c2=1.0, k=-1.0), "k"),
    (dict(c1=1.0, c2=1.0, lam=math.nan), "lambda"), (dict(c1=1.0, c2=1.0, P=0.0), "P"),
    (dict(c1=1.0, c2=1.0, D=-1.0), "D"), (dict(c1=1.0, c2=1.0, step=math.inf), "step"),
    (dict(c1=1.0, c2=1.0, dmax=-1e-3), "dmax"), (dict(c1=1.0, c2=1.0, m_hat=0.0), "m_hat"),
    (dict(c1=1e13, c2=1.0), "c1"), (dict(c1=1.0, c2=1e-9), "zeta"),
])
def test_bad_parameters_raise_parameter_error(kwargs, name):
    with pytest.raises(ParameterError) as err:
        surface.analyze(**kwargs)
    message = str(err.value)
    assert name in message and "\n" not in message
    assert ("finite number" in message) or ("supported" in message)


def test_nan_message_format():
    with pytest.raises(ParameterError, match=r"^c1 must be a finite number, got nan$"):
        surface.analyze(math.nan, 1.0)
    with pytest.raises(ParameterError, match=r"^k must be a finite number > 0, got -1.0$"):
        surface.analyze(1.0, 1.0, k=-1)


def test_zero_kappa_and_dmax_allowed():
    r = surface.analyze(*PAPER, kappa=0.0, k=1.0, D=1.0, dmax=0.0)
    assert r.bound_e1 == 0.0 and r.reaching.holds


# ---------------------------------------------------------------- output
def test_to_dict_is_strict_json_with_eigenvalue_pairs():
    r = surface.analyze(*PAPER, kappa=1.0, k=1e5, lam=1.0, P=1e4, D=1.0, step=1e-3, dmax=10.0)
    data = json.loads(json.dumps(r.to_dict(), allow_nan=False))
    assert data["hurwitz"] is True and data["ok"] is False
    assert data["zeta"] == pytest.approx(0.05)
    pairs = sorted(map(tuple, data["eigenvalues"]))
    expected = sorted((v.real, v.imag) for v in char_roots(*PAPER))
    assert all(len(pair) == 2 for pair in pairs)
    np.testing.assert_allclose(np.array(pairs), np.array(expected), rtol=1e-12)
    assert data["sampling"]["holds"] is False and data["reaching"]["holds"] is True
    bad = json.loads(json.dumps(surface.analyze(-1.0, 2.0, kappa=1.0).to_dict(),
                                allow_nan=False))
    assert bad["l1_norm_e1"] is None and bad["bound_e1"] is None


def test_format_table_verdict_first_and_aligned():
    r = surface.analyze(*PAPER, kappa=1.0)
    lines = surface.format_table(r).splitlines()
    assert lines[0] == r.verdict
    rows = [line for line in lines[1:] if not line.lstrip().startswith("note:")]
    assert len(rows) >= 12
    columns = {re.match(r"^  \S.*?\s{2,}(?=\S)", line).end() for line in rows}
    assert len(columns) == 1, "value column must be aligned"
    text = "\n".join(lines)
    assert "0.05" in text and "positive definite" in text
