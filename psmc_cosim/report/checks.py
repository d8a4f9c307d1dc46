"""The report's claims: each check(ctx) is a small function returning (Claim, Section). The
claims on the bounds of s and e1 are in bound_checks.py; evaluate runs a list of checks."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..analysis import metrics
from ..cosim import scenarios
from ..building.components import load
from . import coords
from .bound_checks import _bound_rows, bound_e1, robustness_check, sampled_bound_s, theorem_1_literal
from .bound_checks import e_bound_row, s_bound_rows  # noqa: F401 (importable from here as before the split)
from .common import CHANGED, FAILS, FORMULAS_TEX, HOLDS, Claim, Section, _e_max, _fmt, _fmt_complex, _param, _settling, _svg
from .faults import faults
from .measure import JUMP_WINDOW


def _jumps(o, quick):
    """(time, size) of the reference's jumps the Monitor saw (its first four)."""
    m = o.monitor
    return [(m[f"jump{j}_time"], m[f"jump{j}_size"]) for j in range(1, min(int(m.get("jumps", 0)), 4) + 1)]


@dataclass
class Context:
    """What a check reads: the outcomes ``res`` ({key: Outcome}), quick mode, and the plant spec
    with its component names (``spec`` None: the built-in underwater vehicle)."""
    res: dict
    quick: bool
    spec: object = None
    names: dict = field(default_factory=lambda: {"Plant": "Plant", "PSMC": "PSMC", "SMC": "SMC"})
    cache: dict = field(default_factory=dict)

    def memo(self, fn):
        """fn(self), computed once per report (checks share e.g. the bound rows)."""
        if fn not in self.cache:
            self.cache[fn] = fn(self)
        return self.cache[fn]

    def default(self, name):
        """The PSMC's default value of parameter ``name`` (the spec's [controller] table first)."""
        value = load(self.names["PSMC"]).variable(name).start
        return self.spec.controller.get(name, value) if self.spec is not None else value

    def gains(self, name):
        """The PSMC's ``name`` in effect per coordinate (`verdicts.gains.effective_gains`: the FMU's
        defaults, then the spec's gains): a list of n."""
        from ..plants.numeric import gain  # here: sympy stays out of the report's import
        from ..verdicts.gains import declared_defaults, effective_gains

        values = effective_gains(self.spec, declared_defaults(self.names), {})
        return [float(x) for x in gain(values, name, coords.n_of(self))]

    def b_hat(self, o, i=0):
        """sup |b̂| over the run's states: 1/m_hat for the built-in plant, else the spec's b̂(q, qd);
        for n > 1 coordinate i's sup Σ_j |B̂_ij| over the box of (q, q̇) the run visited (as the
        premise of verdicts/premises.py)."""
        if self.spec is None:
            return 1.0 / _param(o.run, self.quick, "controller.m_hat")
        if coords.n_of(self) > 1:
            from ..verdicts.premises import sup_b_hat

            return sup_b_hat(self.spec, {}, o.monitor, i=i)
        from ..plants import spec as plant_spec

        values = {sym: _param(o.run, self.quick, f"controller.{sym.name}") for sym in self.spec.values("model")}
        b = plant_spec.evaluate(self.spec.b_hat, values, o.col("plant.q"), o.col("plant.qd"))
        return float(np.max(np.abs(b)))


def _tex_g(x):
    """A number as LaTeX: 1e+05 -> 10^{5}, 2e-05 -> 2 \\cdot 10^{-5}, 200 -> 200."""
    text = f"{x:g}"
    if "e" not in text:
        return text
    mantissa, exp = text.split("e")
    power = f"10^{{{int(exp)}}}"
    return power if mantissa == "1" else f"{mantissa} \\cdot {power}"


def hurwitz_m(ctx):
    """M of (11) per coordinate (c1_i, c2_i); one text when every coordinate has the same gains."""
    from ..verdicts import surface

    pairs = list(zip(ctx.gains("c1"), ctx.gains("c2")))
    stabs = [surface.analyze(c1, c2) for c1, c2 in pairs]
    texts = [f"poles {', '.join(_fmt_complex(p) for p in s.eigenvalues)}; zeta = {_fmt(s.zeta)}" for s in stabs]
    if len(pairs) > 1 and len(set(pairs)) == 1:
        number = f"every coordinate (c1 = {pairs[0][0]:g}, c2 = {pairs[0][1]:g}): {texts[0]}"
    else:
        number = coords.listing(ctx, texts)
    return Claim("M of (11) is Hurwitz for c1, c2 > 0", "eq. (11)",
                 "python-control poles and damping of M for the paper's c1, c2", number,
                 HOLDS if all(s.hurwitz for s in stabs) else FAILS,
                 rf"python-control poles and damping $\zeta$ of $M$ for the {'paper' if ctx.spec is None else 'PSMC'}'s "
                 r"$c_1, c_2$"), None


def fig_2_3_tracking(ctx):
    sine, k1, t0 = ctx.res["sine"], ctx.res["sine_k1"], 1.0
    e_max, e_k1 = _e_max(sine), _e_max(k1)
    claim = Claim("PSMC tracks the sine closely (error too small to see)", "Figs. 2-3",
                  f"{metrics.FORMULAS['max_tracking_error']}, t0 = {t0} s",
                  f"{_fmt(e_max, 'm')} ({100 * e_max / 0.015:.2g} % of the amplitude); with k = 1: {_fmt(e_k1, 'm')}",
                  HOLDS if e_max < 0.01 * 0.015 else FAILS, FORMULAS_TEX["max_tracking_error"] + f", $t_0 = {t0}$ s")
    return claim, _tracking_section("Figs. 2-3: sinusoidal tracking", sine, k1, e_max, e_k1, ("Fig. 2: ", "Fig. 3: "))


def _tracking_section(title, sine, k1, e_max, e_k1, prefixes=("", "")):
    return Section(
        title, "the PSMC tracking error is small",
        _svg([sine.signal("q_d", "reference.q_d"), sine.signal("q (PSMC)", "plant.q")], "m",
             f"{prefixes[0]}position") +
        _svg([sine.signal("q - q_d, k = 1e5", "plant.q", "reference.q_d"),
              k1.signal("q - q_d, k = 1", "plant.q", "reference.q_d")], "m", f"{prefixes[1]}tracking error"),
        [("max |e1| after 1 s, k = 1e5", _fmt(e_max, "m")), ("max |e1| after 1 s, k = 1", _fmt(e_k1, "m")),
         ("ratio k = 1e5 / k = 1", _fmt(e_max / e_k1))])


def _proxy_vs_plant(o):
    """(verdict, number, C(p), C(q)) on run ``o``: holds when the proxy chatters more than ten times the plant."""
    if o.diverged_at is not None:
        return FAILS, f"diverged at t = {o.diverged_at:.3g} s", math.nan, math.nan
    ci_p, ci_q, e = o.monitor["chattering_p"], o.monitor["chattering_q"], _e_max(o)
    number = f"C(p) = {_fmt(ci_p, 'm/s')}, C(q) = {_fmt(ci_q, 'm/s')}, max |e1| = {_fmt(e, 'm')}"
    return HOLDS if ci_p > 10 * ci_q else FAILS, number, ci_p, ci_q


def _proxy_section(title, claim, o, k):
    verdict, number, ci_p, ci_q = _proxy_vs_plant(o)
    return Section(title, claim, _svg([o.signal("p (proxy)", "controller.p"), o.signal("q (plant)", "plant.q")],
                                      "m", f"k = {k:g}"),
                   [("chattering index of p", _fmt(ci_p, "m/s")), ("chattering index of q", _fmt(ci_q, "m/s"))])


def _chattering_check(ctx, key, claim, where, title):
    """Proxy vs plant chattering on run ``key``: the claim and its section."""
    o = ctx.res[key]
    verdict, number, _, _ = _proxy_vs_plant(o)
    k = _param(o.run, ctx.quick, "controller.k")
    return (Claim(claim, where, metrics.FORMULAS["chattering_index"] + f"; k = {k:g}", number, verdict,
                  FORMULAS_TEX["chattering_index"] + f"; $k = {_tex_g(k)}$"),
            _proxy_section(title, "p chatters, q does not", o, k))


def fig_4_chattering(ctx):
    return _chattering_check(ctx, "sine_large_k", "With an excessive k the proxy p chatters while q is almost unaffected",
                             "Fig. 4", "Fig. 4: proxy vs plant at large k")


def _after_jump(o, quick, jump):
    """(t_j, overshoot, settling time, width) after ``jump`` (t_j, dq_d) of run ``o``: the
    Monitor's, on every step of [t_j, t_j + 2 s) up to the next jump or the end of the run."""
    tj, _ = jump
    j = next(i for i, (t, _) in enumerate(_jumps(o, quick), start=1) if t == tj)
    return tj, o.monitor[f"jump{j}_overshoot"], o.monitor[f"jump{j}_settling"], min(JUMP_WINDOW, o.t[-1] - tj)


GAP_RUNS = (("gap_psmc", "PSMC"), ("gap_pid", "PID (P=5e4, I=50, D=100)"), ("gap_psmc_c2_200", "PSMC, c2 = 200"))


def fig_5_gap(ctx):
    rows, series, os_values = [], [], {}
    for key, label in GAP_RUNS:
        o = ctx.res[key]
        up = [j for j in _jumps(o, ctx.quick) if j[1] > 0]
        if not up:
            continue
        tj, ov, ts, width = _after_jump(o, ctx.quick, up[-1])
        os_values[key] = ov
        rows += [(f"{label}: overshoot after the jump at t = {tj:g} s", f"{ov:.3g} %"),
                 (f"{label}: 2 % settling time", _settling(ts, width))]
        series.append(o.signal(label, "plant.q"))
    if "gap_psmc" not in os_values:
        return None, None
    g = ctx.res["gap_psmc"]
    series.insert(0, g.signal("q_d (eq. 18)", "reference.q_d"))
    os_p, os_c2 = os_values["gap_psmc"], os_values.get("gap_psmc_c2_200", 99)
    claim = Claim("PSMC recovers from the jump of eq. (18) overdamped (no overshoot), PID overshoots",
                  "Fig. 5", metrics.FORMULAS["overshoot"],
                  f"PSMC {os_p:.3g} %, PID {os_values.get('gap_pid', math.nan):.3g} %, "
                  f"PSMC with c2 = 200: {os_values.get('gap_psmc_c2_200', math.nan):.3g} %",
                  HOLDS if os_p < 5 else (CHANGED if os_c2 < 5 else FAILS), FORMULAS_TEX["overshoot"])
    return claim, Section("Fig. 5: discontinuous reference, eq. (18)", "PSMC overdamped, PID overshoots",
                          _svg(series, "m", "eq. (18): q_d = 0 on the gap"), rows,
                          "The paper's c2 = 10 gives the surface a damping ratio of 0.05 (see the claims "
                          "table), so the recovery oscillates; c2 = 200 (zeta = 1, critically damped) "
                          "removes the overshoot.")


SQUARE_RUNS = (("square_psmc", "PSMC"), ("square_pid_large", "PID large gain"),
               ("square_pid_small", "PID small gain (P=500, I=0, D=100)"))


def _square(ctx):
    """{key: (overshoot, settling time, C(q))}, rows and series of the square-wave runs."""
    rows, series, sq = [], [], {}
    for key, label in SQUARE_RUNS:
        o = ctx.res[key]
        up = [j for j in _jumps(o, ctx.quick) if j[1] > 0]
        if not up:
            continue
        _, ov, ts, width = _after_jump(o, ctx.quick, up[0])
        ci = o.monitor["chattering_q"]
        sq[key] = (ov, ts, ci)
        rows += [(f"{label}: overshoot", f"{ov:.3g} %"), (f"{label}: 2 % settling time", _settling(ts, width)),
                 (f"{label}: chattering index of q", _fmt(ci, "m/s"))]
        series.append(o.signal(label, "plant.q"))
    return sq, rows, series


def fig_6_square_overshoot(ctx):
    sq, rows, series = ctx.memo(_square)
    if len(sq) != 3:
        return None, None
    o = ctx.res["square_psmc"]
    (ov_p, _, _), (ov_l, _, _) = sq["square_psmc"], sq["square_pid_large"]
    claim = Claim("On the 4 m square wave PSMC shows no chattering and less overshoot than PID (large gain)",
                  "Fig. 6", metrics.FORMULAS["overshoot"],
                  f"overshoot PSMC {ov_p:.3g} %, PID large {ov_l:.3g} %", HOLDS if ov_p < ov_l else FAILS,
                  FORMULAS_TEX["overshoot"])
    return claim, Section("Figs. 6-7: square wave, 4 m / 4 s", "PSMC vs PID, large and small gains",
                          _svg([o.signal("q_d", "reference.q_d")] + series, "m", "square wave tracking"), rows,
                          "The paper gives no small-gain PID; this one (P = 500, I = 0, D = 100) is "
                          "overdamped for the vehicle's mass range. 'Much longer' is taken as more than "
                          "twice the PSMC's settling time: how much longer depends on that choice of gains.")


def fig_7_square_settling(ctx):
    sq, _, _ = ctx.memo(_square)
    if len(sq) != 3:
        return None, None
    (_, ts_p, _), (ov_s, ts_s, _) = sq["square_psmc"], sq["square_pid_small"]
    return Claim("An overdamped (small gain) PID settles much later than PSMC", "Fig. 7",
                 metrics.FORMULAS["settling_time"],
                 f"settling PSMC {_fmt(ts_p, 's')}, PID small {_fmt(ts_s, 's')} (overshoot {ov_s:.3g} %)",
                 HOLDS if ts_s > 2 * ts_p else FAILS, FORMULAS_TEX["settling_time"]), None


def fig_8_9_control_chattering(ctx):
    smc, sine, k1 = ctx.res["sine_smc"], ctx.res["sine"], ctx.res["sine_k1"]
    ci_smc, ci_psmc, ci_k1 = (o.monitor["chattering_u"] for o in (smc, sine, k1))
    m_hat = load("PSMC").variable("m_hat").start
    claim = Claim("SMC's control signal chatters, PSMC's is chattering-free", "Figs. 8-9",
                  metrics.FORMULAS["chattering_index"] + " of u",
                  f"C(u): SMC {_fmt(ci_smc, 'N/s')}, PSMC k = 1e5 {_fmt(ci_psmc, 'N/s')}, PSMC k = 1 {_fmt(ci_k1, 'N/s')}"
                  f" (m_hat k h = {m_hat * 1e5 * 1e-5:.3g} N)",
                  HOLDS if ci_psmc < 0.01 * ci_smc else (CHANGED if ci_k1 < 0.01 * ci_smc else FAILS),
                  FORMULAS_TEX["chattering_index"] + " of $u$")
    return claim, Section("Figs. 8-9: control signals", "SMC chatters, PSMC does not",
                          _svg([smc.signal("u, SMC (c = 100, k = 1)", "controller.u"),
                                sine.signal("u, PSMC k = 1e5", "controller.u", until=smc.t[-1]),
                                k1.signal("u, PSMC k = 1", "controller.u")], "N", "control force u"),
                          [("chattering index of u, SMC", _fmt(ci_smc, "N/s")),
                           ("chattering index of u, PSMC k = 1e5", _fmt(ci_psmc, "N/s")),
                           ("chattering index of u, PSMC k = 1", _fmt(ci_k1, "N/s"))])


def proxy_mass_arbitrary(ctx):
    """max |q_i(m_p) - q_i(m_p = 1)| / max |q_i|, the largest over the coordinates i."""
    n, diffs = coords.n_of(ctx), []
    for key in ("sine_mp_small", "sine_mp_large"):
        o, ratios = ctx.res[key], []
        for i in range(n):
            q1, m = ctx.res["sine"].col(coords.name("plant.q", i, n)), len(o.t)
            ratios.append(float(np.max(np.abs(o.col(coords.name("plant.q", i, n)) - q1[:m])) / np.max(np.abs(q1[:m]))))
        diffs.append(max(ratios))
    return Claim("The proxy mass m_p can be set arbitrarily", "Section III, eq. (2)",
                 "max |q(m_p) - q(m_p = 1)| / max |q| for m_p = 1e-3 and 1e3" + (" (the largest over the coordinates)" if n > 1 else ""),
                 ", ".join(f"{d:.2g}" for d in diffs), HOLDS if max(diffs) < 1e-9 else FAILS,
                 r"$\max |q(m_p) - q(m_p = 1)| \,/\, \max |q|$ for $m_p = 10^{-3}$ and $10^{3}$"), None


def literal_vs_working_surface(ctx):
    lit, e_max, n = ctx.res["sine_literal"], _e_max(ctx.res["sine"]), coords.n_of(ctx)
    diverged = lit.diverged_at is not None
    tracks = _fmt(e_max, "m") if n == 1 else coords.listing(ctx, [
        _fmt(ctx.res["sine"].monitor[coords.name("max_error", i, n)], coords.unit(ctx, "q", i)) for i in range(n)])
    return Claim("eq. (8): de2/dt = e3 with e3 = fhat1 - fhat1(x1d, x2d, x3, x4)", "eq. (7)-(8)",
                 "co-simulation with surface = literal vs reference_acceleration",
                 (f"literal diverges at t = {lit.diverged_at:.3g} s" if diverged else "literal did not diverge")
                 + f"; e3 = fhat1 - qdd_d tracks to {tracks}", CHANGED if diverged else HOLDS,
                 r"co-simulation with surface = literal ($e_3 = \hat{f}_1 - \hat{f}_1(x_{1d}, x_{2d}, x_3, x_4)$) "
                 r"vs reference_acceleration ($e_3 = \hat{f}_1 - \ddot{q}_d$)"), None



def fault_check(ctx):
    if not all(r.key in ctx.res for r in scenarios.FAULT_RUNS):
        return None, None
    return faults(ctx.res, ctx.quick)


# The full report: the paper's claims, in the order of the claims table (with the generic checks
# that measure the paper's own statements: M Hurwitz, the bounds on s and e1).
PAPER_CHECKS = (hurwitz_m, fig_2_3_tracking, fig_4_chattering, fig_5_gap, fig_6_square_overshoot, fig_7_square_settling,
                fig_8_9_control_chattering, proxy_mass_arbitrary, literal_vs_working_surface, theorem_1_literal,
                sampled_bound_s, bound_e1, robustness_check, fault_check)
# What holds for any plant of class (1): the report of `psmc report --plant` (runs: scenarios.plant_report_runs).
# GENERIC_CHECKS (generic.py) adds the generic-only ones (tracking and proxy chattering per coordinate).


def evaluate(res, quick, checks=PAPER_CHECKS, ctx=None):
    """Claims, sections and the bound tables: every check's (claim, section), in order."""
    ctx = ctx or Context(res, quick)
    claims, sections = [], []
    for check in checks:
        claim, section = check(ctx)
        claims += [claim] if claim else []
        sections += [section] if section else []
    s_rows, e_rows = ctx.memo(_bound_rows)
    return claims, sections, s_rows, e_rows
