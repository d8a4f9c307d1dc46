"""The report's claims on the ultimate bounds: Theorem 1's literal (16), the sampled-data bound
B on s and the bound kappa ||g||_1 on e1, over the report's PSMC runs and under plant uncertainty
(the Monte Carlo). Each check(ctx) returns (Claim, Section) as in paper_claims.py; s_bound_rows and
e_bound_row make the report's bound tables, one row per run (and coordinate).
"""
from __future__ import annotations

import math

from ..analysis import bounds
from ..cosim import scenarios
from ..plants.symbols import wording
from . import coords, robustness
from .format import fmt
from .records import CHANGED, FAILS, HOLDS, Claim, Section, is_literal, is_psmc, run_param
from .measure import settle_time


def s_bound_rows(o, quick, b_hat=None, i=0, n=1, key=None, b_abs=None):
    """Bound check on s for one PSMC run (coordinate i of n, its own gains and Monitor numbers):
    literal (16), continuous, sampled, measured; ``b_hat`` is sup |b̂| over the run (default
    1/m_hat, the built-in plant's). For several coordinates with ``b_abs`` (the (n, n) suprema of
    |B̂_lj| over the run, `Context.b_hat_abs`), W is the coupled one
    (`analysis.bounds.coupled_step_perturbation`: coordinate i reads every joint's P_j, sup |ẋ4_j|
    through B̂). The sups are the Monitor's, over every step after each stretch's reaching time.
    ``key`` names the row (the run's)."""
    run, m = o.run, coords.monitor(o.monitor, i, n)
    if o.diverged_at is not None or not math.isfinite(m["reaching_time"]):
        return None
    k, lam, c1 = (coords.param(run, quick, f"controller.{g}", i) for g in ("k", "lambda", "c1"))
    b_hat = 1.0 / run_param(run, quick, "controller.m_hat") if b_hat is None else b_hat
    h = run.step
    every = [coords.monitor(o.monitor, j, n) for j in range(n)]
    sups = {b: [x[b] for x in every] for b in bounds.EVERY_COORDINATE}
    gains = {g: [coords.param(run, quick, f"controller.{g}", j) for j in range(n)] for g in ("P", "D")}
    W = bounds.coordinate_perturbation(h, i, m["sup_gd"], m["sup_g"], sups, gains["P"], gains["D"], c1, b_hat,
                                       b_abs if n > 1 else None)
    B = bounds.sampled_bound(h, k, lam, W)
    sup_s, sup_w = m["sup_s"], m["sup_w"]
    return dict(key=run.key if key is None else key, h=h, k=k, reach=m["reaching_time"], sup_s=sup_s, sup_d=m["sup_d"], g_max=m["sup_g"],
                literal=bounds.literal_bound_16(m["max_dfhat1_dx2"], m["sup_d"], k),
                continuous=bounds.continuous_bound(m["sup_g"], m["sup_d"], k, lam), W=W, sup_w=sup_w,
                sampled=B, holds=sup_s <= B, lemma=(sup_s <= k * h + sup_w) if sup_w <= k * h else None)


def e_bound_row(o, quick, i=0, n=1, key=None):
    """Error-dynamics bound |e1| <= kappa ||g||_1 with kappa = sup |s + d| after reaching,
    compared with sup |e1| once the initial error has decayed: 5 time constants of the
    slowest pole, 5 / (zeta wn) = 10 / c2 for an underdamped surface (the Monitor's settle; for
    several coordinates the slowest one's). Coordinate i of n: its own c1_i, c2_i and Monitor numbers."""
    run, m = o.run, coords.monitor(o.monitor, i, n)
    if not is_psmc(run) or o.diverged_at is not None:
        return None
    c1, c2 = (coords.param(run, quick, f"controller.{g}", i) for g in ("c1", "c2"))
    tr = m["reaching_time"]
    if m["jumps"] or not tr < o.t[-1] - settle_time(run.system(quick)):
        return None
    kappa = m["kappa"]
    from ..analysis import stability

    bound_e1, _ = stability.ultimate_bounds(c1, c2, kappa)
    return dict(key=run.key if key is None else key, kappa=kappa, l1=stability.impulse_l1_norm(c1, c2), bound=bound_e1,
                sup_e1=m["sup_e1_settled"], holds=m["sup_e1_settled"] <= bound_e1)


def _rows_of(ctx, runs):
    """(s_rows, e_rows) of ``runs``, one row per (run, coordinate)."""
    n = coords.n_of(ctx)
    pairs = [(o, i, wording(n, o.run.key, f"{o.run.key} ({coords.label(ctx, i)})")) for o in runs for i in range(n)]
    b_abs = {id(o): ctx.b_hat_abs(o) for o in runs if n > 1 and o.diverged_at is None}
    s_rows = [r for r in (s_bound_rows(o, ctx.quick, ctx.b_hat(o, i) if o.diverged_at is None else None, i, n, key, b_abs.get(id(o)))
                          for o, i, key in pairs) if r]
    return s_rows, [r for r in (e_bound_row(o, ctx.quick, i, n, key) for o, i, key in pairs) if r]


def _psmc_runs(ctx, literal):
    """The report's PSMC runs (no fault runs, no robustness sweep) with (``literal`` True) or without
    the paper's literal surface."""
    return [o for o in ctx.res.values() if is_psmc(o.run) and o.run.scenario not in scenarios.FAULTS
            and not robustness.is_robustness(o.run.key) and is_literal(o.run, ctx.quick) == literal]


def bound_rows(ctx):
    r"""(s_rows, e_rows): the bound tables over the PSMC runs of the working surface $e_3 = \hat f_1 - \ddot q_d$
    (no fault runs). A run of the literal surface has no row here (`literal_rows`): both bounds are
    derived from $\dot s = -k\,\mathrm{sgn}\,s - \lambda s + (C_2 + J_2) d$ and $\dot e_2 = -c_1 e_1 - c_2 e_2 + s + d$,
    which hold for that surface only."""
    return _rows_of(ctx, _psmc_runs(ctx, literal=False))


def literal_rows(ctx):
    """(s_rows, e_rows) of the literal surface's runs that did not diverge (the paper's plant's
    diverges, a robot's at a coarse h may not): shown beside the bound claims, not counted."""
    return _rows_of(ctx, _psmc_runs(ctx, literal=True))


def _largest(rows, measured, bound):
    return max((r[measured] / r[bound] for r in rows if r[bound] > 0), default=math.nan)


def literal_note_s(ctx):
    """What the claim on s says of the literal surface's rows ("" when there are none)."""
    rows, _ = ctx.memo(literal_rows)
    if not rows:
        return ""
    return (f"; not counted: the literal surface's {coords.rows_of(ctx)} ({len(rows)}), where B has no premise: with "
            "e3 = fhat1 - fhat1(x1d, x2d, x3, x4) the law does not make ds/dt = -k sgn s - lambda s + (C2 + J2) d "
            f"(measured there: sup |w| up to {fmt(_largest(rows, 'sup_w', 'W'))} W, sup |s| up to "
            f"{fmt(_largest(rows, 'sup_s', 'sampled'))} B)")


def literal_note_e1(ctx):
    """What the claim on e1 says of the literal surface's rows ("" when there are none)."""
    _, rows = ctx.memo(literal_rows)
    if not rows:
        return ""
    return (f"; not counted: the literal surface's {coords.rows_of(ctx)} ({len(rows)}), where the bound has no premise: "
            "de2/dt = -c1 e1 - c2 e2 + (s + d) needs e3 = fhat1 - qdd_d, and the literal e3 adds the input "
            f"fhat1(x1d, x2d, x3, x4) - qdd_d, which kappa omits (measured there: sup |e1| up to "
            f"{fmt(_largest(rows, 'sup_e1', 'bound'))} times the bound)")


def theorem_1_literal(ctx):
    s_rows, _ = ctx.memo(bound_rows)
    return Claim("Theorem 1: |s| <= (dfhat1/dx2) ||D|| - k after a long time", "eq. (16)",
                 "literal (16) evaluated with the measured sup |d|, vs measured sup |s| after reaching",
                 f"(16) is negative in all {len(s_rows)} runs (min {min(r['literal'] for r in s_rows):.3g})",
                 FAILS if all(r["literal"] < 0 for r in s_rows) else HOLDS,
                 r"literal (16) evaluated with the measured $\sup |d|$, vs measured $\sup |s|$ after reaching"), None


def sampled_bound_s(ctx):
    s_rows, _ = ctx.memo(bound_rows)
    n_ok = sum(r["holds"] for r in s_rows)
    return Claim("s is uniformly ultimately bounded (sampled-data bound B, derived below)", "Theorem 1, eq. (16)",
                 "measured sup |s| after reaching <= B = max(k h + W, (W - k h)/(lambda h))",
                 f"{n_ok} of {len(s_rows)} {coords.rows_of(ctx)} within B" + coords.worst(ctx, s_rows, "sup_s", "sampled")
                 + literal_note_s(ctx),
                 CHANGED if n_ok == len(s_rows) else FAILS,
                 r"measured $\sup |s|$ after reaching $\le B = \max\left(k h + W, \frac{W - k h}{\lambda h}\right)$"), None


def bound_e1(ctx):
    _, e_rows = ctx.memo(bound_rows)
    n_e = sum(r["holds"] for r in e_rows)
    return Claim("The tracking error is uniformly ultimately bounded", "eq. (11)",
                 "measured sup |e1| (5 time constants after reaching) <= kappa ||g||_1, kappa = sup |s + d|",
                 f"{n_e} of {len(e_rows)} {coords.rows_of(ctx)} within the bound" + coords.worst(ctx, e_rows, "sup_e1", "bound")
                 + literal_note_e1(ctx),
                 HOLDS if n_e == len(e_rows) and e_rows else FAILS,
                 r"measured $\sup |e_1|$ (5 time constants after reaching) $\le \kappa \|g\|_1$, $\kappa = \sup |s + d|$"), None


def robustness_check(ctx):
    """The Monte Carlo of plant uncertainty against the bounds on s and e1, and the section of
    every robustness sweep (report/robustness.py)."""
    mc = list(robustness.of_spec(ctx.res, "uncertainty").values())
    if not mc:
        return None, None
    s_rows = [s_bound_rows(o, ctx.quick) for o in mc]
    e_rows = [e_bound_row(o, ctx.quick) for o in mc]
    n, n_s, n_e = len(mc), sum(bool(r and r["holds"]) for r in s_rows), sum(bool(r and r["holds"]) for r in e_rows)
    ranges = ", ".join(f"{k} {v}" for k, v in robustness.uncertainty_ranges())
    claim = Claim("The bounds on s and e1 hold under plant uncertainty", "Theorem 1, eq. (11)",
                  f"Monte Carlo ({ranges}) against the controller's fixed model: sup |s| after reaching <= B "
                  "and sup |e1| <= kappa ||g||_1 on each run", f"{n_s} of {n} runs within B, {n_e} of {n} within "
                  "κ‖g‖₁", CHANGED if n_s == n_e == n else FAILS,
                  rf"Monte Carlo ({ranges}) against the controller's fixed model: $\sup |s| \le B$ after reaching and "
                  r"$\sup |e_1| \le \kappa \|g\|_1$ on each run")
    grid_rows, _ = ctx.memo(bound_rows)
    ok = [r for r in s_rows if r]
    rows = [("Monte Carlo runs", str(n)), ("within B", f"{n_s} of {n}"), ("within κ‖g‖₁", f"{n_e} of {n}"),
            ("largest sup |s| / B", fmt(max((r["sup_s"] / r["sampled"] for r in ok), default=math.nan)))]
    text = ("Small sweeps on the report's path (each run a container FMU with the Monitor, every step measured): "
            "max |q - q_d| on the sine and the overshoot after the gap's jumps over (c1, c2); sup |s| / B over (k, h) "
            "(the bound table's sine grid); the Monte Carlo's distribution of sup |s| / B. The specs are "
            "psmc_cosim/sweeps/gains_tracking.toml, gains_gap.toml and uncertainty.toml: "
            "psmc sweep SPEC --out rows.parquet --html page.html runs each of them again.")
    return claim, Section("Robustness", "gains and plant uncertainty", robustness.section_svgs(ctx.res, grid_rows, ok),
                          rows, text, anchor="robustness")
