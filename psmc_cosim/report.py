"""The validation report: every claim of the paper checked against the co-simulation.

``write_report`` runs every ``scenarios.REPORT_RUNS`` entry, the bound grid and the
robustness sweeps on the sweep's path (the FMUs in one fmpy container FMU per run, with the
Monitor FMU measuring every step; never a Python model), measures each claim from the
Monitor's numbers with ``bounds`` / ``stability``, and renders one self-contained HTML file.
"""
from __future__ import annotations

import datetime
import hashlib
import math
import os
import platform
import re
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from . import __version__, bounds, figures, metrics, robustness, scenarios
from .build import DEFAULT_BUILD_DIR, ensure_fmu
from .components import load
from .errors import PsmcError
from .sweep import runner
from .sweep.spec import steps
from .system import with_monitor

# The traces' columns (the plots, and b̂(q, qd) of a plant spec); every other number is the Monitor's.
KEEP = ("reference.q_d", "plant.q", "plant.qd", "controller.u", "controller.p")
FAULT_KEEP = ("plant.f_contact", "plant.u_applied")  # kept for the fault runs only
HOLDS, CHANGED, FAILS = "holds", "holds after a stated change", "does not hold"
# metrics.FORMULAS (the plain-text definitions) written once more as $LaTeX$, for the report's MathML.
FORMULAS_TEX = {
    "max_tracking_error": r"$E_{\max} = \max_{t \ge t_0} |q(t) - q_d(t)|$",
    "overshoot": r"$\mathrm{OS} = 100\,\% \cdot \max\left(0, \max_{t_j \le t < t_j + W} \mathrm{sgn}(\Delta q_d)\,"
                 r"(q - q_d)\right) / |\Delta q_d|$, $\Delta q_d$ the jump of $q_d$ at $t_j$",
    "settling_time": r"$T_s = \left(\text{last } t \in [t_j, t_j + W) \text{ with } |q - q_d| > 2\,\%\,|\Delta q_d|\right)"
                     r" - t_j$",
    "reaching_time": r"$t_r$ = first $t \ge t_j$ at which $s$ changes sign",
    "sup_s": r"$S = \max_{t \ge t_r} |s(t)|$",
    "chattering_index": r"$C = \frac{1}{T} \sum_k |r_{k+1} - r_k|$, $r = x - \mathrm{MA}_W(x)$ ($x$ minus its centred "
                        r"moving average over $W = 1$ ms, rounded to an odd number of samples)",
    "lumped_disturbance": r"$d = \ddot{q} - \hat{f}_1$ (plant.qdd minus controller.fhat1: the true acceleration minus "
                          r"the controller's model of it)",
}
_MATH = re.compile(r"\$\$(.+?)\$\$|\$(.+?)\$")


def mathml(text):
    """``text`` as HTML with each $LaTeX$ (inline) or $$LaTeX$$ (a block) converted to MathML."""
    import markupsafe
    from latex2mathml.converter import convert

    out, end = [], 0
    for m in _MATH.finditer(text):
        out.append(str(markupsafe.escape(text[end:m.start()])))
        out.append(convert(m.group(1), display="block") if m.group(1) else convert(m.group(2)))
        end = m.end()
    return markupsafe.Markup("".join(out) + str(markupsafe.escape(text[end:])))


@dataclass
class Outcome:
    run: scenarios.Run
    frame: object | None           # pandas DataFrame of the kept columns
    diverged_at: float | None = None
    message: str = ""
    monitor: dict = field(default_factory=dict)   # the Monitor FMU's outputs at the end of the run

    @property
    def t(self):
        return self.frame.index.to_numpy()

    def col(self, name):
        return self.frame[name].to_numpy() if name in self.frame else None


@dataclass
class Claim:
    claim: str
    where: str
    how: str
    number: str
    verdict: str
    tex: str = ""      # "how measured" with its formulas as $LaTeX$ (rendered as MathML); ``how`` is the plain text


@dataclass
class Section:
    title: str
    claim: str
    svg: str
    rows: list = field(default_factory=list)   # (quantity, value)
    text: str = ""                             # may hold $LaTeX$ formulas (rendered as MathML)
    table: tuple = ()                          # (header, rows): a comparison table, e.g. PSMC vs PID
    anchor: str = ""                           # the heading's id


# The report's runs take the sweep's path: the loop and its Monitor in one container FMU, the
# numbers from the Monitor on every step, the plots (and the trace-level numbers) from a trace
# recorded every RECORD_EVERY-th step.
RECORD_EVERY = 100
JUMP_THRESHOLD = 1e-4   # m: the reference's jumps (the sine moves at most ~2.4e-7 m a step)
JUMP_WINDOW = 2.0       # s: overshoot and settling windows after a jump


def _stop(run, quick):
    return run.quick_stop if quick else run.stop


def settle_time(system):
    """5 time constants of the slowest pole of M (11), s^2 + c2 s + c1, for the system's c1, c2
    (c1, c2 > 0): 5 / (zeta wn) = 10 / c2 for an underdamped surface, 10 / (c2 - sqrt(c2^2 - 4 c1))
    for an overdamped one; 0 for a controller without them."""
    try:
        c1, c2 = system.get("controller.c1"), system.get("controller.c2")
    except PsmcError:
        return 0.0
    disc = c2 * c2 - 4.0 * c1
    return 5.0 / (c2 / 2.0 if disc < 0 else (c2 - math.sqrt(disc)) / 2.0)


def monitored(run, quick):
    """The run's System with its Monitor, set up for the report's checks."""
    system = run.system(quick)
    groups = ("fault",) if run.scenario in scenarios.FAULTS else ("bound",) if _is_psmc(run) else ()
    groups = groups if run.monitor_groups is None else run.monitor_groups
    return with_monitor(system, {"t0": min(1.0, _stop(run, quick) / 2), "jump_threshold": JUMP_THRESHOLD,
                                 "window": JUMP_WINDOW, "settle": settle_time(system)} | run.monitor, groups)


@dataclass(frozen=True)
class Job:
    run: scenarios.Run
    loop: object         # sweep.runner.Loop: the container of the run's group
    params: dict
    columns: tuple


def _groups(runs, quick):
    """{(instances, connections, step): [(run, its System)]}: the runs one container can take."""
    groups = {}
    for run in runs:
        system = monitored(run, quick)
        groups.setdefault((tuple(system.instances.items()), tuple(system.connections), run.step), []).append((run, system))
    return groups


def group_jobs(key, members, quick, fmu_dir):
    """The Jobs of one group: its container (every parameter any of the runs sets exposed; each run
    sets them all, its own values or the defaults) and each run's parameters and trace columns."""
    keys = sorted({f"{i}.{n}" for _, system in members for i, values in system.parameters.items() for n in values})
    loop = runner.make_loop(members[0][1], 1.0, key[-1], keys, fmu_dir=fmu_dir)
    outputs = {f"{i}.{v.name}" for i in members[0][1].instances for v in members[0][1].component(i).of("output")}
    jobs = []
    for run, system in members:
        keep = (KEEP + (FAULT_KEEP if run.scenario in scenarios.FAULTS else ())) if run.traced else ()
        jobs.append(Job(run, replace(loop, n_steps=steps(_stop(run, quick), key[-1])), {k: system.get(k) for k in keys},
                        tuple(c for c in keep if c in outputs)))
    return jobs


def plan(runs, quick, fmu_dir):
    """Every run's Job, group by group, the groups with the most steps first."""
    groups = _groups(runs, quick)
    order = sorted(groups, key=lambda g: -sum(_stop(r, quick) / g[-1] for r, _ in groups[g]))
    for key in order:
        yield group_jobs(key, groups[key], quick, fmu_dir)


def run_one(job):
    frame, monitor, reason = runner.trace(job.loop, job.params, job.columns, RECORD_EVERY)
    diverged_at = None
    if reason:
        diverged_at = monitor["diverged_at"] if monitor.get("diverged") else float(frame.index[-1])
    return Outcome(job.run, frame, diverged_at, reason, monitor)


def all_runs(quick=False):
    """The paper report's runs: the scenarios, the bound check's grid and the robustness sweeps."""
    return (*scenarios.REPORT_RUNS, *scenarios.sweep_runs(quick), *robustness.runs(quick))


def outcome(run, quick=False, fmu_dir=None):
    """One run's Outcome (in this process)."""
    return run_one(next(plan([run], quick, fmu_dir))[0])


BUILTIN = ("Reference", "Plant", "PSMC", "PID", "SMC", "Monitor")


def _register_plant(path):
    """plants.generate.from_file, imported only for a plant report (it imports sympy)."""
    from .plants.generate import from_file

    return from_file(path)


def measure(quick=False, fmu_dir=None, progress=True, only=None, jobs=None, runs=None, plant=None, components=None):
    """Co-simulate every report run (or ``runs``, on the ``plant`` spec's FMUs), ``jobs``
    processes at a time (default: one per core); returns {key: Outcome} in the order of the runs.
    ``components`` are the spec's registered component names when the caller registered it already."""
    from tqdm import tqdm

    runs = all_runs(quick) if runs is None else runs
    runs = [r for r in runs if only is None or r.key in only]
    if plant is not None and components is None:
        components = _register_plant(plant)[1]
    bar = tqdm(total=len(runs), desc="psmc report", unit="run", disable=not progress, file=sys.stderr)
    out = _run_all(plan(runs, quick, fmu_dir), quick, jobs or os.cpu_count() or 1, bar)
    bar.close()
    return {r.key: out[r.key] for r in runs}


def _warm_up():
    """Import what the checks and the figures need (python-control, matplotlib: about a second)
    while the workers run; the workers exist already, so no fork copies a half-done import."""
    from . import stability  # noqa: F401

    figures.pyplot()


def _run_all(groups, quick, workers, bar):
    """Run the Jobs of ``groups`` (an iterable of Job lists), ``workers`` processes at a time: each
    group's runs start while the next group's container is being built."""
    from concurrent.futures import ProcessPoolExecutor, as_completed

    out = {}
    if workers == 1:
        for job in (j for jobs in groups for j in jobs):
            out[job.run.key] = run_one(job)
            bar.update()
        return out
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {}
        for jobs in groups:  # within a group, longest runs first: balanced cores
            futures |= {pool.submit(run_one, job): job.run.key for job in sorted(jobs, key=lambda j: -j.loop.n_steps)}
        _warm_up()
        for future in as_completed(futures):
            out[futures[future]] = future.result()
            bar.set_postfix_str(futures[future])
            bar.update()
    return out


# ------------------------------------------------------------------ plotting
def _svg(series, ylabel, title, logy=False):
    """[(label, t, x)] against time (figures.time_series), drawn now or deferred (write_report)."""
    series = [(label, *figures.downsample(t, x)) for label, t, x in series]
    return figures.draw(figures.time_series, series, ylabel, title, logy)


# ------------------------------------------------------------------ evaluation
def _fmt(x, unit=""):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    return f"{x:.3g}{(' ' + unit) if unit else ''}"


def _settling(ts, width):
    return f"> {width:g} s (not settled in the window)" if math.isinf(ts) else _fmt(ts, "s")


def _param(run, quick, key):
    return run.system(quick).get(key)


def _jumps(o, quick):
    """(time, size) of the reference's jumps the Monitor saw (its first four)."""
    m = o.monitor
    return [(m[f"jump{j}_time"], m[f"jump{j}_size"]) for j in range(1, min(int(m.get("jumps", 0)), 4) + 1)]


def s_bound_rows(o, quick, b_hat=None):
    """Bound check on s for one PSMC run: literal (16), continuous, sampled, measured; ``b_hat``
    is sup |b̂| over the run (default 1/m_hat, the built-in plant's). The sups are the Monitor's,
    over every step after each stretch's reaching time."""
    run, m = o.run, o.monitor
    if o.diverged_at is not None or m["reaching_time"] < 0:
        return None
    k, lam = _param(run, quick, "controller.k"), _param(run, quick, "controller.lambda")
    P, D = _param(run, quick, "controller.P"), _param(run, quick, "controller.D")
    c1 = _param(run, quick, "controller.c1")
    b_hat = 1.0 / _param(run, quick, "controller.m_hat") if b_hat is None else b_hat
    h = run.step
    W = bounds.step_perturbation(h, m["sup_gd"], m["sup_g"], P, D, c1, b_hat, m["sup_acc"], m["sup_slip"], m["sup_qdd"])
    B = bounds.sampled_bound(h, k, lam, W)
    sup_s, sup_w = m["sup_s"], m["sup_w"]
    return dict(key=run.key, h=h, k=k, reach=m["reaching_time"], sup_s=sup_s, sup_d=m["sup_d"], g_max=m["sup_g"],
                literal=bounds.literal_bound_16(m["max_dfhat1_dx2"], m["sup_d"], k),
                continuous=bounds.continuous_bound(m["sup_g"], m["sup_d"], k, lam), W=W, sup_w=sup_w,
                sampled=B, holds=sup_s <= B, lemma=(sup_s <= k * h + sup_w) if sup_w <= k * h else None)


def e_bound_row(o, quick):
    """Error-dynamics bound |e1| <= kappa ||g||_1 with kappa = sup |s + d| after reaching,
    compared with sup |e1| once the initial error has decayed: 5 time constants of the
    slowest pole, 5 / (zeta wn) = 10 / c2 for an underdamped surface (the Monitor's settle)."""
    run, m = o.run, o.monitor
    if not _is_psmc(run) or o.diverged_at is not None:
        return None
    c1, c2 = _param(run, quick, "controller.c1"), _param(run, quick, "controller.c2")
    tr = m["reaching_time"]
    if m["jumps"] or tr < 0 or not tr < o.t[-1] - settle_time(run.system(quick)):
        return None
    kappa = m["kappa"]
    from . import stability

    bound_e1, _ = stability.ultimate_bounds(c1, c2, kappa)
    return dict(key=run.key, kappa=kappa, l1=stability.impulse_l1_norm(c1, c2), bound=bound_e1,
                sup_e1=m["sup_e1_settled"], holds=m["sup_e1_settled"] <= bound_e1)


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

    def b_hat(self, o):
        """sup |b̂| over the run's states: 1/m_hat for the built-in plant, else the spec's b̂(q, qd)."""
        if self.spec is None:
            return 1.0 / _param(o.run, self.quick, "controller.m_hat")
        from .plants import spec as plant_spec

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


def _e_max(o):
    """max |q - q_d| over every step from t0 = min(1 s, half the run) on (the Monitor's)."""
    return o.monitor["max_error"]


def hurwitz_m(ctx):
    c1, c2 = ctx.default("c1"), ctx.default("c2")
    from . import stability

    stab = stability.analyze(c1, c2)
    return Claim("M of (11) is Hurwitz for c1, c2 > 0", "eq. (11)",
                 "python-control poles and damping of M for the paper's c1, c2",
                 f"poles {', '.join(_fmt_complex(p) for p in stab.eigenvalues)}; zeta = {stab.zeta:.3g}",
                 HOLDS if stab.hurwitz else FAILS,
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
        _svg([("q_d", sine.t, sine.col("reference.q_d")), ("q (PSMC)", sine.t, sine.col("plant.q"))], "m",
             f"{prefixes[0]}position") +
        _svg([("q - q_d, k = 1e5", sine.t, sine.col("plant.q") - sine.col("reference.q_d")),
              ("q - q_d, k = 1", k1.t, k1.col("plant.q") - k1.col("reference.q_d"))], "m", f"{prefixes[1]}tracking error"),
        [("max |e1| after 1 s, k = 1e5", _fmt(e_max, "m")), ("max |e1| after 1 s, k = 1", _fmt(e_k1, "m")),
         ("ratio k = 1e5 / k = 1", _fmt(e_max / e_k1))])


def tracking(ctx):
    """Generic: max |e1| after 1 s on the sine below 1 % of the reference's amplitude."""
    sine, k1, t0 = ctx.res["sine"], ctx.res["sine_k1"], 1.0
    e_max, e_k1 = _e_max(sine), _e_max(k1)
    amp = abs(_param(sine.run, ctx.quick, "reference.amplitude"))
    claim = Claim("PSMC tracks the sine: max |e1| below 1 % of the amplitude", "eqs. (11)-(12)",
                  f"{metrics.FORMULAS['max_tracking_error']}, t0 = {t0} s",
                  f"{_fmt(e_max, 'm')} ({100 * e_max / amp:.2g} % of the amplitude {amp:g}); with k = 1: {_fmt(e_k1, 'm')}",
                  HOLDS if e_max < 0.01 * amp else FAILS, FORMULAS_TEX["max_tracking_error"] + f", $t_0 = {t0}$ s")
    return claim, _tracking_section("Sinusoidal tracking", sine, k1, e_max, e_k1)


def _proxy_vs_plant(o):
    """(verdict, number, C(p), C(q)) on run ``o``: holds when the proxy chatters more than ten times the plant."""
    if o.diverged_at is not None:
        return FAILS, f"diverged at t = {o.diverged_at:.3g} s", math.nan, math.nan
    ci_p, ci_q, e = o.monitor["chattering_p"], o.monitor["chattering_q"], _e_max(o)
    number = f"C(p) = {_fmt(ci_p, 'm/s')}, C(q) = {_fmt(ci_q, 'm/s')}, max |e1| = {_fmt(e, 'm')}"
    return HOLDS if ci_p > 10 * ci_q else FAILS, number, ci_p, ci_q


def _proxy_section(title, claim, o, k):
    verdict, number, ci_p, ci_q = _proxy_vs_plant(o)
    return Section(title, claim, _svg([("p (proxy)", o.t, o.col("controller.p")), ("q (plant)", o.t, o.col("plant.q"))],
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


def proxy_vs_plant_chattering(ctx):
    """Generic: on the sine with the paper's k, the proxy takes the switching, the plant does not."""
    return _chattering_check(ctx, "sine", "The proxy p chatters while q does not (C(p) > 10 C(q))", "Section III",
                             "Proxy vs plant")


def _after_jump(o, quick, jump):
    """(t_j, overshoot, settling time, width) after ``jump`` (t_j, dq_d) of run ``o``: the
    Monitor's, on every step of [t_j, t_j + 2 s) up to the next jump or the end of the run."""
    tj, _ = jump
    j = next(i for i, (t, _) in enumerate(_jumps(o, quick), start=1) if t == tj)
    ts = o.monitor[f"jump{j}_settling"]
    return tj, o.monitor[f"jump{j}_overshoot"], (math.inf if ts < 0 else ts), min(JUMP_WINDOW, o.t[-1] - tj)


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
        series.append((label, o.t, o.col("plant.q")))
    if "gap_psmc" not in os_values:
        return None, None
    g = ctx.res["gap_psmc"]
    series.insert(0, ("q_d (eq. 18)", g.t, g.col("reference.q_d")))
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
        series.append((label, o.t, o.col("plant.q")))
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
                          _svg([("q_d", o.t, o.col("reference.q_d"))] + series, "m", "square wave tracking"), rows,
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
    early = sine.t <= smc.t[-1]
    return claim, Section("Figs. 8-9: control signals", "SMC chatters, PSMC does not",
                          _svg([("u, SMC (c = 100, k = 1)", smc.t, smc.col("controller.u")),
                                ("u, PSMC k = 1e5", sine.t[early], sine.col("controller.u")[early]),
                                ("u, PSMC k = 1", k1.t, k1.col("controller.u"))], "N", "control force u"),
                          [("chattering index of u, SMC", _fmt(ci_smc, "N/s")),
                           ("chattering index of u, PSMC k = 1e5", _fmt(ci_psmc, "N/s")),
                           ("chattering index of u, PSMC k = 1", _fmt(ci_k1, "N/s"))])


def proxy_mass_arbitrary(ctx):
    q1 = ctx.res["sine"].col("plant.q")
    diffs = []
    for key in ("sine_mp_small", "sine_mp_large"):
        o = ctx.res[key]
        n = len(o.t)
        diffs.append(float(np.max(np.abs(o.col("plant.q") - q1[:n])) / np.max(np.abs(q1[:n]))))
    return Claim("The proxy mass m_p can be set arbitrarily", "Section III, eq. (2)",
                 "max |q(m_p) - q(m_p = 1)| / max |q| for m_p = 1e-3 and 1e3",
                 ", ".join(f"{d:.2g}" for d in diffs), HOLDS if max(diffs) < 1e-9 else FAILS,
                 r"$\max |q(m_p) - q(m_p = 1)| \,/\, \max |q|$ for $m_p = 10^{-3}$ and $10^{3}$"), None


def literal_vs_working_surface(ctx):
    lit, e_max = ctx.res["sine_literal"], _e_max(ctx.res["sine"])
    diverged = lit.diverged_at is not None
    return Claim("eq. (8): de2/dt = e3 with e3 = fhat1 - fhat1(x1d, x2d, x3, x4)", "eq. (7)-(8)",
                 "co-simulation with surface = literal vs reference_acceleration",
                 (f"literal diverges at t = {lit.diverged_at:.3g} s" if diverged else "literal did not diverge")
                 + f"; e3 = fhat1 - qdd_d tracks to {_fmt(e_max, 'm')}", CHANGED if diverged else HOLDS,
                 r"co-simulation with surface = literal ($e_3 = \hat{f}_1 - \hat{f}_1(x_{1d}, x_{2d}, x_3, x_4)$) "
                 r"vs reference_acceleration ($e_3 = \hat{f}_1 - \ddot{q}_d$)"), None


def _is_psmc(run):
    return run.controller.endswith("PSMC")


def _bound_rows(ctx):
    """(s_rows, e_rows): the bound tables over the PSMC runs (no fault runs)."""
    runs = [o for o in ctx.res.values() if _is_psmc(o.run) and o.run.scenario not in scenarios.FAULTS
            and not robustness.is_robustness(o.run.key)]
    s_rows = [r for r in (s_bound_rows(o, ctx.quick, ctx.b_hat(o) if o.diverged_at is None else None) for o in runs) if r]
    return s_rows, [r for r in (e_bound_row(o, ctx.quick) for o in runs) if r]


def theorem_1_literal(ctx):
    s_rows, _ = ctx.memo(_bound_rows)
    return Claim("Theorem 1: |s| <= (dfhat1/dx2) ||D|| - k after a long time", "eq. (16)",
                 "literal (16) evaluated with the measured sup |d|, vs measured sup |s| after reaching",
                 f"(16) is negative in all {len(s_rows)} runs (min {min(r['literal'] for r in s_rows):.3g})",
                 FAILS if all(r["literal"] < 0 for r in s_rows) else HOLDS,
                 r"literal (16) evaluated with the measured $\sup |d|$, vs measured $\sup |s|$ after reaching"), None


def sampled_bound_s(ctx):
    s_rows, _ = ctx.memo(_bound_rows)
    n_ok = sum(r["holds"] for r in s_rows)
    return Claim("s is uniformly ultimately bounded (sampled-data bound B, derived below)", "Theorem 1, eq. (16)",
                 "measured sup |s| after reaching <= B = max(k h + W, (W - k h)/(lambda h))",
                 f"{n_ok} of {len(s_rows)} runs within B", CHANGED if n_ok == len(s_rows) else FAILS,
                 r"measured $\sup |s|$ after reaching $\le B = \max\left(k h + W, \frac{W - k h}{\lambda h}\right)$"), None


def bound_e1(ctx):
    _, e_rows = ctx.memo(_bound_rows)
    n_e = sum(r["holds"] for r in e_rows)
    return Claim("The tracking error is uniformly ultimately bounded", "eq. (11)",
                 "measured sup |e1| (5 time constants after reaching) <= kappa ||g||_1, kappa = sup |s + d|",
                 f"{n_e} of {len(e_rows)} runs within the bound", HOLDS if n_e == len(e_rows) and e_rows else FAILS,
                 r"measured $\sup |e_1|$ (5 time constants after reaching) $\le \kappa \|g\|_1$, $\kappa = \sup |s + d|$"), None


def robustness_check(ctx):
    """The Monte Carlo of plant uncertainty against the bounds on s and e1, and the section of
    every robustness sweep (psmc_cosim/robustness.py)."""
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
    bound_rows, _ = ctx.memo(_bound_rows)
    ok = [r for r in s_rows if r]
    rows = [("Monte Carlo runs", str(n)), ("within B", f"{n_s} of {n}"), ("within κ‖g‖₁", f"{n_e} of {n}"),
            ("largest sup |s| / B", _fmt(max((r["sup_s"] / r["sampled"] for r in ok), default=math.nan)))]
    text = ("Small sweeps on the report's path (each run a container FMU with the Monitor, every step measured): "
            "max |q - q_d| on the sine and the overshoot after the gap's jumps over (c1, c2); sup |s| / B over (k, h) "
            "(the bound table's sine grid); the Monte Carlo's distribution of sup |s| / B. The specs are "
            "psmc_cosim/sweeps/gains_tracking.toml, gains_gap.toml and uncertainty.toml: "
            "psmc sweep SPEC --out rows.parquet --html page.html runs each of them again.")
    return claim, Section("Robustness", "gains and plant uncertainty", robustness.section_svgs(ctx.res, bound_rows, ok),
                          rows, text, anchor="robustness")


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
GENERIC_CHECKS = (hurwitz_m, tracking, sampled_bound_s, bound_e1, proxy_vs_plant_chattering, literal_vs_working_surface,
                  proxy_mass_arbitrary)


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


# ------------------------------------------------------------------ faults
FAULT_TITLES = {"actuator_loss": "actuator loss", "contact": "contact with a wall", "sensor_noise": "sensor noise"}
FAULT_VARIANTS = (("psmc", "PSMC"), ("pid", "PID"), ("psmc_c2_200", "PSMC, c2 = 200"))
RECOVERY_FORMULA = ("after a fault acting on [t_s, t_f): E = the error q - q_d of largest |.| on [t_s, t_f); "
                    "overshoot and settling time as for a jump dq_d = -E at t_j = t_f, in the window [t_f, end of run]")
RECOVERY_TEX = (r"after a fault acting on $[t_s, t_f)$: $E$ = the error $q - q_d$ of largest $|\cdot|$ on $[t_s, t_f)$; "
                r"overshoot and settling time as for a jump $\Delta q_d = -E$ at $t_j = t_f$, in the window "
                r"$[t_f, t_{end}]$")


def fault_numbers(o, quick):
    """The Faults table's numbers of one run (true q, not the measured one), the Monitor's: the
    fault window (the actuator loss's parameters, the contact's samples with f_contact != 0)."""
    m = o.monitor
    out = dict(peak_u=m["peak_u"], peak_contact=m["peak_contact"], diverged_at=o.diverged_at)
    if m["fault_end_time"] >= 0:
        window = (m["fault_start_time"], m["fault_end_time"])
        ts = m["recovery_settling"]
        recovery = m["recovery_force"]
        out |= dict(window=window, error=m["fault_error"], overshoot=m["recovery_overshoot"],
                    settling=math.inf if ts < 0 else ts, width=o.t[-1] - window[1], recovery_force=recovery,
                    force=out["peak_contact"] if o.run.scenario == "contact" else recovery)
    else:
        out |= dict(max_error=_e_max(o), noise_q=m["noise_q_std"], noise_qd=m["noise_qd_std"],
                    chattering=m["chattering_u"])
    return out


def _fault_quantities(name, n):
    """(quantity, text) rows of one fault for one run's numbers ``n``."""
    if n["diverged_at"] is not None:
        return [("diverged", f"at t = {n['diverged_at']:.3g} s")]
    rows = [("peak |u| (commanded, whole run)", _fmt(n["peak_u"], "N"))]
    if name == "contact":
        rows.append(("peak contact force |f_contact|", _fmt(n["peak_contact"], "N")))
    if "window" in n:
        t_s, t_f = n["window"]
        rows += [("fault acts", f"{t_s:.4g} <= t < {t_f:.4g} s"), ("largest error E during the fault", _fmt(n["error"], "m")),
                 ("peak applied force after the fault ends", _fmt(n["recovery_force"], "N")),
                 ("overshoot after the fault ends", _fmt(n["overshoot"], "%")),
                 ("2 % settling time after the fault ends", _settling(n["settling"], n["width"]))]
    else:
        rows += [("measured noise std on q / qd", f"{_fmt(n['noise_q'], 'm')} / {_fmt(n['noise_qd'], 'm/s')}"),
                 ("max |q - q_d| after 1 s (true q)", _fmt(n["max_error"], "m")),
                 ("chattering index of u", _fmt(n["chattering"], "N/s"))]
    return rows


def fault_table(nums):
    """(header, rows) comparing PSMC, PID (and the PSMC with c2 = 200) on every fault."""
    labels = [label for variant, label in FAULT_VARIANTS if any(f"{f}_{variant}" in nums for f in scenarios.FAULTS)]
    rows = []
    for name in scenarios.FAULTS:
        runs = {label: dict(_fault_quantities(name, nums[f"{name}_{v}"])) for v, label in FAULT_VARIANTS
                if f"{name}_{v}" in nums}
        quantities = dict.fromkeys(q for r in runs.values() for q in r)
        rows += [[FAULT_TITLES[name], q] + [runs.get(label, {}).get(q, "") for label in labels] for q in quantities]
    return ["fault", "quantity"] + labels, rows


def _fault_svgs(res, quick):
    def e(o):
        return o.col("plant.q") - o.col("reference.q_d")

    runs = {f: [(label, res[f"{f}_{v}"]) for v, label in FAULT_VARIANTS if f"{f}_{v}" in res] for f in scenarios.FAULTS}
    loss, contact, noise = (runs[f] for f in scenarios.FAULTS)
    return (_svg([(f"q - q_d, {label}", o.t, e(o)) for label, o in loss], "m", "actuator loss: tracking error") +
            _svg([(f"applied force, {label}", o.t, o.col("plant.u_applied")) for label, o in loss], "N", "actuator loss: u_applied") +
            _svg([("q_d", contact[0][1].t, contact[0][1].col("reference.q_d"))] +
                 [(f"q, {label}", o.t, o.col("plant.q")) for label, o in contact], "m",
                 f"contact: position (wall at q = {_param(contact[0][1].run, quick, 'plant.q_wall'):g} m)") +
            _svg([(f"f_contact, {label}", o.t, o.col("plant.f_contact")) for label, o in contact], "N", "contact: wall force") +
            _svg([(f"q - q_d, {label}", o.t, e(o)) for label, o in noise], "m", "sensor noise: tracking error (true q)"))


def fault_verdict(nums):
    """Overdamped (overshoot < 5 %, as for Fig. 5) and a lower force than PID (the peak applied
    force after an actuator loss, the peak force on the wall in contact) on each fault that
    ends, with the paper's gains; else with c2 = 200 where it was run."""
    ending = [f for f in scenarios.FAULTS if "window" in nums[f"{f}_pid"]]

    def ok(key, pid):
        n = nums[key]
        return n["diverged_at"] is None and n["overshoot"] < 5 and n["force"] < nums[pid]["force"]

    if all(ok(f"{f}_psmc", f"{f}_pid") for f in ending):
        return HOLDS
    changed = [f"{f}_psmc_c2_200" if f"{f}_psmc_c2_200" in nums else f"{f}_psmc" for f in ending]
    return CHANGED if all(ok(k, f"{f}_pid") for k, f in zip(changed, ending)) else FAILS


def _fault_number_text(nums):
    parts = []
    for f in (f for f in scenarios.FAULTS if "window" in nums[f"{f}_pid"]):
        cells = [f"{label.replace(', ', ' with ')} {_fmt(nums[k]['overshoot'], '%')} / {_fmt(nums[k]['force'], 'N')}"
                 for k, label in ((f"{f}_{v}", label) for v, label in FAULT_VARIANTS) if k in nums]
        parts.append(f"{FAULT_TITLES[f]} ({', '.join(cells)})")
    return "overshoot after the fault ends / force: " + "; ".join(parts)


def faults(res, quick):
    """The claim row and the Faults section from the fault runs (scenarios.FAULT_RUNS)."""
    nums = {r.key: fault_numbers(res[r.key], quick) for r in scenarios.FAULT_RUNS}
    claim = Claim("PSMC recovers overdamped and with low force after large errors", "Section I",
                  f"{RECOVERY_FORMULA}; overdamped = overshoot < 5 %; low force = below the PID's: the peak applied "
                  "force after the actuator loss ends, the peak force on the wall in contact", _fault_number_text(nums),
                  fault_verdict(nums), f"{RECOVERY_TEX}; overdamped = overshoot $< 5\\,\\%$; low force = below the PID's: "
                  "the peak applied force after the actuator loss ends, the peak force on the wall in contact")
    text = ("Faults are parameters of the Plant FMU (actuator loss window, one-sided spring-damper wall in its ODE, "
            "seeded Gaussian noise on its outputs q_meas, qd_meas, which the controllers read); every metric uses the true "
            f"q. Recovery: {RECOVERY_TEX}. With the paper's c2 = 10 the surface's error dynamics have a damping ratio "
            "of 0.05 (claims table), so after a large error the PSMC swings past the reference as after the jump of eq. (18); "
            "c2 = 200 (critically damped) makes the recovery overdamped at about the same force. These runs are not part "
            "of the bound tables below: the bounds assume an acting actuator, no contact and exact measurements.")
    section = Section("Faults", "PSMC recovers overdamped and with low force after large errors (Section I)",
                      _fault_svgs(res, quick), text=text, table=fault_table(nums), anchor="faults")
    return claim, section


def _fmt_complex(z):
    z = complex(*z) if isinstance(z, (tuple, list)) else complex(z)
    return f"{z.real:.3g}{z.imag:+.3g}j" if z.imag else f"{z.real:.3g}"


# ------------------------------------------------------------------ rendering
def _sha256(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _versions():
    import control
    import fmpy
    import pandas
    return {"psmc-cosim": __version__, "python": platform.python_version(), "fmpy": fmpy.__version__,
            "python-control": control.__version__, "numpy": np.__version__, "pandas": pandas.__version__}


def _run_rows(runs, quick):
    return [dict(key=r.key, scenario=r.scenario, controller=r.controller, step=r.step,
                 stop=r.quick_stop if quick else r.stop,
                 overrides=", ".join(f"{k}={v}" for k, v in (r.overrides | (r.quick_overrides if quick else {})).items()))
            for r in runs]


def render(claims, sections, s_rows, e_rows, quick, fmu_dir, command, ctx=None, runs=None):
    """The HTML report; ``ctx`` with a plant spec titles it for that plant, ``runs`` lists its runs."""
    import jinja2

    env = jinja2.Environment(loader=jinja2.PackageLoader("psmc_cosim", "templates"), autoescape=True)
    env.filters["g"] = lambda x: _fmt(float(x)) if x is not None else "n/a"
    env.filters["math"] = mathml
    spec = ctx.spec if ctx is not None else None
    names = BUILTIN if spec is None else ("Reference", *ctx.names.values(), "Monitor")
    fmus = [(f"fmi{v}/{n}.fmu", _sha256(ensure_fmu(n, v, fmu_dir))) for v in (3, 2) for n in names]
    params = {name: [(v.name, v.start, v.unit or "") for v in load(name).of("parameter")]
              for name in (("PSMC", "Plant", "PID", "SMC", "Reference") if spec is None else (*ctx.names.values(), "Reference"))}
    runs = all_runs(quick) if runs is None else runs
    return env.get_template("report.html.j2").render(
        claims=claims, sections=sections, s_rows=s_rows, e_rows=e_rows, quick=quick, versions=_versions(),
        fmus=fmus, params=params, runs=_run_rows(runs, quick), command=command, formulas=FORMULAS_TEX,
        derivation=bounds.DERIVATION, date=datetime.datetime.now().isoformat(timespec="seconds"),
        verdicts=(HOLDS, CHANGED, FAILS), spec=spec, components=names, record_every=RECORD_EVERY)


def write_report(out, quick=False, fmu_dir=None, progress=True, command=None, plant=None):
    """Measure, evaluate and write the report: the paper's (PAPER_CHECKS), or with ``plant`` (a
    spec's path) the generic checks (GENERIC_CHECKS) on that plant's FMUs; a bad spec is refused
    before any run. Returns (path, claims)."""
    fmu_dir = Path(fmu_dir or DEFAULT_BUILD_DIR)
    spec, names = _register_plant(plant) if plant is not None else (None, None)
    runs = None if spec is None else scenarios.plant_report_runs(spec, names)
    res = measure(quick=quick, fmu_dir=fmu_dir, progress=progress, runs=runs, plant=plant, components=names)
    ctx = Context(res, quick) if spec is None else Context(res, quick, spec, names)
    with figures.deferring() as calls:  # the figures are drawn at the end, in parallel
        claims, sections, s_rows, e_rows = evaluate(res, quick, PAPER_CHECKS if spec is None else GENERIC_CHECKS, ctx)
        html = render(claims, sections, s_rows, e_rows, quick, fmu_dir, command or " ".join(sys.argv), ctx, runs)
    html = figures.fill(html, calls, os.cpu_count() or 1)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(html)
    return out, claims
