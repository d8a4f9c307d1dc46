"""The checks of ``psmc report --plant`` that the paper's report does not have, per coordinate.

An n-DOF plant gets one claim row per check (the claims table stays readable for six joints):
its number is the largest over the coordinates with each coordinate's value in the text, its
verdict holds when it holds for every coordinate; each section plots every coordinate, titled
by its name from spec.coordinates. For n = 1 every text, number and plot is the scalar one.
"""
from __future__ import annotations

import math

from ..analysis import metrics
from ..cosim import scenarios
from ..plants.symbols import wording
from . import coords
from .bound_claims import bound_e1, sampled_bound_s
from .format import FORMULAS_TEX, fmt, tex_g, time_plot
from .plotted import STEADY
from .records import FAILS, HOLDS, Claim, Section
from .shared_claims import hurwitz_m, literal_vs_working_surface, proxy_mass_arbitrary, proxy_vs_plant

CHATTERS = "The proxy p chatters while q does not (C(p) > 10 C(q))"
T0 = 1.0   # [s]: max |e1| is measured from t0 on (the Monitor's t0 = min(1 s, half the run))


def _per_coordinate(o, base, n):
    """[coordinate i's Monitor number ``base``] for i = 1..n."""
    return [o.monitor[coords.name(base, i, n)] for i in range(n)]


def tracking(ctx):
    """max |e1_i| after t0 on the sine below 1 % of coordinate i's amplitude, for every i (one
    coordinate: the paper report's texts and section)."""
    sine, k1, n = ctx.res["sine"], ctx.res["sine_k1"], coords.n_of(ctx)
    e, e1 = _per_coordinate(sine, "max_error", n), _per_coordinate(k1, "max_error", n)
    amp = [abs(coords.param(sine.run, ctx.quick, "reference.amplitude", i)) for i in range(n)]
    worst = max(range(n), key=lambda i: e[i] / amp[i])
    number = wording(n, f"{fmt(e[0], 'm')} ({100 * e[0] / amp[0]:.2g} % of the amplitude {amp[0]:g}); with k = 1: {fmt(e1[0], 'm')}",
                     f"largest {100 * e[worst] / amp[worst]:.2g} % of the amplitude ({coords.label(ctx, worst)}): "
                     + coords.listing(ctx, [f"{fmt(e[i], coords.unit(ctx, 'q', i))} ({100 * e[i] / amp[i]:.2g} % of "
                                            f"{amp[i]:g}), k = 1: {fmt(e1[i], coords.unit(ctx, 'q', i))}"
                                            for i in range(n)]))
    section = _tracking_sections(ctx, sine, k1, e, e1)
    claim = Claim("PSMC tracks the sine: max |e1| below 1 % of the amplitude", "eqs. (11)-(12)",
                  f"{metrics.FORMULAS['max_tracking_error']}, t0 = {T0} s" + wording(n, "", ", each coordinate"),
                  number, HOLDS if all(e[i] < 0.01 * amp[i] for i in range(n)) else FAILS,
                  FORMULAS_TEX["max_tracking_error"] + f", $t_0 = {T0}$ s")
    return claim, section


def _tracking_sections(ctx, sine, k1, e, e1):
    """Position and tracking error of every coordinate, and its numbers (one coordinate: the paper
    report's section, `shared_claims.tracking_section`, its gain named k = 1e5 as there)."""
    n, svgs, rows = coords.n_of(ctx), [], []
    for i in range(n):
        q, qd, unit = coords.name("plant.q", i, n), coords.name("reference.q_d", i, n), coords.unit(ctx, "q", i)
        svgs.append(time_plot([sine.signal("q_d", qd), sine.signal("q (PSMC)", q)], unit, coords.titled(ctx, i, "position")))
        k = wording(n, "k = 1e5", f"k = {coords.param(sine.run, ctx.quick, 'controller.k', i):.4g}")
        svgs.append(time_plot([sine.signal(f"q - q_d, {k}", q, qd), k1.signal("q - q_d, k = 1", q, qd)], unit,
                              coords.titled(ctx, i, "tracking error")))
        at = coords.prefix(ctx, i)
        rows += [(f"{at}max |e1| after 1 s, {k}", fmt(e[i], unit)),
                 (f"{at}max |e1| after 1 s, k = 1", fmt(e1[i], unit)),
                 (f"{at}ratio {k} / k = 1", fmt(e[i] / e1[i]))]
    return Section("Sinusoidal tracking", "the PSMC tracking error is small" + wording(n, "", " on every coordinate"),
                   "".join(svgs), rows)


REFERENCE_SHARE = 0.1
"""The chattering claim measures with q_d removed (`stretch_chattering`) when, on some coordinate, the
reference's own index C(q_d) over the Monitor's window is at least this share of the Monitor's C(q)
(the UR5 at 1 ms: 2.5e-3 of 2.5e-3); below it (arm2 at 1e-5 s: 1e-8 of 1.8e-6) the Monitor's C(p), C(q)
over the run measure the switching, not the reference, and stand."""


def stretch_chattering(o, n):
    r"""The chattering indices with the reference removed, $C(p_i - q_{d,i})$ and $C(q_i - q_{d,i})$, and
    $C(q_{d,i})$ itself, on the run's every-step steady stretch, with the Monitor's window $W$ (the
    same number of steps of $h$ as at the paper's step). A moving average over $W$ leaves of a sine
    $A \sin 2\pi f t$ the residual index $4 A f\,(1 - \mathrm{sinc}(\pi f W))$: at $h = 1$ ms ($W = 0.1$ s) and
    a 2 s sine of 0.3 rad that is 2.5e-3 rad/s, above the proxy's switching, so $C(p)$ and $C(q)$ of the
    signals themselves compare the reference with itself; $q_d$ is smooth and common to both, and
    removing it leaves what switches.

    Returns:
        ([(C(p - q_d), C(q - q_d), C(q_d)) per coordinate], (t_first, t_last), W), or None when the run
        has no such stretch (or one shorter than W).
    """
    from .measure import CHATTER_WINDOW

    frame = next((w for label, w in o.windows if STEADY in label), None)
    cols = [tuple(coords.name(b, i, n) for b in ("controller.p", "plant.q", "reference.q_d")) for i in range(n)]
    if frame is None or not o.step or any(c not in frame for cs in cols for c in cs):
        return None
    t, window = frame.index.to_numpy(), CHATTER_WINDOW * o.step / scenarios.PAPER_STEP
    try:
        out = [tuple(metrics.chattering_index(t, x, window) for x in (frame[p] - frame[qd], frame[q] - frame[qd], frame[qd]))
               for p, q, qd in cols]
    except ValueError:   # the stretch is shorter than the window
        return None
    return out, (float(t[0]), float(t[-1])), window


def _span(xs, unit):
    """'a UNIT' of equal numbers, else 'min-max UNIT'."""
    return f"{fmt(xs[0]) if len(set(xs)) == 1 else f'{fmt(min(xs))}-{fmt(max(xs))}'} {unit}".rstrip()


def chattering_verdict(ctx, o, n, units):
    """(verdict, number, stretch) of the chattering claim on run ``o`` (not diverged): on the stretch
    with q_d removed when the run has one and the reference's own index is not negligible there
    (`REFERENCE_SHARE`), else the Monitor's C(p), C(q) over the run."""
    ci_p, ci_q = _per_coordinate(o, "chattering_p", n), _per_coordinate(o, "chattering_q", n)
    stretch = stretch_chattering(o, n)
    if stretch is not None and not any(stretch[0][i][2] >= REFERENCE_SHARE * ci_q[i] for i in range(n)):
        stretch = None      # the reference's own index is negligible in the Monitor's C(q): its numbers stand
    if stretch is None:
        e1 = wording(n, f", max |e1| = {fmt(o.monitor.get(coords.name('max_error', 0, n), math.nan), 'm')}", "")
        return (HOLDS if all(ci_p[i] > 10 * ci_q[i] for i in range(n)) else FAILS,
                coords.listing(ctx, [f"C(p) = {fmt(ci_p[i], units[i])}, C(q) = {fmt(ci_q[i], units[i])}{e1}" for i in range(n)]),
                None)
    c, (t0, t1), window = stretch
    number = coords.listing(ctx, [f"C(p - q_d) = {fmt(c[i][0], units[i])}, C(q - q_d) = {fmt(c[i][1], units[i])}"
                                  for i in range(n)])
    unit = units[0] if len(set(units)) == 1 else ""
    number += (f"; q_d removed, every step of t = {t0:g}-{t1:g} s, W = {window:.3g} s: C(q_d) alone is "
               f"{_span([x[2] for x in c], unit)} there, so the Monitor's C(p) = {_span(ci_p, unit)} and "
               f"C(q) = {_span(ci_q, unit)} over the run measure the reference, which a moving average over W does not remove")
    return HOLDS if all(x[0] > 10 * x[1] for x in c) else FAILS, number, c


def proxy_vs_plant_chattering(ctx):
    """On the sine with the paper's k, the proxy takes the switching, the plant does not:
    C(p_i - q_d,i) > 10 C(q_i - q_d,i) on every coordinate i on the run's every-step stretch
    (`stretch_chattering`; without one, C(p_i) > 10 C(q_i) by the Monitor over the run), with each
    coordinate's plot (one coordinate: the texts of the paper report's check,
    `shared_claims.chattering_check`, whose number adds max |e1|). A run that diverged has no
    chattering to compare: the claim fails (and, of several coordinates, has no section)."""
    o, n = ctx.res["sine"], coords.n_of(ctx)
    k = coords.param(o.run, ctx.quick, "controller.k", 0)
    u = [coords.unit(ctx, "qd", i, "m/s") for i in range(n)]
    stretch = None
    if o.diverged_at is not None:   # no chattering to compare
        verdict, number, *_ = proxy_vs_plant(o)
        ci_p = ci_q = [math.nan] * n
    else:
        ci_p, ci_q = _per_coordinate(o, "chattering_p", n), _per_coordinate(o, "chattering_q", n)
        verdict, number, stretch = chattering_verdict(ctx, o, n, u)
    svgs, rows = [], []
    for i in range(n):
        svgs.append(time_plot([o.signal("p (proxy)", coords.name("controller.p", i, n)),
                               o.signal("q (plant)", coords.name("plant.q", i, n))], coords.unit(ctx, "q", i),
                              coords.titled(ctx, i, f"k = {k:g}")))
        rows += [(f"{coords.prefix(ctx, i)}chattering index of p", fmt(ci_p[i], u[i])),
                 (f"{coords.prefix(ctx, i)}chattering index of q", fmt(ci_q[i], u[i]))]
        rows += [] if stretch is None else [(f"{coords.prefix(ctx, i)}chattering index of p - q_d (steady stretch)",
                                             fmt(stretch[i][0], u[i])),
                                            (f"{coords.prefix(ctx, i)}chattering index of q - q_d (steady stretch)",
                                             fmt(stretch[i][1], u[i]))]
    claim = Claim(CHATTERS, "Section III", metrics.FORMULAS["chattering_index"] + f"; k = {k:g}" + wording(n, "", ", each coordinate"),
                  number, verdict, FORMULAS_TEX["chattering_index"] + f"; $k = {tex_g(k)}$")
    section = Section("Proxy vs plant", "p chatters, q does not" + wording(n, "", ", on every coordinate"), "".join(svgs), rows)
    if o.diverged_at is not None:
        claim, section = wording(n, (claim, section), (Claim(CHATTERS, "Section III", metrics.FORMULAS["chattering_index"],
                                                             number, verdict), None))
    return claim, section


def surface_and_input(ctx):
    """The section of s and u on the sine of a plant report, per coordinate (sampled_bound_s_and_surface
    adds it to the claim on s): s_i with sup |s_i| after reaching (the Monitor's, every step), u_i with
    its range [min u_i, max u_i] over the run against the actuator's limits."""
    o, n = ctx.res["sine"], coords.n_of(ctx)
    limits = ctx.spec.actuator_limits
    svgs, rows = [], []
    for i in range(n):
        m, prefix = coords.monitor(o.monitor, i, n), coords.prefix(ctx, i)
        svgs.append(time_plot([o.signal("s", coords.name("controller.s", i, n))], coords.unit(ctx, "qd", i, "m/s"),
                              coords.titled(ctx, i, "sliding variable s")))
        u_unit = coords.unit(ctx, "u", i, "N")
        svgs.append(time_plot([o.signal("u (PSMC)", coords.name("controller.u", i, n))], u_unit, coords.titled(ctx, i, "input u")))
        rows += [(f"{prefix}reaching time t_r", fmt(m["reaching_time"], "s")),
                 (f"{prefix}sup |s| after reaching", fmt(m["sup_s"])),
                 (f"{prefix}u range over the run", f"[{fmt(m['min_u'])}, {fmt(m['max_u'])}] {u_unit}")]
        if limits is not None and len(limits) > i and all(math.isfinite(x) for x in limits[i]):
            rows.append((f"{prefix}actuator limits", f"[{limits[i][0]:g}, {limits[i][1]:g}] {u_unit}"))
    return Section("Sliding variable and input", "s stays in its band after reaching; u on every coordinate",
                          "".join(svgs), rows, anchor="surface-input")


def sampled_bound_s_and_surface(ctx):
    """The claim on s (bound_claims.sampled_bound_s) with the plant report's section of s and u."""
    claim, _ = sampled_bound_s(ctx)
    return claim, surface_and_input(ctx)


# What holds for any plant of class (1): the report of `psmc report --plant` (runs:
# scenarios.plant_report_runs).
GENERIC_CHECKS = (hurwitz_m, tracking, sampled_bound_s_and_surface, bound_e1, proxy_vs_plant_chattering,
                  literal_vs_working_surface, proxy_mass_arbitrary)
