"""The paper's claims: each check(ctx) is a small function returning (Claim, Section), Figs. 2-9
and the faults here; the claims both reports make are in shared_claims.py, those on the bounds of
s and e1 in bound_claims.py. PAPER_CHECKS lists them in the order of the claims table."""
from __future__ import annotations

import math

from ..analysis import metrics
from ..cosim import scenarios
from ..building.components import load
from .bound_claims import bound_e1, robustness_check, sampled_bound_s, theorem_1_literal
from .faults import faults
from .format import FORMULAS_TEX, fmt, fmt_settling, time_plot
from .measure import JUMP_WINDOW
from .records import CHANGED, FAILS, HOLDS, Claim, Section, max_error
from .shared_claims import chattering_check, hurwitz_m, literal_vs_working_surface, proxy_mass_arbitrary, tracking_section


def _jumps(o, quick):
    """(time, size) of the reference's jumps the Monitor saw (its first four)."""
    m = o.monitor
    return [(m[f"jump{j}_time"], m[f"jump{j}_size"]) for j in range(1, min(int(m.get("jumps", 0)), 4) + 1)]


def fig_2_3_tracking(ctx):
    sine, k1, t0 = ctx.res["sine"], ctx.res["sine_k1"], 1.0
    e_max, e_k1 = max_error(sine), max_error(k1)
    claim = Claim("PSMC tracks the sine closely (error too small to see)", "Figs. 2-3",
                  f"{metrics.FORMULAS['max_tracking_error']}, t0 = {t0} s",
                  f"{fmt(e_max, 'm')} ({100 * e_max / 0.015:.2g} % of the amplitude); with k = 1: {fmt(e_k1, 'm')}",
                  HOLDS if e_max < 0.01 * 0.015 else FAILS, FORMULAS_TEX["max_tracking_error"] + f", $t_0 = {t0}$ s")
    return claim, tracking_section("Figs. 2-3: sinusoidal tracking", sine, k1, e_max, e_k1, ("Fig. 2: ", "Fig. 3: "))


def fig_4_chattering(ctx):
    return chattering_check(ctx, "sine_large_k", "With an excessive k the proxy p chatters while q is almost unaffected",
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
                 (f"{label}: 2 % settling time", fmt_settling(ts, width))]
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
                          time_plot(series, "m", "eq. (18): q_d = 0 on the gap"), rows,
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
        rows += [(f"{label}: overshoot", f"{ov:.3g} %"), (f"{label}: 2 % settling time", fmt_settling(ts, width)),
                 (f"{label}: chattering index of q", fmt(ci, "m/s"))]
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
                          time_plot([o.signal("q_d", "reference.q_d")] + series, "m", "square wave tracking"), rows,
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
                 f"settling PSMC {fmt(ts_p, 's')}, PID small {fmt(ts_s, 's')} (overshoot {ov_s:.3g} %)",
                 HOLDS if ts_s > 2 * ts_p else FAILS, FORMULAS_TEX["settling_time"]), None


def fig_8_9_control_chattering(ctx):
    smc, sine, k1 = ctx.res["sine_smc"], ctx.res["sine"], ctx.res["sine_k1"]
    ci_smc, ci_psmc, ci_k1 = (o.monitor["chattering_u"] for o in (smc, sine, k1))
    m_hat = load("PSMC").variable("m_hat").start
    claim = Claim("SMC's control signal chatters, PSMC's is chattering-free", "Figs. 8-9",
                  metrics.FORMULAS["chattering_index"] + " of u",
                  f"C(u): SMC {fmt(ci_smc, 'N/s')}, PSMC k = 1e5 {fmt(ci_psmc, 'N/s')}, PSMC k = 1 {fmt(ci_k1, 'N/s')}"
                  f" (m_hat k h = {m_hat * 1e5 * 1e-5:.3g} N)",
                  HOLDS if ci_psmc < 0.01 * ci_smc else (CHANGED if ci_k1 < 0.01 * ci_smc else FAILS),
                  FORMULAS_TEX["chattering_index"] + " of $u$")
    return claim, Section("Figs. 8-9: control signals", "SMC chatters, PSMC does not",
                          time_plot([smc.signal("u, SMC (c = 100, k = 1)", "controller.u"),
                                     sine.signal("u, PSMC k = 1e5", "controller.u", until=smc.t[-1]),
                                     k1.signal("u, PSMC k = 1", "controller.u")], "N", "control force u"),
                          [("chattering index of u, SMC", fmt(ci_smc, "N/s")),
                           ("chattering index of u, PSMC k = 1e5", fmt(ci_psmc, "N/s")),
                           ("chattering index of u, PSMC k = 1", fmt(ci_k1, "N/s"))])


def fault_check(ctx):
    if not all(r.key in ctx.res for r in scenarios.FAULT_RUNS):
        return None, None
    return faults(ctx.res, ctx.quick)


# The full report: the paper's claims, in the order of the claims table (with the generic checks
# that measure the paper's own statements: M Hurwitz, the bounds on s and e1).
PAPER_CHECKS = (hurwitz_m, fig_2_3_tracking, fig_4_chattering, fig_5_gap, fig_6_square_overshoot, fig_7_square_settling,
                fig_8_9_control_chattering, proxy_mass_arbitrary, literal_vs_working_surface, theorem_1_literal,
                sampled_bound_s, bound_e1, robustness_check, fault_check)
# A plant's report (`psmc report --plant`) checks plant_claims.GENERIC_CHECKS instead.
