"""The claims and sections both reports make, the paper's (paper_claims.PAPER_CHECKS) and a
plant's (plant_claims.GENERIC_CHECKS): M of (11) Hurwitz, the literal surface against the working
one, the arbitrary proxy mass, and the tracking and proxy-versus-plant chattering sections. Each
check(ctx) returns (Claim, Section or None), as every check of the report."""
from __future__ import annotations

import math

import numpy as np

from ..analysis import metrics
from ..plants.symbols import wording
from . import coords
from .format import FORMULAS_TEX, fmt, fmt_complex, tex_g, time_plot
from .records import CHANGED, FAILS, HOLDS, Claim, Section, max_error, run_param


def hurwitz_m(ctx):
    """M of (11) per coordinate (c1_i, c2_i); one text when every coordinate has the same gains."""
    from ..verdicts import surface

    pairs = list(zip(ctx.gains("c1"), ctx.gains("c2")))
    stabs = [surface.analyze(c1, c2) for c1, c2 in pairs]
    texts = [f"poles {', '.join(fmt_complex(p) for p in s.eigenvalues)}; zeta = {fmt(s.zeta)}" for s in stabs]
    if len(pairs) > 1 and len(set(pairs)) == 1:
        number = f"every coordinate (c1 = {pairs[0][0]:g}, c2 = {pairs[0][1]:g}): {texts[0]}"
    else:
        number = coords.listing(ctx, texts)
    return Claim("M of (11) is Hurwitz for c1, c2 > 0", "eq. (11)",
                 "python-control poles and damping of M for the paper's c1, c2", number,
                 HOLDS if all(s.hurwitz for s in stabs) else FAILS,
                 rf"python-control poles and damping $\zeta$ of $M$ for the {'paper' if ctx.spec is None else 'PSMC'}'s "
                 r"$c_1, c_2$"), None


def tracking_section(title, sine, k1, e_max, e_k1, prefixes=("", "")):
    """The section of the sine's position and tracking error with k = 1e5 and k = 1 (one coordinate)."""
    return Section(
        title, "the PSMC tracking error is small",
        time_plot([sine.signal("q_d", "reference.q_d"), sine.signal("q (PSMC)", "plant.q")], "m",
                  f"{prefixes[0]}position") +
        time_plot([sine.signal("q - q_d, k = 1e5", "plant.q", "reference.q_d"),
                   k1.signal("q - q_d, k = 1", "plant.q", "reference.q_d")], "m", f"{prefixes[1]}tracking error"),
        [("max |e1| after 1 s, k = 1e5", fmt(e_max, "m")), ("max |e1| after 1 s, k = 1", fmt(e_k1, "m")),
         ("ratio k = 1e5 / k = 1", fmt(e_max / e_k1))])


def proxy_vs_plant(o):
    """(verdict, number, C(p), C(q)) on run ``o``: holds when the proxy chatters more than ten times the plant."""
    if o.diverged_at is not None:
        return FAILS, f"diverged at t = {o.diverged_at:.3g} s", math.nan, math.nan
    ci_p, ci_q, e = o.monitor["chattering_p"], o.monitor["chattering_q"], max_error(o)
    number = f"C(p) = {fmt(ci_p, 'm/s')}, C(q) = {fmt(ci_q, 'm/s')}, max |e1| = {fmt(e, 'm')}"
    return HOLDS if ci_p > 10 * ci_q else FAILS, number, ci_p, ci_q


def proxy_section(title, claim, o, k):
    """The section of the proxy p against the plant's q on run ``o`` (switching gain ``k``)."""
    verdict, number, ci_p, ci_q = proxy_vs_plant(o)
    return Section(title, claim, time_plot([o.signal("p (proxy)", "controller.p"), o.signal("q (plant)", "plant.q")],
                                           "m", f"k = {k:g}"),
                   [("chattering index of p", fmt(ci_p, "m/s")), ("chattering index of q", fmt(ci_q, "m/s"))])


def chattering_check(ctx, key, claim, where, title):
    """Proxy vs plant chattering on run ``key``: the claim and its section."""
    o = ctx.res[key]
    verdict, number, _, _ = proxy_vs_plant(o)
    k = run_param(o.run, ctx.quick, "controller.k")
    return (Claim(claim, where, metrics.FORMULAS["chattering_index"] + f"; k = {k:g}", number, verdict,
                  FORMULAS_TEX["chattering_index"] + f"; $k = {tex_g(k)}$"),
            proxy_section(title, "p chatters, q does not", o, k))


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
                 "max |q(m_p) - q(m_p = 1)| / max |q| for m_p = 1e-3 and 1e3" + (wording(n, "", " (the largest over the coordinates)")),
                 ", ".join(f"{d:.2g}" for d in diffs), HOLDS if max(diffs) < 1e-9 else FAILS,
                 r"$\max |q(m_p) - q(m_p = 1)| \,/\, \max |q|$ for $m_p = 10^{-3}$ and $10^{3}$"), None


def literal_vs_working_surface(ctx):
    lit, n = ctx.res["sine_literal"], coords.n_of(ctx)
    diverged = lit.diverged_at is not None
    tracks = coords.listing(ctx, [
        fmt(ctx.res["sine"].monitor[coords.name("max_error", i, n)], coords.unit(ctx, "q", i)) for i in range(n)])
    return Claim("eq. (8): de2/dt = e3 with e3 = fhat1 - fhat1(x1d, x2d, x3, x4)", "eq. (7)-(8)",
                 "co-simulation with surface = literal vs reference_acceleration",
                 (f"literal diverges at t = {lit.diverged_at:.3g} s" if diverged else "literal did not diverge")
                 + f"; e3 = fhat1 - qdd_d tracks to {tracks}", CHANGED if diverged else HOLDS,
                 r"co-simulation with surface = literal ($e_3 = \hat{f}_1 - \hat{f}_1(x_{1d}, x_{2d}, x_3, x_4)$) "
                 r"vs reference_acceleration ($e_3 = \hat{f}_1 - \ddot{q}_d$)"), None
