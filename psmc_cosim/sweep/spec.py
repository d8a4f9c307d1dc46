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
starts; a problem is a ParameterError naming the file and the key.
"""
from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..cosim import scenarios
from ..errors import ParameterError, PsmcError, check_number
from ..cosim.system import with_monitor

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
CONTROLLERS = ("PSMC", "SMC", "PID")
DISTRIBUTIONS = ("uniform", "scale")
_KEYS = {"scenario", "plant", "controller", "stop", "step", "metrics", "parameters", "monitor", "grid", "monte_carlo"}


@dataclass
class Sweep:
    """A loaded spec: ``system`` (with its Monitor), the horizon, the metrics, and ``runs``:
    one {parameter key: value} per run, in run order (grid point major, draw minor)."""
    path: Path
    system: object
    stop: float
    step: float
    metrics: tuple
    varied: tuple                     # the parameter keys the runs vary (row columns)
    grid: tuple = ()                  # those of them on the grid (the rest are Monte Carlo draws)
    runs: list = field(default_factory=list)
    digest: str = ""                  # identifies the runs: --resume refuses another sweep's file
    scenario: str = "sine"
    parameters: dict = field(default_factory=dict)   # the [parameters] table
    monitor: dict = field(default_factory=dict)      # the [monitor] table


def _fail(path, key, problem):
    raise ParameterError(f"{path}: {key}: {problem}")


def _number(path, key, value, minimum=None, strict=True):
    try:
        return check_number(key, value, minimum=minimum, strict=strict)
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from None


def _count(path, key, value):
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        _fail(path, key, f"must be a whole number >= 0, got {value!r}")
    return value


def _table(path, data, key):
    table = data.get(key, {})
    if not isinstance(table, dict):
        _fail(path, key, f"must be a table, got {table!r}")
    return table


def monitor_groups(metrics):
    """The Monitor input groups (system.MONITOR_GROUPS) beyond tracking that ``metrics`` need."""
    return tuple(g for g, names in METRIC_GROUPS.items() if g != "tracking" and set(names) & set(metrics))


def _base_system(path, data, metrics):
    name = data.get("scenario", "sine")
    controller = data.get("controller", "PSMC")
    if controller not in CONTROLLERS:
        _fail(path, "controller", f"must be one of {', '.join(CONTROLLERS)}, got {controller!r}")
    try:
        if "plant" in data:
            from ..plants.generate import from_file

            spec, components = from_file(path.parent / str(data["plant"]))
            scenario = scenarios.for_plant(name, spec, components, controller)
        else:
            scenario = replace(scenarios.get(name), controller=controller)
        system = scenario.system()
        for key, value in _table(path, data, "parameters").items():
            system.set(key, value)
        return with_monitor(system, _table(path, data, "monitor"), monitor_groups(metrics)), scenario.stop
    except PsmcError as exc:
        raise ParameterError(f"{path}: {exc}") from None


def _grid(path, data):
    grid = _table(path, data, "grid")
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            _fail(path, f"grid.{key}", f"must be a non-empty list of values, got {values!r}")
    return grid


def _draws(path, data, system):
    """(keys, rows): the Monte Carlo values, one row per draw."""
    mc = dict(_table(path, data, "monte_carlo"))
    if not mc:
        return (), [()]
    n = _count(path, "monte_carlo.draws", mc.pop("draws", None))
    seed = _count(path, "monte_carlo.seed", mc.pop("seed", 0))
    if n == 0 or not mc:
        _fail(path, "monte_carlo", "needs draws >= 1 and at least one parameter")
    keys, lows, highs = [], [], []
    for key, dist in mc.items():
        if not isinstance(dist, dict) or len(dist) != 1 or next(iter(dist)) not in DISTRIBUTIONS:
            _fail(path, f"monte_carlo.{key}", f"must be {{uniform = [lo, hi]}} or {{scale = [lo, hi]}}, got {dist!r}")
        (kind, bounds), = dist.items()
        if not isinstance(bounds, list) or len(bounds) != 2:
            _fail(path, f"monte_carlo.{key}.{kind}", f"must be [lo, hi], got {bounds!r}")
        lo, hi = (_number(path, f"monte_carlo.{key}.{kind}", b) for b in bounds)
        if hi < lo:
            _fail(path, f"monte_carlo.{key}.{kind}", f"needs lo <= hi, got [{lo}, {hi}]")
        nominal = float(system.get(key)) if kind == "scale" else 1.0
        keys.append(key)
        lows.append(lo * nominal)
        highs.append(hi * nominal)
    u = np.random.default_rng(seed).random((n, len(keys)))
    values = np.asarray(lows) + u * (np.asarray(highs) - np.asarray(lows))
    return tuple(keys), [tuple(float(x) for x in row) for row in values]


def _metrics(path, data):
    metrics = data.get("metrics", list(METRIC_GROUPS["tracking"]))
    if not isinstance(metrics, list) or not metrics:
        _fail(path, "metrics", f"must be a non-empty list of {', '.join(METRICS)}")
    unknown = [m for m in metrics if m not in METRICS]
    if unknown:
        _fail(path, "metrics", f"unknown {', '.join(map(repr, unknown))}; choose from {', '.join(METRICS)}")
    return tuple(metrics)


STEP = "step"  # the one varied key that is not an instance parameter: the communication step [s]


def _value(path, probe, key, value, stop):
    if key == STEP:
        h = _number(path, "grid.step", value, minimum=0.0)
        if h > stop:
            _fail(path, "grid.step", f"must be <= stop ({stop}), got {h}")
        return h
    return float(probe.set(key, value).get(key))


def _checked(path, system, runs, stop):
    """Every value of every run checked against its declaration (a copy of the System takes
    them); returns the runs with the values as the FMUs take them (named choices as indices)."""
    probe = copy.deepcopy(system)
    checked = []
    for run in runs:
        try:
            checked.append({key: _value(path, probe, key, value, stop) for key, value in run.items()})
        except PsmcError as exc:
            raise ParameterError(f"{path}: {exc}") from None
    return checked


def load(path) -> Sweep:
    """Load and check the sweep spec at ``path``."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ParameterError(f"cannot read the sweep spec {path}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: not valid TOML: {exc}") from None
    unknown = set(data) - _KEYS
    if unknown:
        _fail(path, ", ".join(sorted(unknown)), f"unknown key; the keys are {', '.join(sorted(_KEYS))}")
    metrics = _metrics(path, data)
    system, default_stop = _base_system(path, data, metrics)
    stop = _number(path, "stop", data.get("stop", default_stop), minimum=0.0)
    step = _number(path, "step", data.get("step", 1e-5), minimum=0.0)
    if step > stop:
        _fail(path, "step", f"must be <= stop ({stop}), got {step}")
    grid = _grid(path, data)
    mc_keys, draws = _draws(path, data, system)
    overlap = set(grid) & set(mc_keys)
    if overlap:
        _fail(path, ", ".join(sorted(overlap)), "is both in [grid] and in [monte_carlo]")
    varied = (*grid, *mc_keys)
    if not varied:
        _fail(path, "grid", "nothing to sweep: give a [grid] or a [monte_carlo] table")
    runs = [dict(zip(varied, (*point, *draw))) for point in itertools.product(*grid.values()) for draw in draws]
    runs = _checked(path, system, runs, stop)
    digest = hashlib.sha256(json.dumps([repr(system.parameters), stop, step, runs], sort_keys=True,
                                       default=repr).encode()).hexdigest()[:16]
    return Sweep(path, system, stop, step, metrics, varied, tuple(grid), runs, digest, data.get("scenario", "sine"),
                 dict(_table(path, data, "parameters")), dict(_table(path, data, "monitor")))


def step_of(sweep, run):
    """The communication step of one run: its grid's step, else the spec's."""
    return run.get(STEP, sweep.step)


def steps(stop, step):
    """Communication steps of a run of ``stop`` seconds."""
    return int(math.floor(stop / step + 1e-9))
