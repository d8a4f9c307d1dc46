"""A tune spec (TOML): the loop, the parameters to search, the scenarios one trial runs, the
objectives and the constraints, each a Monitor metric on a named scenario.

    controller = "PSMC"              # PSMC, SMC or PID
    plant = "plants/maglev.toml"     # optional: a plant spec (relative to this file)
    step = 1e-5                      # s, the communication step of every scenario
    trials = 100                     # default of --trials
    sampler = "tpe"                  # tpe, cmaes (one objective) or nsga2
    seed = 1                         # the sampler's seed
    dmax = 50.0                      # optional: |d| bound for the reaching condition (built-in plant)
    [parameters]                     # the same in every scenario
    "controller.k" = 1e5
    [search]                         # the parameters a trial sets: any instance parameter
    "controller.c1" = {low = 1e3, high = 1e6, log = true}
    "controller.c2" = {low = 10.0, high = 1e4, log = true}
    [scenarios.gap]                  # a named run of a trial; `scenario` defaults to its name
    stop = 7.0
    parameters = {"reference.gap_start" = 3.0}
    monitor = {window = 2.0}         # Monitor FMU parameters
    [[objectives]]
    scenario = "gap"
    metric = "overshoot"             # a Monitor metric (sweep.spec.METRICS)
    direction = "minimize"           # or "maximize"
    [[constraints]]
    scenario = "sine"
    metric = "max_e1"
    at_most = 1e-4                   # or at_least = ...

Everything is checked before any trial runs; a problem is a ParameterError naming the file
and the key. The digest identifies what a trial measures (not the trial count): --resume
refuses a study made from another spec.
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

from ..cosim import scenarios
from ..errors import ParameterError, PsmcError
from ..cosim.system import with_monitor
from ..specfile import SpecFile
from ..plants.symbols import wording
from ..sweep import columns
from ..sweep.spec import CONTROLLERS, METRIC_GROUPS, METRICS, monitor_groups, steps

SAMPLERS = ("tpe", "cmaes", "nsga2")
"""The spec's ``sampler`` choices (TPE, CMA-ES, NSGA-II)."""
DIRECTIONS = ("minimize", "maximize")
"""An objective's ``direction`` choices."""
BOUNDS = ("at_most", "at_least")
"""A constraint's kinds of bound."""
_KEYS = {"controller", "plant", "step", "trials", "sampler", "seed", "dmax", "parameters", "search", "scenarios",
         "objectives", "constraints"}
_SCENARIO_KEYS = {"scenario", "stop", "parameters", "monitor"}


@dataclass(frozen=True)
class Param:
    """A searched parameter: ``low <= x <= high``, sampled in log x when ``log``."""
    key: str
    """The parameter as ``--set`` names it (``instance.param``)."""
    low: float
    """The lowest value."""
    high: float
    """The highest value."""
    log: bool = False
    """Sample log x uniformly."""
    integer: bool = False
    """A whole-number parameter."""


@dataclass(frozen=True)
class Run:
    """One scenario of a trial: its System (with its Monitor), horizon and the metrics it keeps."""
    name: str
    """The run's name in the spec ([scenarios.NAME])."""
    scenario: str
    """The scenario it runs (`cosim.scenarios.SCENARIOS`)."""
    system: object
    """Its System, with its Monitor."""
    stop: float
    """Its horizon (s)."""
    metrics: tuple
    """The metrics it keeps (Monitor metric names)."""
    parameters: dict
    """The fixed parameters of this run (spec-wide and its own): ``--set`` of its command."""


@dataclass(frozen=True)
class Goal:
    """An objective (``bound`` None, ``sense`` minimize/maximize) or a constraint (``sense``
    at_most/at_least ``bound``) on a metric of a run."""
    scenario: str
    """The run's name."""
    metric: str
    """The metric of that run."""
    sense: str
    """minimize or maximize (an objective); at_most or at_least (a constraint)."""
    bound: float | None = None
    """The constraint's bound; None for an objective."""

    @property
    def column(self) -> str:
        """The row column of the metric: ``run.metric``."""
        return f"{self.scenario}.{self.metric}"

    def violation(self, value: float) -> float:
        r"""Optuna's constraint value: $\le 0$ where the constraint holds.

        Args:
            value: The metric's value in a trial.

        Returns:
            ``value - bound`` for at_most, ``bound - value`` for at_least.
        """
        return value - self.bound if self.sense == "at_most" else self.bound - value

    def __str__(self):
        if self.bound is None:
            return f"{self.sense} {self.column}"
        return f"{self.column} {'<=' if self.sense == 'at_most' else '>='} {self.bound:g}"


@dataclass(frozen=True)
class Tune:
    """A loaded tune spec (`load`)."""
    path: Path
    """The spec file."""
    controller: str
    """The controller component (``PSMC`` or ``SMC``)."""
    plant: Path | None
    """The plant spec, or None for the built-in vehicle."""
    step: float
    """The communication step (s)."""
    trials: int
    """The number of trials to run."""
    sampler: str
    """tpe, cmaes or nsga2 (SAMPLERS)."""
    seed: int
    """The sampler's seed."""
    dmax: float | None
    r"""$\sup \lvert d \rvert$ for the reaching condition, or None."""
    search: tuple
    """The searched `Param`s."""
    runs: tuple
    """The `Run`s, in the order a trial runs them."""
    objectives: tuple
    """The objective `Goal`s."""
    constraints: tuple
    """The constraint `Goal`s."""
    digest: str
    """A digest of everything that makes a trial's result (resume refuses another's study)."""

    @property
    def keys(self) -> tuple:
        """The searched parameters' keys."""
        return tuple(p.key for p in self.search)

    def run(self, name: str) -> Run:
        """The `Run` of a name.

        Args:
            name: The run's (scenario table's) name.

        Returns:
            The run.
        """
        return next(r for r in self.runs if r.name == name)

    def total_steps(self, trials: int) -> int:
        """Communication steps of a number of trials: each runs every scenario once.

        Args:
            trials: The number of trials.

        Returns:
            The total number of steps.
        """
        return trials * sum(steps(r.stop, self.step) for r in self.runs)


def _scenario(f, name, controller):
    data = f.data
    """The Scenario object of ``name`` with the spec's controller (on the plant spec's FMUs if given)."""
    if "plant" in data:
        from ..plants.generate import from_file

        spec, components = from_file(f.path.parent / str(data["plant"]))
        return scenarios.for_plant(name, spec, components, controller)
    return replace(scenarios.get(name), controller=controller)


def _goals_of(data):
    return [*(g for g in data.get("objectives", []) if isinstance(g, dict)),
            *(g for g in data.get("constraints", []) if isinstance(g, dict))]


def _run(f, name, table, controller):
    """One [scenarios.NAME] table as a Run, its metrics those of the tracking group and any group
    an objective or constraint on it needs."""
    key = f"scenarios.{name}"
    if not isinstance(table, dict):
        f.fail(key, f"must be a table, got {table!r}")
    f.only_keys(table, key, _SCENARIO_KEYS)
    wanted = {columns.base(str(g.get("metric"))) for g in _goals_of(f.data) if g.get("scenario") == name} & set(METRICS)
    metrics = METRIC_GROUPS["tracking"] + tuple(m for g in monitor_groups(wanted) for m in METRIC_GROUPS[g])
    fixed = dict(f.table("parameters")) | dict(f.table("parameters", table, f"{key}.parameters"))
    try:
        scenario = _scenario(f, str(table.get("scenario", name)), controller)
        system = scenario.system()
        for k, v in fixed.items():
            system.set(k, v)
        system = with_monitor(system, f.table("monitor", table, f"{key}.monitor"), monitor_groups(metrics))
    except PsmcError as exc:
        f.fail_with(exc, key)
    stop = f.number(f"{key}.stop", table.get("stop", scenario.stop), minimum=0.0)
    metrics = columns.expand(metrics, system.component("monitor").n)
    return Run(name, scenario.name, system, stop, metrics, fixed)


def _param(f, key, entry, probe):
    """A [search] entry, its bounds checked against the parameter's declaration (``probe`` takes them)."""
    where = f"search.{key}"
    if key.startswith("monitor."):
        f.fail(where, "is a Monitor parameter (how a run is measured), not one of the loop's; set it in "
                           "[scenarios.NAME] monitor = {...}")
    if not isinstance(entry, dict) or not {"low", "high"} <= set(entry) or set(entry) - {"low", "high", "log"}:
        f.fail(where, f"must be {{low = L, high = H}} with an optional log = true, got {entry!r}")
    low, high = (f.number(f"{where}.{b}", entry[b]) for b in ("low", "high"))
    log = entry.get("log", False)
    if not isinstance(log, bool):
        f.fail(f"{where}.log", f"must be true or false, got {log!r}")
    if low >= high:
        f.fail(where, f"needs low < high, got low = {low:g}, high = {high:g}")
    if log and low <= 0:
        f.fail(where, f"log = true needs low > 0, got low = {low:g}")
    try:
        integer = probe.variable(probe.elements(key)[0]).type != "Real"
        for bound in (low, high):
            probe.set(key, int(bound) if integer else bound)
    except PsmcError as exc:
        f.fail_with(exc, where)
    return Param(key, low, high, log, integer)


def _goal(f, where, entry, runs, objective):
    allowed = {"scenario", "metric", "direction"} if objective else {"scenario", "metric", *BOUNDS}
    if not isinstance(entry, dict) or set(entry) - allowed or not {"scenario", "metric"} <= set(entry):
        f.fail(where, f"must be a table of {', '.join(sorted(allowed))}, got {entry!r}")
    name, metric = entry["scenario"], entry["metric"]
    if name not in runs:
        f.fail(f"{where}.scenario", f"unknown scenario {name!r}; the spec's scenarios: {', '.join(runs)}")
    if columns.base(str(metric)) not in METRICS:
        f.fail(f"{where}.metric", f"unknown metric {metric!r}; choose from {', '.join(METRICS)}")
    if metric not in runs[name].metrics:
        n = runs[name].system.component("monitor").n
        name_ = columns.base(metric)
        allowed = wording(n, f"{name_} has no index on a loop of one coordinate",
                          f"{name_} is one number for every coordinate (no index)" if name_ in runs[name].metrics
                          and f"{name_}[1]" not in runs[name].metrics else
                          f"allowed: {name_} (the aggregate over coordinates) or {name_}[1] .. {name_}[{n}]")
        f.fail(f"{where}.metric", f"{metric!r} is not a column of scenario {name!r}; {allowed}")
    if objective:
        return Goal(name, metric, f.choice(f"{where}.direction", entry.get("direction", "minimize"), DIRECTIONS))
    senses = [b for b in BOUNDS if b in entry]
    if len(senses) != 1:
        f.fail(where, "needs exactly one of at_most = V or at_least = V")
    return Goal(name, metric, senses[0], f.number(f"{where}.{senses[0]}", entry[senses[0]]))


def _goals(f, key, runs, objective):
    entries = f.data.get(key, [])
    if not isinstance(entries, list):
        f.fail(key, f"must be an array of tables ([[{key}]]), got {entries!r}")
    return tuple(_goal(f, f"{key}[{i}]", e, runs, objective) for i, e in enumerate(entries))


def _digest(data, plant, runs, step, search, objectives, constraints, sampler, seed, dmax):
    """What a trial measures: the loops (their parameters), horizons, searched ranges, goals and sampler."""
    loops = [(r.name, r.scenario, repr(r.system.instances), repr(r.system.parameters), r.stop) for r in runs]
    plant_text = plant.read_text(encoding="utf-8") if plant is not None else None
    text = json.dumps([loops, plant_text, step, [repr(p) for p in search], [repr(g) for g in objectives],
                       [repr(g) for g in constraints], sampler, seed, dmax], sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def load(path: str | Path) -> Tune:
    """Load and check the tune spec at ``path``.

    Args:
        path: The spec file (TOML).

    Returns:
        The loaded spec.

    Raises:
        ParameterError: the file is missing or not TOML, or a key is missing, unknown or out of range
            (the message names the file and the key).
    """
    f = SpecFile.open(path, "tune spec")
    data = f.data
    f.only_keys(data, "", _KEYS)
    controller = f.choice("controller", data.get("controller", "PSMC"), CONTROLLERS)
    step = f.number("step", data.get("step", 1e-5), minimum=0.0)
    tables = f.table("scenarios")
    if not tables:
        f.fail("scenarios", "no scenario: give at least one [scenarios.NAME] table")
    runs = {name: _run(f, name, table, controller) for name, table in tables.items()}
    for run in runs.values():
        if step > run.stop:
            f.fail("step", f"must be <= the stop time of scenario {run.name!r} ({run.stop:g}), got {step:g}")
    search_table = f.table("search")
    if not search_table:
        f.fail("search", "nothing to tune: give a [search] table of parameters")
    probe = copy.deepcopy(next(iter(runs.values())).system)
    search = tuple(_param(f, k, v, probe) for k, v in search_table.items())
    objectives = _goals(f, "objectives", runs, True)
    if not objectives:
        f.fail("objectives", "no objective: give at least one [[objectives]] table")
    constraints = _goals(f, "constraints", runs, False)
    sampler = f.choice("sampler", data.get("sampler", "tpe"), SAMPLERS)
    if sampler == "cmaes" and len(objectives) > 1:
        f.fail("sampler", f"cmaes optimises one objective, the spec has {len(objectives)}: use tpe or nsga2")
    if sampler == "cmaes" and (len(search) < 2 or any(p.integer for p in search)):
        f.fail("sampler", "cmaes needs at least two real parameters in [search]")
    seed = f.count("seed", data.get("seed", 0), minimum=0)
    trials = f.count("trials", data.get("trials", 100), minimum=1)
    dmax = None if "dmax" not in data else f.number("dmax", data["dmax"], minimum=0.0, strict=False)
    plant = None if "plant" not in data else (f.path.parent / str(data["plant"])).resolve()
    digest = _digest(data, plant, runs.values(), step, search, objectives, constraints, sampler, seed, dmax)
    return Tune(f.path, controller, plant, step, trials, sampler, seed, dmax, search, tuple(runs.values()), objectives,
                constraints, digest)


def check_trials(value, option: str = "--trials") -> int:
    """A trial count: a whole number >= 1 (text from the command line, or an int).

    Raises:
        ParameterError: naming ``option``, when ``value`` is not a whole number >= 1.
    """
    text = str(value).strip()
    if isinstance(value, bool) or not text.lstrip("+").isdigit() or int(text) < 1:
        raise ParameterError(f"{option} must be a whole number >= 1, got {value!r}")
    return int(text)


def is_finite(x) -> bool:
    """``x`` is an int or float and finite (a trial's metric that counts)."""
    return isinstance(x, (int, float)) and math.isfinite(x)
