r"""The premises of a plant spec's verdicts, verified on one run of its reference loop.

Every condition of `plant_conditions` is evaluated over the spec's operating range (q, $\dot q$, u) and t in
$[0, T]$; the model error $d = (f - \hat f) + (b - \hat b) u + d_{true}$ depends on the state and on u, so the
conditions apply to a run only while the run stays in that range. This
module runs the spec's reference loop once at C speed (the container FMU of reference,
controller, plant and Monitor, on `sweep.runner`'s make_loop/run path; no Python per step) and
checks, from the Monitor's outputs:

* ``range_q``, ``range_qd``, ``range_u``: q, $\dot q$, u stayed inside operating_range.{q, qd, u}
  on every sample (the Monitor's box: ``box_exit_<x>`` each signal's first sample outside,
  box_exit_time/box_exit_signal the first to leave, ``min_<x>``, ``max_<x>``);
* ``sampled_bound``: s reached 0 and $\sup \lvert s \rvert \le B$ after reaching, the sampled-data band of
  `analysis.bounds` ($B$ = ``sampled_bound(h, k, lam, W)``, $W$ = ``step_perturbation(...)`` from the
  Monitor's sup_gd, sup_g, sup_acc, sup_slip, sup_qdd, and $\hat b = \sup \lvert \hat b \rvert$ over the box
  [min_q, max_q] x [min_qd, max_qd] the run visited), as the report's s_bound_rows; when it
  fails, a second run with the Monitor's ``s_limit`` = $B$ gives the first time $\lvert s \rvert > B$ (s_exit_time);
* ``no_divergence``: $\lvert q \rvert \le$ q_limit (ten widths of operating_range.q past its farther end,
  `divergence_limit`) held and no FMU failed.

Per coordinate: each premise holds when it holds for every coordinate i, read from the
Monitor's per-coordinate outputs ``<metric>[i]`` (n-DOF contract section 4; plain ``<metric>``
for $n = 1$, `gains.element_name`): $q_i$, $\dot q_i$, $u_i$ within operating_range row i, and
$\sup \lvert s_i \rvert \le B_i$, the sampled bound of coordinate i from its own Monitor numbers, gains
($c_{1,i}, k_i, \lambda_i, P_i, D_i$) and $\hat b_i = \sup \sum_j \lvert \hat B_{ij} \rvert$ over the visited box
($n = 1$: $\sup \lvert \hat b \rvert$). A failed premise names the
coordinates that failed and, in ``at``, the earliest time; ``coordinates`` has each one's row.
For $n = 1$ every text and number is the scalar one.

`verify` (for ``psmc check --plant`` and ``psmc tune``) returns one `PlantCheck` per premise, in PREMISES
order: ``holds`` True / False / None (not measured: e.g. no operating_range.u, or a run that stopped
early for the sampled bound), ``at`` the time [s] it first failed, ``value`` (the exit or divergence
time; B for the sampled bound) and ``detail`` naming the signal and the time. `on_run` says for each
condition whether the premises it rests on (CONDITION_PREMISES) held; `verdicts` is
`plant_conditions.evaluate_all` and `verify` in one call (`overall.ok(conditions, premises)`: whether
none failed). Bad gains, step or horizon raise ParameterError before any run; a run that diverges or
whose FMU fails is a failed ``no_divergence`` premise, never an exception.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING


from ..analysis import bounds
from ..building.components import load
from ..cosim import scenarios
from ..cosim.system import with_monitor
from ..errors import ParameterError
from ..plants.numeric import gain, view
from ..plants.slices import slices_of
from ..plants.tube import stated_margins
from ..sweep import runner
from ..sweep.columns import box_exit_text, decode_box_exit_signal
from .gains import declared_defaults, effective_gains, element_gains, element_name
from ..plants.symbols import prefix
from . import slice_premises
from .plant_conditions import PlantCheck, coordinate_rows, evaluate_all
from .visited import b_hat_abs, sup_b_hat

if TYPE_CHECKING:
    from pathlib import Path

    from ..cosim.system import System
    from ..plants.spec import PlantSpec

    OnRun = list[tuple[PlantCheck, bool | None, str]]

DEFAULT_HORIZON = 10.0  # [s]: the scenarios' horizon and the t range the conditions sample
"""The run's horizon $T$ [s] unless given: the scenarios' horizon and the t range $[0, T]$ the conditions sample."""
PREMISES = ("range_q", "range_qd", "range_u", "sampled_bound", "no_divergence")
r"""The premises' keys, in the order `verify` returns them: q, $\dot q$, u in the operating range,
$\sup \lvert s \rvert \le B$, no divergence."""
NEEDED = ("min_q", "max_q", "min_qd", "max_qd", "min_u", "max_u", "box_exit_time", "box_exit_signal", "box_exit_q",
          "box_exit_qd", "box_exit_u", "s_exit_time",
          "reaching_time", "sup_s", "sup_gd", "sup_g", "sup_acc", "sup_slip", "sup_qdd", "diverged_at")
SCALAR_METRICS = ("box_exit_time", "box_exit_signal", "diverged_at")  # one per run, not per coordinate
# The premises each condition of plant_conditions.evaluate_all rests on (by the condition's key).
CONDITION_PREMISES = {
    "sign": ("range_q", "range_qd", "no_divergence"),
    "b_hat": ("range_q", "range_qd", "no_divergence"),
    "dfhat1_dx4": ("range_q", "range_qd", "no_divergence"),
    "conditioning": ("range_q", "range_qd", "no_divergence"),
    "reaching": ("range_q", "range_qd", "range_u", "no_divergence"),
    "sampling": ("sampled_bound", "no_divergence"),
}
_SHAPES = ("sine", "gap", "square")


def needed(n):
    """NEEDED with every per-coordinate metric named for each of n coordinates."""
    return tuple(m if m in SCALAR_METRICS else element_name(m, i, n) for m in NEEDED
                 for i in range(1 if m in SCALAR_METRICS else n))


def _positive(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
        raise ParameterError(f"{name} must be a positive finite number, got {value!r}")
    return float(value)


def loop_system(spec: PlantSpec, names: dict[str, str], gains: dict[str, float],
                monitor: dict[str, float] | None = None) -> tuple[System, dict[str, float]]:
    """The spec's reference loop with its PSMC and the Monitor's box on the operating range.

    Args:
        spec: The plant spec (`plants.load.load`).
        names: The spec's component names (`plants.generate.register`).
        gains: PSMC parameter values by name (the rest: the scenario's).
        monitor: More Monitor parameters by name (an s_limit, say), or None.

    Returns:
        ``(system, psmc)``: the loop with its Monitor, and the PSMC's parameter values in effect.
    """
    shape = spec.reference.get("shape", "sine")
    scenario = scenarios.for_plant(shape if shape in _SHAPES else "sine", spec, names, names["PSMC"])
    system = scenario.system({f"controller.{k}": v for k, v in element_gains(gains, view(spec).n).items()})
    psmc = {v.name: system.get(f"controller.{v.name}") for v in load(names["PSMC"]).of("parameter")}
    nv = view(spec)
    boxed = ("q", "qd") if getattr(spec, "switching", False) else ("q", "qd", "u")      # u's switching set: slice_premises
    box = {element_name(f"box_{x}_{side}", c, nv.n): float(r[c][i]) for x in boxed if (r := nv.ranges[x]) is not None
           for c in range(nv.n) for i, side in enumerate(("low", "high"))}
    limits = {element_name("q_limit", c, nv.n): divergence_limit(spec, c) for c in range(nv.n)}
    return with_monitor(system, box | limits | dict(monitor or {})), psmc


def divergence_limit(spec, i=0):
    """|q_i| beyond which the run counts as diverged: ten widths of operating_range.q (row i)
    past its farther end (the Monitor's q_limit; the run stops there)."""
    lo, hi = (float(x) for x in view(spec).ranges["q"][i])
    return max(abs(lo), abs(hi)) + 10.0 * (hi - lo)


def run_premise_loop(spec, names, gains, step, horizon, fmu_dir=None, monitor=None, slices=None):
    """One run of the loop: (the runner's row: the Monitor's NEEDED outputs, reason; PSMC values); with the
    spec's ``slices``, traced, with each coordinate's exit from its slices (`slice_premises.traced_row`)."""
    step, horizon = _positive("step", step), _positive("horizon", horizon)
    if step > horizon:
        raise ParameterError(f"step {step:g} s must be <= the horizon {horizon:g} s")
    system, psmc = loop_system(spec, names, gains, monitor)
    loop = runner.make_loop(system, horizon, step, (), NEEDED, fmu_dir)
    return (runner.run(loop, 0, {}) if slices is None else
            slice_premises.traced_row(loop, slices, slice_premises.switching_of(spec, psmc, step))), psmc


def verify(spec: PlantSpec, names: dict[str, str], gains: dict[str, float], step: float, horizon: float,
           fmu_dir: str | Path | None = None) -> list[PlantCheck]:
    r"""The premise checks (PREMISES order) on one run of the spec's reference loop; when $\sup \lvert s \rvert$
    exceeds $B$, a second run with the Monitor's ``s_limit`` = $B$ finds the first time it did.

    Args:
        spec: the plant spec (`plants.load.load`).
        names: the spec's component names (`plants.generate.register`).
        gains: PSMC parameter values by name; the rest are the spec's [controller] defaults, then the FMU's.
        step: the communication step $h$ [s].
        horizon: the run's length $T$ [s].
        fmu_dir: the folder the FMUs are built into (None: the default build folder).

    Returns:
        One `PlantCheck` per premise, in PREMISES order.
    """
    slices = slices_of(spec)
    row, psmc = run_premise_loop(spec, names, gains, step, horizon, fmu_dir, slices=slices)
    found = premise_checks(spec, row, psmc, step, slices)
    bound = found[PREMISES.index("sampled_bound")]
    if bound.holds is False and bound.value is not None and bound.key == "sampled_bound":
        n = view(spec).n
        limits = {element_name("s_limit", i, n): b for i, b in enumerate(sampled_bounds(spec, row, psmc, step))}
        again, _ = run_premise_loop(spec, names, gains, step, horizon, fmu_dir, limits)
        exits = {element_name("s_exit_time", i, n): again[element_name("s_exit_time", i, n)] for i in range(n)}
        found[PREMISES.index("sampled_bound")] = sampled_bound_premise(spec, row | exits, psmc, step)
    return found


# ---------------------------------------------------------------- the checks, from a run's row
def premise_checks(spec, row, psmc, step, slices=None):
    """PREMISES from a runner row (the Monitor's needed(n) outputs, ``reason``; ``slices``: `range_premise`)."""
    n = view(spec).n
    needed_here = (element_name("min_q", 0, n), element_name("max_q", 0, n), "box_exit_time")
    failed = not all(math.isfinite(row.get(m, math.nan)) for m in needed_here)
    return [*(range_premise(spec, row, signal, failed, slices) for signal in ("q", "qd", "u")),
            sampled_bound_premise(spec, row, psmc, step, failed), divergence_premise(row)]


def _combine(nv, name, key, found):
    """One premise from its per-coordinate PlantChecks ``found``: it holds where every coordinate
    does, the detail names each one (failures first; one coordinate: its own detail) and ``at`` is
    the earliest failure."""
    rows = ({"coordinate": nv.coordinates[i], "holds": c.holds, "value": c.value} for i, c in enumerate(found))
    states = [c.holds for c in found]
    holds = False if False in states else None if None in states else True
    order = sorted(range(nv.n), key=lambda i: (found[i].holds is not False, found[i].holds is not None, i))
    detail = "; ".join(f"{prefix(i, nv.coordinates)}{found[i].detail}" for i in order)
    times = [c.at for c in found if c.holds is False and c.at is not None]
    values = [c.value for c in found if c.value is not None]
    value = min(times) if key.startswith("range_") and times else max(values) if values else None
    return PlantCheck(name, holds, value, detail, key, min(times) if times else None, coordinate_rows(nv.n, rows))


def range_premise(spec, row, signal, failed=False, slices=None):
    """``signal`` stayed inside ``operating_range.<signal>`` on every sample of the run, for every
    coordinate: the Monitor's ``box_exit_<signal>[i]`` (its first sample outside, -1 while none)
    and min/max of it; the detail says whether it was the first signal to leave the box. With the spec's
    ``slices``, each sample also in its slice's box (the row's ``slice_exit_<signal>[i]``)."""
    nv = view(spec)
    name = f"premise: {signal} stayed in operating_range.{signal}"
    key = f"range_{signal}"
    r = nv.ranges[signal]
    if r is None:
        return PlantCheck(name, None, None, f"not checked: the spec gives no operating_range.{signal}", key)
    if failed:
        return PlantCheck(name, None, None, f"not measured: the run failed ({row.get('reason', '')})", key)
    hint = widen_hint(stated_margins(getattr(spec, "path", None)), signal)
    found = [_range_one(row, signal, name, key, r[i], i, nv.n, hint) for i in range(nv.n)]
    return _combine(nv, name, key, slice_premises.in_slices(found, row, signal, slices, hint))



def widen_hint(margins, signal):
    """What to widen when ``signal`` left its range: the import's margin (``margins``, the spec's
    stated `tube.Margins`) or, for a hand-written spec, ``operating_range.<signal>``."""
    if margins is None:
        return f"widen operating_range.{signal}"
    kind = "relative" if signal == "u" else "absolute"
    return f"widen --margin {signal} of psmc plant import (now {getattr(margins, signal):g}, {kind})"


def _range_one(row, signal, name, key, r, i, n, hint="widen the range"):
    lo, hi = row[element_name(f"min_{signal}", i, n)], row[element_name(f"max_{signal}", i, n)]
    seen = f"{signal} in [{lo:.6g}, {hi:.6g}] on the run, range [{r[0]:g}, {r[1]:g}]"
    exit_t = row[element_name(f"box_exit_{signal}", i, n)]
    if exit_t >= 0.0 or not (r[0] <= lo and hi <= r[1]):
        first_signal, first_i = decode_box_exit_signal(row["box_exit_signal"], n)
        first = box_exit_text(row["box_exit_signal"], n)
        first_here = first_signal == signal and first_i in (None, i + 1) and exit_t == row["box_exit_time"]
        order = "first" if first_here else f"after {first} did (at t = {row['box_exit_time']:.6g} s)"
        at = exit_t if exit_t >= 0.0 else None
        return PlantCheck(name, False, at, f"{signal} left [{r[0]:g}, {r[1]:g}] at t = {exit_t:.6g} s, {order}: "
                                           f"{hint}; {seen}", key, at)
    return PlantCheck(name, True, None, seen, key)


def sampled_bounds(spec, row, psmc, step):
    """B_i per coordinate (analysis.bounds.sampled_bound of the coordinate's own Monitor numbers
    and gains, W coupled through B̂ for several coordinates), from a row whose run reached its horizon."""
    n = view(spec).n
    b_abs = b_hat_abs(spec, psmc, row) if n > 1 else None
    return [_bound_one(row, psmc, step, sup_b_hat(spec, psmc, row, i=i), i, n, b_abs)[0] for i in range(n)]


def _bound_one(row, psmc, step, b_hat, i, n, b_abs=None):
    """(B, W) of coordinate i; with ``b_abs`` (several coordinates) W is the coupled one."""
    every = {k: [row[element_name(k, j, n)] for j in range(n)] for k in bounds.EVERY_COORDINATE}
    g = {k: float(gain(psmc, k, n)[i]) for k in ("c1", "k", "lambda")}
    W = bounds.coordinate_perturbation(step, i, row[element_name("sup_gd", i, n)], row[element_name("sup_g", i, n)], every,
                                       gain(psmc, "P", n), gain(psmc, "D", n), g["c1"], b_hat, b_abs)
    return bounds.sampled_bound(step, g["k"], g["lambda"], W), W


def sampled_bound_premise(spec, row, psmc, step, failed=False):
    """s_i reached 0 and sup |s_i| after reaching <= B_i (analysis.bounds) for every coordinate,
    as the report's s_bound_rows."""
    nv = view(spec)
    name, key = "premise: sup|s| after reaching <= sampled bound B", "sampled_bound"
    if failed or row.get("reason"):
        return PlantCheck(name, None, None, f"not measured: the run did not reach its horizon ({row.get('reason')})",
                          key)
    found = []
    b_abs = b_hat_abs(spec, psmc, row) if nv.n > 1 else None
    for i in range(nv.n):
        t_r = row[element_name("reaching_time", i, nv.n)]
        if not math.isfinite(t_r):
            found.append(PlantCheck(name, False, None, "s never reached 0 on the run (no sign change of s)", key))
            continue
        found.append(_bound_check(name, key, row, psmc, step, sup_b_hat(spec, psmc, row, i=i), t_r, i, nv.n, b_abs))
    return _combine(nv, name, key, found)


def _bound_check(name, key, row, psmc, step, b_hat, t_r, i, n, b_abs=None):
    B, W = _bound_one(row, psmc, step, b_hat, i, n, b_abs)
    sup_s = row[element_name("sup_s", i, n)]
    detail = f"sup|s| = {sup_s:.4g} over t >= t_r = {t_r:.6g} s, B = {B:.4g} (W = {W:.4g}, sup|b̂| = {b_hat:.4g})"
    if not math.isfinite(B):
        return PlantCheck(name, None, B, f"not verified: B is infinite (lambda = 0 and W > k h): {detail}", key)
    if sup_s <= B:
        return PlantCheck(name, True, B, detail, key)
    at = row.get(element_name("s_exit_time", i, n), -1.0)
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
def on_run(conditions: list[PlantCheck], premises: list[PlantCheck]) -> OnRun:
    """For each condition, whether the premises it rests on (`CONDITION_PREMISES`) held on the run.

    Args:
        conditions: The condition checks (`plant_conditions.evaluate_all` or `proved.prove_all`).
        premises: The premise checks of one run (`verify`).

    Returns:
        ``[(condition, held, text)]``: held is True, False, or None when a premise was not
        measured (and none failed); text names the premises.
    """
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


def not_verified(conditions: list[PlantCheck]) -> OnRun:
    """`on_run` without a run (``--no-run``): every premise not verified.

    Args:
        conditions: The condition checks.

    Returns:
        ``[(condition, None, text)]``, one per condition.
    """
    return [(c, None, "premises not verified (--no-run): the verdict holds only while q, qd and u stay in the "
                      "operating range") for c in conditions]


def verdicts(spec: PlantSpec, names: dict[str, str], gains: dict[str, float], step: float, horizon: float,
             fmu_dir: str | Path | None = None, run: bool = True,
             budget: float | None = None) -> tuple[list[PlantCheck], list[PlantCheck], OnRun]:
    """The spec's conditions (plant_conditions.evaluate_all, t over [0, horizon]; with ``budget`` seconds,
    proved.prove_all) and, with ``run``, the premises on one run: (conditions, premises, on_run rows);
    premises [] without a run.

    Args:
        spec: the plant spec (`plants.load.load`).
        names: the spec's component names (`plants.generate.register`).
        gains: PSMC parameter values by name (`gains.effective_gains` fills in the rest).
        step: the communication step $h$ [s], $> 0$.
        horizon: the horizon $T$ [s], $> 0$: the conditions' t range $[0, T]$ and the run's length.
        fmu_dir: the folder the FMUs are built into (None: the default build folder).
        run: whether to run the loop and verify the premises (False: every premise not verified).
        budget: seconds for `proved.prove_all` to prove the conditions (None: sampled by `plant_conditions.evaluate_all`).

    Returns:
        ``(conditions, premises, rows)``: the PlantChecks of the conditions, those of the premises ([] without a run),
        and the `on_run` rows (condition, True / False / None, text).
    """
    step, horizon = _positive("step", step), _positive("horizon", horizon)
    n = view(spec).n
    psmc = effective_gains(spec, declared_defaults(names), gains)
    c2, k, D, P = (gain(psmc, g, n) for g in ("c2", "k", "D", "P"))
    if budget is None:
        conditions = evaluate_all(spec, c2=c2, k=k, D=D, P=P, step=step, horizon=horizon)
    else:
        from .proved import prove_all
        conditions = prove_all(spec, c2=c2, k=k, D=D, P=P, step=step, horizon=horizon, budget=budget,
                               slices=slices_of(spec))
    if not run:
        return conditions, [], not_verified(conditions)
    premises = verify(spec, names, gains, step, horizon, fmu_dir)
    return conditions, premises, on_run(conditions, premises)
