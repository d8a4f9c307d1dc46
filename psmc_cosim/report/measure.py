"""The report's runs on the sweep's path: one container FMU per group of runs with the same loop and step, the Monitor
measuring every step, a trace every RECORD_EVERY-th step for the plots; for the plotted runs also an Envelope FMU (the
min and max of every step per RECORD_EVERY-step bucket of the plotted signals) and full-rate windows around the events."""
from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass, field, replace

from .. import figures
from ..cosim import scenarios
from ..errors import PsmcError
from ..sweep import runner
from ..sweep.spec import steps
from ..cosim.system import with_monitor
from . import build_phase, robustness
from .plotted import (CHANNELS, FAULT_CHANNELS, PLANT_CHANNELS, RECORD_EVERY, envelope_channels, envelope_frame, kept,
                      per_coordinate, plotted_channels, windows, with_envelope)
from .records import Outcome, is_psmc

# The traces' columns (the plots, and b̂(q, qd) of a plant spec); every other number is the Monitor's.
KEEP = ("reference.q_d", "plant.q", "plant.qd", "controller.u", "controller.p")
FAULT_KEEP = ("plant.f_contact", "plant.u_applied")  # kept for the fault runs only
PLANT_KEEP = ("controller.s",)   # kept for a plant report's runs (its plot of s)

JUMP_THRESHOLD = 1e-4   # m: the reference's jumps (the sine moves at most ~2.4e-7 m a step)
CHATTER_WINDOW = 1e-3   # s: the chattering index's moving average (the Monitor's default: 100 steps)
# both are set for scenarios.PAPER_STEP; a plant run at its spec's sample time scales them
JUMP_WINDOW = 2.0       # s: overshoot and settling windows after a jump


def _stop(run, quick):
    return run.quick_stop if quick else run.stop


def settle_time(system):
    """5 time constants of the slowest pole of M (11), s^2 + c2 s + c1, for the system's c1, c2
    (c1, c2 > 0): 5 / (zeta wn) = 10 / c2 for an underdamped surface, 10 / (c2 - sqrt(c2^2 - 4 c1))
    for an overdamped one; 0 for a controller without them. An n-DOF controller: the largest
    over its coordinates (each coordinate's own c1_i, c2_i)."""
    try:
        c1s, c2s = (per_coordinate(system.get(f"controller.{k}")) for k in ("c1", "c2"))
    except PsmcError:
        return 0.0
    times = []
    for c1, c2 in zip(c1s, c2s):
        disc = c2 * c2 - 4.0 * c1
        times.append(5.0 / (c2 / 2.0 if disc < 0 else (c2 - math.sqrt(disc)) / 2.0))
    return max(times)


def monitored(run, quick):
    """The run's System with its Monitor, set up for the report's checks."""
    system = run.system(quick)
    groups = ("fault",) if run.scenario in scenarios.FAULTS else ("bound",) if is_psmc(run) else ()
    groups = groups if run.monitor_groups is None else run.monitor_groups
    scale = run.step / scenarios.PAPER_STEP if isinstance(run, scenarios.PlantRun) else 1.0   # the same multiples of h
    step_scaled = {"jump_threshold": JUMP_THRESHOLD * scale} | ({"chatter_window": CHATTER_WINDOW * scale}
                                                                if scale != 1.0 else {})
    return with_monitor(system, {"t0": min(1.0, _stop(run, quick) / 2), "window": JUMP_WINDOW,
                                 "settle": settle_time(system)} | step_scaled | run.monitor, groups)


@dataclass(frozen=True)
class Job:
    run: scenarios.Run
    loop: object         # sweep.runner.Loop: the container of the run's group
    params: dict
    columns: tuple
    channels: dict = field(default_factory=dict)   # {channel name: Envelope index}: with_envelope
    windows: tuple = ()                            # (k0, k1, label): the full-rate windows


def _groups(runs, quick):
    """{(instances, connections, step): [(run, its System)]}: the runs one container can take."""
    groups = {}
    for run in runs:
        system = monitored(run, quick)
        plots = bool(run.traced and plotted_channels(system, run))
        groups.setdefault((tuple(system.instances.items()), tuple(system.connections), run.step, plots), []).append((run, system))
    return dict(_with_envelope(members, key) for key, members in groups.items())


def _with_envelope(members, key):
    """(key, members) of a group; a group of runs the report plots gets one Envelope fed by every
    channel any of them plots (one container for them: an instantiation costs ~50 ms, the Envelope
    ~0.1 us a step and each channel ~0.03 us more; the runs not plotted keep a container without)."""
    if not key[-1]:
        return key[:-1], members
    wanted = [c for r, s in members for c in plotted_channels(s, r)]
    channels = [c for c in CHANNELS + FAULT_CHANNELS + PLANT_CHANNELS if c in wanted]
    members = [(r, with_envelope(s, channels)) for r, s in members]
    system = members[0][1]
    return (tuple(system.instances.items()), tuple(system.connections), key[2]), members


def group_jobs(key, members, quick, fmu_dir):
    """The Jobs of one group: its container (every parameter any of the runs sets exposed; each run
    sets them all, its own values or the defaults) and each run's parameters and trace columns."""
    keys = sorted({f"{i}.{n}" for _, system in members for i, values in system.parameters.items() for n in values})
    loop = runner.make_loop(members[0][1], 1.0, key[-1], keys, fmu_dir=fmu_dir)
    jobs = []
    for run, system in members:
        keep = (KEEP + (FAULT_KEEP if run.scenario in scenarios.FAULTS else ())
                + (PLANT_KEEP if isinstance(run, scenarios.PlantRun) else ())) if run.traced else ()
        n_steps = steps(_stop(run, quick), key[-1])
        channels = envelope_channels(system) if run.traced and plotted_channels(system, run) else {}
        spans = tuple(windows(system, _stop(run, quick), key[-1], n_steps)) if channels else ()
        jobs.append(Job(run, replace(loop, n_steps=n_steps), {k: system.get(k) for k in keys},
                        kept(system, keep), channels, spans))
    return jobs


def ordered_groups(runs, quick):
    """[(key, members)] of _groups, the groups with the most steps first."""
    groups = _groups(runs, quick)
    order = sorted(groups, key=lambda g: -sum(_stop(r, quick) / g[-1] for r, _ in groups[g]))
    return [(key, groups[key]) for key in order]


def plan(runs, quick, fmu_dir):
    """Every run's Job, group by group, the groups with the most steps first."""
    for key, members in ordered_groups(runs, quick):
        yield group_jobs(key, members, quick, fmu_dir)


def run_one(job):
    env_cols = tuple(f"envelope.{k}{i}" for i in job.channels.values() for k in ("lo", "hi"))
    frame, monitor, reason, extras = runner.trace(job.loop, job.params, job.columns, RECORD_EVERY, env_cols,
                                                  [(a, b) for a, b, _ in job.windows])
    diverged_at = None
    if reason:
        diverged_at = monitor["diverged_at"] if monitor.get("diverged") else float(frame.index[-1])
    labels = {a: label for a, _, label in job.windows}
    return Outcome(job.run, frame, diverged_at, reason, monitor, envelope=envelope_frame(extras, job.channels),
                   windows=[(labels.get(k0, ""), w) for k0, w in extras["windows"]], step=job.loop.step)


def all_runs(quick: bool = False) -> tuple[scenarios.Run, ...]:
    """The paper report's runs: the scenarios, the bound check's grid and the robustness sweeps.

    Args:
        quick: The quick report's runs (shorter stops, smaller sweeps).

    Returns:
        Every run, in the report's order.
    """
    return (*scenarios.REPORT_RUNS, *scenarios.sweep_runs(quick), *robustness.runs(quick))


def outcome(run: scenarios.Run, quick: bool = False, fmu_dir: str | os.PathLike | None = None) -> Outcome:
    """One run co-simulated in this process.

    Args:
        run: The run (a `cosim.scenarios.Run`).
        quick: Run it to its quick stop.
        fmu_dir: The FMUs' folder (None: the default build folder).

    Returns:
        Its Outcome: the trace, the Monitor's numbers, the envelopes and windows of what it plots.
    """
    return run_one(next(plan([run], quick, fmu_dir))[0])


BUILTIN = ("Reference", "Plant", "PSMC", "PID", "SMC", "Monitor", "Envelope")


def register_plant(path):
    """(spec, component names) of the plant spec at ``path``, its FMUs' components registered
    (plants.generate.from_file, imported only for a plant report: it imports sympy)."""
    from ..plants.generate import from_file

    return from_file(path)


def measure(quick: bool = False, fmu_dir: str | os.PathLike | None = None, progress: bool = True, only: set | list | None = None,
            jobs: int | None = None, runs: tuple | list | None = None, plant: str | os.PathLike | None = None,
            components: dict | None = None, fmus: tuple | list = ()) -> dict[str, Outcome]:
    """Co-simulate the report's runs: first the build phase (build_phase.build_all, its own progress bar: the runs' FMUs,
    ``fmus`` and every container), then the runs, ``jobs`` processes at a time, on their own bar.

    Args:
        quick: The runs to their quick stops.
        fmu_dir: The FMUs' folder (None: the default build folder).
        progress: Show the progress bars (on stderr).
        only: The keys of the runs to keep (None: all).
        jobs: Processes at a time (None: one per core).
        runs: The runs (None: `all_runs`); a plant report's on the ``plant`` spec's FMUs.
        plant: A plant spec whose components the runs use (registered here unless ``components``).
        components: The spec's registered component names, when the caller registered it already.
        fmus: [(name, FMI version)] of further FMUs the caller needs built.

    Returns:
        {run key: Outcome}, in the order of the runs.
    """
    from tqdm import tqdm

    runs = all_runs(quick) if runs is None else runs
    runs = [r for r in runs if only is None or r.key in only]
    if plant is not None and components is None:
        components = register_plant(plant)[1]
    workers = jobs or os.cpu_count() or 1
    groups = ordered_groups(runs, quick)
    needed = build_phase.needed_fmus((s for _, members in groups for _, s in members), fmus)
    built = build_phase.build_all(needed, groups, lambda g: group_jobs(*g, quick, fmu_dir), fmu_dir, progress, workers)
    # the runs' bar counts steps: the runs go longest first, so a count of runs would start with an ETA of many times the truth
    bar = tqdm(total=sum(j.loop.n_steps for g in built for j in g), desc="psmc report: runs", unit="step", unit_scale=True,
               disable=not progress, file=sys.stderr)
    out = _run_all(built, quick, workers, bar)
    bar.close()
    return {r.key: out[r.key] for r in runs}


def _warm_up():
    """Import what the checks and the figures need (python-control, matplotlib: about a second)
    while the workers run; the workers exist already, so no fork copies a half-done import."""
    from ..analysis import stability  # noqa: F401

    figures.pyplot()


def _run_all(groups, quick, workers, bar):
    """Run the Jobs of ``groups`` (Job lists, their containers built), ``workers`` processes at a
    time; ``bar`` advances by each run's steps as it ends (while _warm_up imports, too)."""
    from concurrent.futures import ProcessPoolExecutor, as_completed

    total, ended = sum(len(jobs) for jobs in groups), []

    def tick(job):   # in the pool's thread that sets the results, one at a time
        ended.append(job.run.key)
        bar.set_postfix_str(f"{len(ended)}/{total} runs, {job.run.key}", refresh=False)
        bar.update(job.loop.n_steps)

    out = {}
    if workers == 1:
        for job in (j for jobs in groups for j in jobs):
            out[job.run.key] = run_one(job)
            tick(job)
        return out
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {}
        for jobs in groups:  # within a group, longest runs first: balanced cores
            for job in sorted(jobs, key=lambda j: -j.loop.n_steps):
                future = pool.submit(run_one, job)
                future.add_done_callback(lambda _, job=job: tick(job))
                futures[future] = job.run.key
        _warm_up()
        for future in as_completed(futures):
            out[futures[future]] = future.result()
    return out
