"""The report's runs on the sweep's path: one container FMU per group of runs with the same
loop and step, the Monitor measuring every step, a trace every RECORD_EVERY-th step for the plots."""
from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass, replace

from .. import figures
from ..cosim import scenarios
from ..errors import PsmcError
from ..sweep import runner
from ..sweep.spec import steps
from ..cosim.system import with_monitor
from . import robustness
from .common import Outcome, _is_psmc

# The traces' columns (the plots, and b̂(q, qd) of a plant spec); every other number is the Monitor's.
KEEP = ("reference.q_d", "plant.q", "plant.qd", "controller.u", "controller.p")
FAULT_KEEP = ("plant.f_contact", "plant.u_applied")  # kept for the fault runs only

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
    outputs = set(members[0][1].outputs())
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
    from ..plants.generate import from_file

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
    from ..analysis import stability  # noqa: F401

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

