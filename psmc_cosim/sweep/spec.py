"""A sweep spec (TOML) and its runs: a scenario's closed loop, a grid and/or seeded Monte
Carlo draws over instance parameters, and the Monitor metrics to keep.

    scenario = "sine"            # psmc_cosim.cosim.scenarios (sine, gap, square, faults)
    plant = "plants/maglev.toml" # optional: a plant spec (relative to this file)
    controller = "PSMC"          # PSMC, SMC or PID
    stop = 2.0                   # s
    step = 1e-5                  # s
    metrics = ["max_e1", "sup_s"]  # default: the tracking metrics (spec.METRIC_GROUPS)

    [parameters]                 # the same for every run
    "controller.k" = 1e5
    [monitor]                    # Monitor FMU parameters
    t0 = 1.0
    [grid]                       # every combination
    "controller.c1" = [2500.0, 10000.0]
    step = [1e-5, 5e-5]          # the communication step may be varied too
    [monte_carlo]                # draws per grid point, reproducible from the seed
    draws = 8
    seed = 1
    "plant.m0" = {scale = [0.7, 1.3]}     # nominal * U(0.7, 1.3)
    "plant.d_amp" = {uniform = [0, 5]}   # U(0, 5)

Every value of every run is checked against the parameter's declaration before any run
starts, per axis (each grid value; each Monte Carlo range's ends); a problem is a
ParameterError naming the file and the key. The runs are made when asked for (``Runs``), so
that a spec's size costs no memory; sizes.py counts and limits them.
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

from ..cosim import scenarios
from ..errors import PsmcError
from ..cosim.system import with_monitor
from ..specfile import SpecFile
from . import columns
from .runs import STEP, Draws, Runs

if TYPE_CHECKING:
    from .sizes import Size

# The Monitor outputs a run can keep (row columns), by the Monitor input group they need
# (system.MONITOR_GROUPS): a sweep connects only the groups of its metrics.
METRIC_GROUPS = {
    "tracking": ("max_e1", "max_error", "reaching_time", "sup_s", "jumps", "overshoot", "settling_time", "unsettled",
                 "chattering_u", "chattering_q", "chattering_p", "peak_u"),
    "bound": ("sup_d", "sup_g", "sup_gd", "sup_qdd", "sup_acc", "sup_slip", "sup_w", "kappa", "sup_e1_settled",
              "max_dfhat1_dx2"),
    "fault": ("fault_error", "recovery_overshoot", "recovery_settling", "recovery_force", "peak_contact", "noise_q_std",
              "noise_qd_std"),
    "range": ("min_q", "max_q", "min_qd", "max_qd", "min_u", "max_u", "box_exit_time", "box_exit_signal", "box_exit_q",
              "box_exit_qd", "box_exit_u", "s_exit_time"),
}
METRICS = tuple(m for names in METRIC_GROUPS.values() for m in names)
"""Every metric a run can keep, the Monitor outputs of METRIC_GROUPS in order."""
CONTROLLERS = ("PSMC", "SMC", "PID")
"""The controllers a sweep spec may name."""
DISTRIBUTIONS = ("uniform", "scale")
"""The Monte Carlo distributions: ``uniform = [lo, hi]`` draws the value, ``scale = [lo, hi]`` multiplies the nominal by a draw."""
_KEYS = {"scenario", "plant", "controller", "stop", "step", "metrics", "parameters", "monitor", "grid", "monte_carlo"}


@dataclass
class Sweep:
    """A loaded spec: ``system`` (with its Monitor), the horizon, the metrics, and ``runs``:
    one {parameter key: value} per run, in run order (grid point major, draw minor)."""
    path: Path
    """The spec file."""
    system: object
    """The scenario's loop with its Monitor (a `cosim.system.System`)."""
    stop: float
    """Each run's horizon (s)."""
    step: float
    """The communication step (s), unless the grid varies it."""
    metrics: tuple
    """The row's metric columns (columns.expand: per coordinate and aggregate)."""
    varied: tuple
    """The parameter keys the runs vary (row columns)."""
    grid: tuple = ()
    """Those of them on the grid (the rest are Monte Carlo draws)."""
    runs: Sequence = field(default_factory=list)
    """One {parameter key: value} per run (`Runs`: made when asked for)."""
    digest: str = ""
    """Identifies the runs: ``--resume`` refuses another sweep's file."""
    scenario: str = "sine"
    """The scenario the loop is."""
    parameters: dict = field(default_factory=dict)
    """The [parameters] table."""
    monitor: dict = field(default_factory=dict)
    """The [monitor] table."""


def monitor_groups(metrics):
    """The Monitor input groups (system.MONITOR_GROUPS) beyond tracking that ``metrics`` need."""
    return tuple(g for g, names in METRIC_GROUPS.items() if g != "tracking" and set(names) & set(metrics))


def _base_system(f, metrics):
    data = f.data
    name = data.get("scenario", "sine")
    controller = data.get("controller", "PSMC")
    f.choice("controller", controller, CONTROLLERS)
    try:
        if "plant" in data:
            from ..plants.generate import from_file

            spec, components = from_file(f.path.parent / str(data["plant"]))
            scenario = scenarios.for_plant(name, spec, components, controller)
        else:
            scenario = replace(scenarios.get(name), controller=controller)
        system = scenario.system()
        for key, value in f.table("parameters").items():
            system.set(key, value)
        return with_monitor(system, f.table("monitor"), monitor_groups(metrics)), scenario.stop
    except PsmcError as exc:
        f.fail_with(exc)


def _grid(f):
    grid = f.table("grid")
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            f.fail(f"grid.{key}", f"must be a non-empty list of values, got {values!r}")
    return grid


def _draws(f, system):
    """The Monte Carlo draws of the spec (one empty draw without a [monte_carlo] table)."""
    mc = dict(f.table("monte_carlo"))
    if not mc:
        return Draws()
    n = f.count("monte_carlo.draws", mc.pop("draws", None))
    seed = f.count("monte_carlo.seed", mc.pop("seed", 0))
    if n == 0 or not mc:
        f.fail("monte_carlo", "needs draws >= 1 and at least one parameter")
    keys, lows, highs = [], [], []
    for key, dist in mc.items():
        if not isinstance(dist, dict) or len(dist) != 1 or next(iter(dist)) not in DISTRIBUTIONS:
            f.fail(f"monte_carlo.{key}", f"must be {{uniform = [lo, hi]}} or {{scale = [lo, hi]}}, got {dist!r}")
        (kind, bounds), = dist.items()
        if key == STEP:
            f.fail(f"monte_carlo.{key}", "the communication step can be varied on the [grid], not drawn")
        if not isinstance(bounds, list) or len(bounds) != 2:
            f.fail(f"monte_carlo.{key}.{kind}", f"must be [lo, hi], got {bounds!r}")
        lo, hi = (f.number(f"monte_carlo.{key}.{kind}", b) for b in bounds)
        if hi < lo:
            f.fail(f"monte_carlo.{key}.{kind}", f"needs lo <= hi, got [{lo}, {hi}]")
        nominal = _nominal(f, system, f"monte_carlo.{key}.{kind}", key) if kind == "scale" else 1.0
        keys.append(key)
        lows.append(lo * nominal)
        highs.append(hi * nominal)
    return Draws(keys, lows, highs, n, seed)


def _nominal(f, system, where, key):
    """The value ``scale`` multiplies: the parameter's, or an array's common value (an array
    whose elements differ has no one nominal: scale its elements one by one)."""
    try:
        value = system.get(key)
    except PsmcError as exc:
        f.fail_with(exc, where)
    if isinstance(value, list):
        if len(set(value)) != 1:
            f.fail(where, f"{key} has elements {value}: scale needs one nominal; draw its elements "
                          f"{key}[1] .. {key}[{len(value)}] one by one")
        value = value[0]
    return float(value)


def _metrics(f):
    metrics = f.data.get("metrics", list(METRIC_GROUPS["tracking"]))
    if not isinstance(metrics, list) or not metrics:
        f.fail("metrics", f"must be a non-empty list of {', '.join(METRICS)}")
    unknown = [m for m in metrics if m not in METRICS]
    if unknown:
        f.fail("metrics", f"unknown {', '.join(map(repr, unknown))}; choose from {', '.join(METRICS)}")
    return tuple(metrics)


def _value(f, probe, key, value, stop):
    if key == STEP:
        h = f.number("grid.step", value, minimum=0.0)
        if h > stop:
            f.fail("grid.step", f"must be <= stop ({stop}), got {h}")
        return h
    if isinstance(value, list | dict):
        f.fail(f"grid.{key}", f"each value must be a number (a scalar sets every element of an array), got {value!r}")
    got = probe.set(key, value).get(key)
    return float(got[0] if isinstance(got, list) else got)


def _checked_grid(f, system, grid, stop):
    """Every value of every grid axis checked against its declaration (a copy of the System
    takes them): {key: the values as the FMUs take them (named choices as indices)}."""
    probe = copy.deepcopy(system)
    try:
        return {key: tuple(_value(f, probe, key, v, stop) for v in values) for key, values in grid.items()}
    except PsmcError as exc:
        f.fail_with(exc)


def _check_draws(f, system, draws):
    """The Monte Carlo ranges checked against the declarations: a draw lies in [lo, hi] of its
    key (a convex set in the declared interval when both ends are), and one draw in between
    (an integer parameter refuses a fractional draw)."""
    probe = copy.deepcopy(system)
    inner = draws[0] if draws.keys else ()
    try:
        for key, lo, hi, mid in zip(draws.keys, draws.lows, draws.highs, inner):
            for x in (lo, hi, mid):
                probe.set(key, float(x))
    except PsmcError as exc:
        f.fail_with(exc)


def load(path: str | Path) -> Sweep:
    """Load and check a sweep spec.

    Args:
        path: The TOML file.

    Returns:
        The loaded sweep (ParameterError names the file, the key and the problem otherwise).
    """
    f = SpecFile.open(path, "sweep spec")
    data = f.data
    f.only_keys(data, "", _KEYS)
    metrics = _metrics(f)
    system, default_stop = _base_system(f, metrics)
    stop = f.number("stop", data.get("stop", default_stop), minimum=0.0)
    step = f.number("step", data.get("step", 1e-5), minimum=0.0)
    if step > stop:
        f.fail("step", f"must be <= stop ({stop}), got {step}")
    grid = _grid(f)
    draws = _draws(f, system)
    overlap = set(grid) & set(draws.keys)
    if overlap:
        f.fail(", ".join(sorted(overlap)), "is both in [grid] and in [monte_carlo]")
    varied = (*grid, *draws.keys)
    if not varied:
        f.fail("grid", "nothing to sweep: give a [grid] or a [monte_carlo] table")
    _check_draws(f, system, draws)
    runs = Runs(_checked_grid(f, system, grid, stop), draws)
    digest = hashlib.sha256(json.dumps([repr(system.parameters), stop, step, runs.describe()], sort_keys=True,
                                       default=repr).encode()).hexdigest()[:16]
    metrics = columns.expand(metrics, system.component("monitor").n)
    return Sweep(f.path, system, stop, step, metrics, varied, tuple(grid), runs, digest, data.get("scenario", "sine"),
                 dict(f.table("parameters")), dict(f.table("monitor")))


def step_of(sweep, run):
    """The communication step of one run: its grid's step, else the spec's."""
    return run.get(STEP, sweep.step)


def steps(stop, step):
    """Communication steps of a run of ``stop`` seconds."""
    return int(math.floor(stop / step + 1e-9))


def step_counts(sweep):
    """{communication step: number of runs at it}, from the axes (a list of runs is counted)."""
    if isinstance(sweep.runs, Runs):
        return sweep.runs.steps(sweep.step)
    out = {}
    for run in sweep.runs:
        out[step_of(sweep, run)] = out.get(step_of(sweep, run), 0) + 1
    return out


def size(sweep: Sweep, max_runs: int | None = None, max_steps: int | None = None) -> Size:
    """The sweep's runs and steps counted (sizes.check), from its axes.

    Args:
        sweep: The loaded sweep.
        max_runs: The most runs allowed (None: sizes.MAX_RUNS).
        max_steps: The most steps allowed (None: sizes.MAX_STEPS).

    Returns:
        The counts.

    Raises:
        ParameterError: beyond a limit.
    """
    from . import sizes

    runs = sweep.runs
    per_step = step_counts(sweep)
    counts = {h: steps(sweep.stop, h) for h in per_step}
    return sizes.check(len(runs), max(counts.values(), default=0), sum(counts[h] * n for h, n in per_step.items()),
                       max_runs=sizes.MAX_RUNS if max_runs is None else max_runs,
                       max_steps=sizes.MAX_STEPS if max_steps is None else max_steps, what=str(sweep.path))
