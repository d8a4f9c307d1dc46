"""The premises of a plant spec's verdicts, verified on one run of its reference loop.

Every condition of `checks` is evaluated over the spec's operating range (q, q̇, u) and t in
[0, T]; the model error d = (f − f̂) + (b − b̂)·u + d_true depends on the state and on u, so the
conditions apply to a run only while the run stays in that range (DESIGN.md section 5). This
module runs the spec's reference loop once at C speed (the container FMU of reference,
controller, plant and Monitor, on `sweep.runner`'s make_loop/run path; no Python per step) and
checks, from the Monitor's outputs:

* ``range_q``, ``range_qd``, ``range_u``: q, q̇, u stayed inside operating_range.{q, qd, u}
  on every sample (the Monitor's box: box_exit_<x> each signal's first sample outside,
  box_exit_time/box_exit_signal the first to leave, min_<x>, max_<x>);
* ``sampled_bound``: s reached 0 and sup |s| after reaching <= B, the sampled-data band of
  `analysis.bounds` (B = sampled_bound(h, k, λ, W), W = step_perturbation(...) from the
  Monitor's sup_gd, sup_g, sup_acc, sup_slip, sup_qdd, and b̂ = sup |b̂| over the box
  [min_q, max_q] x [min_qd, max_qd] the run visited), as the report's s_bound_rows; when it
  fails, a second run with the Monitor's s_limit = B gives the first time |s| > B (s_exit_time);
* ``no_divergence``: |q| <= q_limit (ten widths of operating_range.q past its farther end,
  `divergence_limit`) held and no FMU failed.

Python API (for ``psmc check --plant`` and ``psmc tune``)::

    verify(spec, names, gains: dict[str, float], step: float, horizon: float, fmu_dir=None)
        -> list[PlantCheck]

``spec`` a `spec.PlantSpec` (``spec.load``); ``names`` the spec's component names
(``generate.register(spec)`` / ``generate.from_file``); ``gains`` PSMC parameter values by name
(c1, c2, k, lambda, P, D, m_p, u_max, surface, p0, the model's estimates ...; the rest are the
spec's [controller] defaults, then the FMU's); ``step`` the communication step h [s];
``horizon`` the run's length T [s]; ``fmu_dir`` where the FMUs are built (default the build
folder). Returns one `PlantCheck` per premise, in PREMISES order, each with ``key`` the premise's key,
``holds`` True / False / None (not measured: e.g. no operating_range.u, or a run that stopped
early for the sampled bound), ``at`` the time [s] it first failed (None when it held or no time
is known), ``value`` (the exit or divergence time; B for the sampled bound) and ``detail`` naming
the signal and the time. ``on_run(conditions, premises)`` says for each condition whether the
premises it rests on (CONDITION_PREMISES) held; ``verdicts(spec, names, gains, step, horizon,
fmu_dir=None, run=True) -> (conditions, premises, on_run rows)`` is `checks.evaluate_all` (t over
[0, horizon]) and `verify` in one call, ``ok(conditions, premises)`` whether none failed. Bad
gains, step or horizon raise ParameterError before any run; a run that diverges or whose FMU
fails is a failed ``no_divergence`` premise, never an exception.
"""
from __future__ import annotations

import math

import numpy as np

from ..analysis import bounds
from ..errors import ParameterError
from .checks import PlantCheck
from .spec import evaluate

DEFAULT_HORIZON = 10.0  # [s]: the scenarios' horizon and the t range the conditions sample
PREMISES = ("range_q", "range_qd", "range_u", "sampled_bound", "no_divergence")
SIGNALS = {1: "q", 2: "qd", 3: "u"}  # the Monitor's box_exit_signal
NEEDED = ("min_q", "max_q", "min_qd", "max_qd", "min_u", "max_u", "box_exit_time", "box_exit_signal", "box_exit_q",
          "box_exit_qd", "box_exit_u", "s_exit_time",
          "reaching_time", "sup_s", "sup_gd", "sup_g", "sup_acc", "sup_slip", "sup_qdd", "diverged_at")
# The premises each condition of checks.evaluate_all rests on (by the condition's key).
CONDITION_PREMISES = {
    "sign": ("range_q", "range_qd", "no_divergence"),
    "b_hat": ("range_q", "range_qd", "no_divergence"),
    "dfhat1_dx4": ("range_q", "range_qd", "no_divergence"),
    "reaching": ("range_q", "range_qd", "range_u", "no_divergence"),
    "sampling": ("sampled_bound", "no_divergence"),
}
_SHAPES = ("sine", "gap", "square")


def _positive(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
        raise ParameterError(f"{name} must be a positive finite number, got {value!r}")
    return float(value)


def loop_system(spec, names, gains, monitor=None):
    """The spec's reference loop with its PSMC and the Monitor's box on the operating range
    (and the Monitor parameters ``monitor``): (system, the PSMC's parameter values in effect)."""
    from ..building.components import load
    from ..cosim import scenarios
    from ..cosim.system import with_monitor

    shape = spec.reference.get("shape", "sine")
    scenario = scenarios.for_plant(shape if shape in _SHAPES else "sine", spec, names, names["PSMC"])
    system = scenario.system({f"controller.{k}": v for k, v in gains.items()})
    psmc = {v.name: system.get(f"controller.{v.name}") for v in load(names["PSMC"]).of("parameter")}
    box = {f"box_{x}_{side}": r[i] for x, r in (("q", spec.q_range), ("qd", spec.qd_range), ("u", spec.u_range))
           if r is not None for i, side in enumerate(("low", "high"))}
    return with_monitor(system, box | {"q_limit": divergence_limit(spec)} | dict(monitor or {})), psmc


def divergence_limit(spec):
    """|q| beyond which the run counts as diverged: ten widths of operating_range.q past its
    farther end (the Monitor's q_limit; the run stops there)."""
    lo, hi = spec.q_range
    return max(abs(lo), abs(hi)) + 10.0 * (hi - lo)


def run_premise_loop(spec, names, gains, step, horizon, fmu_dir=None, monitor=None):
    """One run of the loop: (the runner's row: the Monitor's NEEDED outputs, reason; PSMC values)."""
    from ..sweep import runner

    step, horizon = _positive("step", step), _positive("horizon", horizon)
    if step > horizon:
        raise ParameterError(f"step {step:g} s must be <= the horizon {horizon:g} s")
    system, psmc = loop_system(spec, names, gains, monitor)
    loop = runner.make_loop(system, horizon, step, (), NEEDED, fmu_dir)
    return runner.run(loop, 0, {}), psmc


def verify(spec, names, gains, step, horizon, fmu_dir=None):
    """The premise checks (PREMISES order) on one run of the spec's reference loop; when sup |s|
    exceeds B, a second run with the Monitor's s_limit = B finds the first time it did."""
    row, psmc = run_premise_loop(spec, names, gains, step, horizon, fmu_dir)
    found = premise_checks(spec, row, psmc, step)
    bound = found[PREMISES.index("sampled_bound")]
    if bound.holds is False and bound.value is not None and bound.key == "sampled_bound":
        again, _ = run_premise_loop(spec, names, gains, step, horizon, fmu_dir, {"s_limit": bound.value})
        found[PREMISES.index("sampled_bound")] = sampled_bound_premise(spec, row | {"s_exit_time": again["s_exit_time"]},
                                                                       psmc, step)
    return found


# ---------------------------------------------------------------- the checks, from a run's row
def premise_checks(spec, row, psmc, step):
    """PREMISES from a runner row (the Monitor's NEEDED outputs and ``reason``)."""
    failed = not all(math.isfinite(row.get(m, math.nan)) for m in ("min_q", "max_q", "box_exit_time"))
    return [*(range_premise(spec, row, signal, failed) for signal in ("q", "qd", "u")),
            sampled_bound_premise(spec, row, psmc, step, failed), divergence_premise(row)]


def _range(spec, signal):
    return {"q": spec.q_range, "qd": spec.qd_range, "u": spec.u_range}[signal]


def range_premise(spec, row, signal, failed=False):
    """``signal`` stayed inside operating_range.<signal> on every sample of the run: the Monitor's
    box_exit_<signal> (its first sample outside, -1 while none) and min/max of it; the detail says
    whether it was the first signal to leave the box."""
    name = f"premise: {signal} stayed in operating_range.{signal}"
    key = f"range_{signal}"
    r = _range(spec, signal)
    if r is None:
        return PlantCheck(name, None, None, f"not checked: the spec gives no operating_range.{signal}", key)
    if failed:
        return PlantCheck(name, None, None, f"not measured: the run failed ({row.get('reason', '')})", key)
    lo, hi = row[f"min_{signal}"], row[f"max_{signal}"]
    seen = f"{signal} in [{lo:.6g}, {hi:.6g}] on the run, range [{r[0]:g}, {r[1]:g}]"
    exit_t = row[f"box_exit_{signal}"]
    if exit_t >= 0.0 or not (r[0] <= lo and hi <= r[1]):
        first = SIGNALS.get(int(row["box_exit_signal"]))
        order = "first" if first == signal else f"after {first} did (at t = {row['box_exit_time']:.6g} s)"
        at = exit_t if exit_t >= 0.0 else None
        return PlantCheck(name, False, at, f"{signal} left [{r[0]:g}, {r[1]:g}] at t = {exit_t:.6g} s, {order}; {seen}",
                          key, at)
    return PlantCheck(name, True, None, seen, key)


def _sup_b_hat(spec, psmc, row, n=21):
    """sup |b̂| over the box of (q, q̇) the run visited (its min..max of each), the model's values."""
    q = np.linspace(row["min_q"], row["max_q"], n)
    qd = np.linspace(row["min_qd"], row["max_qd"], n)
    values = {sym: psmc[sym.name] for sym in spec.values("model")}
    grid_q, grid_qd = np.meshgrid(q, qd)
    return float(np.max(np.abs(evaluate(spec.b_hat, values, grid_q, grid_qd))))


def sampled_bound_premise(spec, row, psmc, step, failed=False):
    """s reached 0 and sup |s| after reaching <= B (analysis.bounds), as the report's s_bound_rows."""
    name, key = "premise: sup|s| after reaching <= sampled bound B", "sampled_bound"
    if failed or row.get("reason"):
        return PlantCheck(name, None, None, f"not measured: the run did not reach its horizon ({row.get('reason')})",
                          key)
    t_r = row["reaching_time"]
    if not math.isfinite(t_r):
        return PlantCheck(name, False, None, "s never reached 0 on the run (no sign change of s)", key)
    b_hat = _sup_b_hat(spec, psmc, row)
    W = bounds.step_perturbation(step, row["sup_gd"], row["sup_g"], psmc["P"], psmc["D"], psmc["c1"], b_hat,
                                 row["sup_acc"], row["sup_slip"], row["sup_qdd"])
    B = bounds.sampled_bound(step, psmc["k"], psmc["lambda"], W)
    detail = f"sup|s| = {row['sup_s']:.4g} over t >= t_r = {t_r:.6g} s, B = {B:.4g} (W = {W:.4g}, sup|b̂| = {b_hat:.4g})"
    if not math.isfinite(B):
        return PlantCheck(name, None, B, f"not verified: B is infinite (lambda = 0 and W > k h): {detail}", key)
    if row["sup_s"] <= B:
        return PlantCheck(name, True, B, detail, key)
    at = row.get("s_exit_time", -1.0)
    if at is None or not at >= 0.0:  # the time needs a run with s_limit = B (verify makes it)
        return PlantCheck(name, False, B, f"|s| exceeded B after reaching (t_r = {t_r:.6g} s): {detail}", key)
    return PlantCheck(name, False, B, f"|s| exceeded B first at t = {at:.6g} s: {detail}", key, at)


def divergence_premise(row):
    """The run reached its horizon: the Monitor's |q| <= q_limit held and no FMU failed."""
    name, reason = "premise: the run did not diverge", row.get("reason", "")
    if not reason:
        return PlantCheck(name, True, None, "the run reached its horizon", "no_divergence")
    at = row.get("diverged_at", math.nan)
    at = at if isinstance(at, float) and at >= 0 else None
    return PlantCheck(name, False, at, reason, "no_divergence", at)


# ---------------------------------------------------------------- conditions on the run
def on_run(conditions, premises):
    """For each condition, whether the premises it rests on held on the run: [(condition,
    True / False / None, text)], None when a premise was not measured (and none failed)."""
    by_key = {p.key: p for p in premises}
    out = []
    for c in conditions:
        rests = [by_key[k] for k in CONDITION_PREMISES.get(c.key, ()) if k in by_key]
        failed = [p for p in rests if p.holds is False]
        unknown = [p for p in rests if p.holds is None]
        if failed:
            out.append((c, False, "premise FAILED on the run: " + "; ".join(_short(p) for p in failed)))
        elif unknown:
            out.append((c, None, "premise not verified: " + "; ".join(p.detail for p in unknown)))
        else:
            out.append((c, True, "premises held on the run (" + ", ".join(p.key for p in rests) + ")"))
    return out


def _short(p):
    return p.key + (f" at t = {p.at:.6g} s" if p.at is not None else "")


def not_verified(conditions):
    """`on_run` without a run (``--no-run``): every premise not verified."""
    return [(c, None, "premises not verified (--no-run): the verdict holds only while q, qd and u stay in the "
                      "operating range") for c in conditions]


def verdicts(spec, names, gains, step, horizon, fmu_dir=None, run=True):
    """The spec's conditions (checks.evaluate_all, t over [0, horizon]) and, with ``run``, the
    premises on one run: (conditions, premises, on_run rows); premises [] without a run."""
    from ..building.components import load
    from .checks import evaluate_all

    step, horizon = _positive("step", step), _positive("horizon", horizon)
    psmc = {v.name: v.start for v in load(names["PSMC"]).of("parameter")} | spec.controller | dict(gains)
    conditions = evaluate_all(spec, c2=psmc["c2"], k=psmc["k"], D=psmc["D"], P=psmc["P"], step=step, horizon=horizon)
    if not run:
        return conditions, [], not_verified(conditions)
    premises = verify(spec, names, gains, step, horizon, fmu_dir)
    return conditions, premises, on_run(conditions, premises)


def ok(conditions, premises):
    """Exit 0 material: no condition and no premise failed."""
    return all(c.holds is not False for c in (*conditions, *premises))
