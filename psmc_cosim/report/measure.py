"""The report's runs on the sweep's path: one container FMU per group of runs with the same loop and step, the Monitor
measuring every step, a trace every RECORD_EVERY-th step for the plots; for the plotted runs also an Envelope FMU (the
min and max of every step per RECORD_EVERY-step bucket of the plotted signals) and full-rate windows around the events."""
from __future__ import annotations

import copy
import math
import os
import sys
from dataclasses import dataclass, field, replace

import pandas as pd

from .. import figures
from ..cosim import scenarios
from ..errors import PsmcError
from ..sweep import runner
from ..sweep.spec import steps
from ..cosim.system import System, with_monitor
from ..plants.symbols import wording
from . import build_phase, robustness
from .records import Outcome, is_psmc

# The traces' columns (the plots, and b̂(q, qd) of a plant spec); every other number is the Monitor's.
KEEP = ("reference.q_d", "plant.q", "plant.qd", "controller.u", "controller.p")
FAULT_KEEP = ("plant.f_contact", "plant.u_applied")  # kept for the fault runs only
PLANT_KEEP = ("controller.s",)   # kept for a plant report's runs (its plot of s)

# The report's runs take the sweep's path: the loop and its Monitor in one container FMU, the
# numbers from the Monitor on every step, the plots (and the trace-level numbers) from a trace
# recorded every RECORD_EVERY-th step.
RECORD_EVERY = 100
JUMP_THRESHOLD = 1e-4   # m: the reference's jumps (the sine moves at most ~2.4e-7 m a step)
CHATTER_WINDOW = 1e-3   # s: the chattering index's moving average (the Monitor's default: 100 steps)
# both are set for scenarios.PAPER_STEP; a plant run at its spec's sample time scales them
JUMP_WINDOW = 2.0       # s: overshoot and settling windows after a jump


# The plots' exact envelopes: an Envelope FMU (instance "envelope") in each plotted run's container
# takes these channels (x_i, or x_i - y_i) and gives their min and max over every step of each
# RECORD_EVERY-step bucket; the trace reads them with its rows.
CHANNELS = (("reference.q_d", None), ("plant.q", None), ("controller.u", None), ("controller.p", None),
            ("plant.q", "reference.q_d"))   # every channel a run not in PLOTTED gets
FAULT_CHANNELS = (("plant.f_contact", None), ("plant.u_applied", None))   # the fault runs' only
PLANT_CHANNELS = (("controller.s", None),)   # a plant report's (plant_claims.surface_and_input)
# What the report plots of each run (paper_claims.py, shared_claims.py, faults.py): only those channels go into its Envelope
# (each costs the container about 0.03 us a step). A run not listed gets every channel it has; a run
# listed with none (traced for its numbers alone: the proxy mass claim compares traces, the literal
# surface diverges) gets no Envelope and no full-rate windows. A plotted signal without its channel
# is drawn from the trace (Outcome.signal) and marked not exact (tests/test_browser.py checks).
_E = ("plant.q", "reference.q_d")
PLOTTED = {
    "sine": (("reference.q_d", None), ("plant.q", None), _E, ("controller.u", None), ("controller.p", None)),
    "sine_k1": (_E, ("controller.u", None)),
    "sine_large_k": (("controller.p", None), ("plant.q", None)),
    "gap_psmc": (("reference.q_d", None), ("plant.q", None)),
    "gap_pid": (("plant.q", None),), "gap_psmc_c2_200": (("plant.q", None),),
    "square_psmc": (("reference.q_d", None), ("plant.q", None)),
    "square_pid_large": (("plant.q", None),), "square_pid_small": (("plant.q", None),),
    "sine_smc": (("controller.u", None),),
    **dict.fromkeys(("actuator_loss_psmc", "actuator_loss_pid", "actuator_loss_psmc_c2_200"), (_E, ("plant.u_applied", None))),
    "contact_psmc": (("reference.q_d", None), ("plant.q", None), ("plant.f_contact", None)),
    "contact_pid": (("plant.q", None), ("plant.f_contact", None)),
    "sensor_noise_psmc": (_E,), "sensor_noise_pid": (_E,),
    "sine_mp_small": (), "sine_mp_large": (), "sine_literal": (),
}
# A plant report's runs (scenarios.PlantRun) plot s too; the paper's runs of the same key do not.
PLANT_PLOTTED = {"sine": PLOTTED["sine"] + PLANT_CHANNELS}
WINDOW_STEPS = 500      # steps of each full-rate window (5 ms at h = 1e-5 s)
WINDOW_LEAD = 50        # steps of a window before the event it is about


def channel_name(x, y=None):
    """A channel's (and an Outcome.envelope column's) name: ``x`` or ``x-y``."""
    return x if y is None else f"{x}-{y}"


def _base(key):
    return key.partition("[")[0]


def _per_coordinate(value):
    """A parameter's values, one per coordinate: [value] for a scalar, the list of an array."""
    return list(value) if isinstance(value, list) else [value]


def _element(value, i):
    """Coordinate i's value of a parameter given as one value (every coordinate) or a list."""
    return value[i] if isinstance(value, list) else value


def kept(system, names):
    """The trace columns of ``names`` the loop has: each name itself (one coordinate), or its
    elements ``name[1]`` .. ``name[n]`` (an n-DOF loop), in the loop's output order."""
    outputs = system.outputs()
    return tuple(o for c in names for o in outputs if o == c or _base(o) == c)


def _channels(system, run):
    """The channels of ``run`` (PLOTTED; else CHANNELS, and FAULT_CHANNELS for a fault scenario)
    that the loop has: [(x, y or None)] by base name (an n-DOF channel is an array), in the order
    of the Envelope's inputs."""
    outputs = {_base(o) for o in system.outputs()}
    plotted = PLOTTED | PLANT_PLOTTED if isinstance(run, scenarios.PlantRun) else PLOTTED
    wanted = plotted.get(run.key, CHANNELS + (FAULT_CHANNELS if run.scenario in scenarios.FAULTS else ()))
    return [(x, y) for x, y in wanted if x in outputs and (y is None or y in outputs)]


def _slot(dest, prefix):
    """("3", "") of "envelope.x3", ("3", "[2]") of "envelope.x3[2]": the channel and the element."""
    channel, _, element = dest[len(prefix):].partition("[")
    return channel, f"[{element}" if element else ""


def envelope_channels(system):
    """{channel name: the suffix of its Envelope outputs} of a system with_envelope made (none
    without): "i" for channel i of one coordinate (envelope.lo3), "i[j]" for coordinate j of an
    n-DOF loop (envelope.lo3[2], named after its element signals, e.g. plant.q[2])."""
    xs = {_slot(d, "envelope.x"): src for src, d in system.connections if d.startswith("envelope.x")}
    ys = {_slot(d, "envelope.y"): src for src, d in system.connections if d.startswith("envelope.y")}
    order = sorted(xs, key=lambda k: (int(k[0]), k[1] and int(k[1][1:-1])))
    return {channel_name(xs[k], ys.get(k)): k[0] + k[1] for k in order}


def envelope_for(system):
    """The Envelope component of a loop: "Envelope" for one coordinate, f"Envelope{n}" for n."""
    n = system.component("controller").n
    return wording(n, "Envelope", f"Envelope{n}")


def with_envelope(system, channels):
    """A copy of ``system`` with an Envelope FMU (instance "envelope", sized to the loop's n) fed
    by ``channels`` [(x, y or None)]: channel i is x_i - y_i (element by element for several coordinates)."""
    connections = [(x, f"envelope.x{i}") for i, (x, _) in enumerate(channels, start=1)]
    connections += [(y, f"envelope.y{i}") for i, (_, y) in enumerate(channels, start=1) if y is not None]
    return System(instances={**system.instances, "envelope": envelope_for(system)}, connections=[*system.connections, *connections],
                  parameters={**copy.deepcopy(system.parameters), "envelope": {"bucket": RECORD_EVERY, "channels": len(channels)}})


def _first_crossing(system, level, stop, i=0):
    """The first t in (0, stop) at which coordinate i's sine reference offset + A sin(2 pi t / T + phase) reaches ``level``."""
    A, T, off, phase = (_per_coordinate(system.get(f"reference.{k}"))[i] for k in ("amplitude", "period", "offset", "phase"))
    r = (level - off) / A if A else math.inf
    if not -1.0 <= r <= 1.0:
        return None
    w, a = 2 * math.pi / T, math.asin(r)
    times = [(b + 2 * math.pi * n - phase) / w for b in (a, math.pi - a) for n in range(-2, 3)]
    times = [t for t in times if 0.0 < t < stop]
    return min(times) if times else None


def _reference_events(system, stop, i):
    """Coordinate i's reference jumps (eq. 18's gap start and end, the square wave's first four sign changes)."""
    value = lambda key: _per_coordinate(system.get(f"reference.{key}"))[i]  # noqa: E731
    shape = int(value("shape"))
    if shape == 1:
        return [(value("gap_start"), "jump: gap start"), (value("gap_end"), "jump: gap end")]
    if shape == 2:
        w, phase = 2 * math.pi / value("period"), value("phase")
        jumps = [t for t in ((n * math.pi - phase) / w for n in range(-2, 12)) if 0.0 < t < stop][:4]
        return [(t, f"jump at {t:.4g} s") for t in jumps]
    return []


def events(system, stop):
    """[(t, label)]: what the claims are about, each the start of a full-rate window: the reaching
    phase at t = 0; the reference's jumps (eq. 18's gap start and end, the square wave's first four
    sign changes; of every coordinate); the faults' start and end (the actuator loss window; the
    sine's first reach of the wall); and the stretch of Figs. 8-9 at min(1 s, stop / 2) (the Monitor's t0)."""
    n = len(_per_coordinate(system.get("reference.shape")))
    out = [(0.0, "start: reaching")]
    out += list(dict.fromkeys(e for i in range(n) for e in _reference_events(system, stop, i)))
    params = system.parameters.get("plant", {})
    if params.get("loss_end", 0.0) > params.get("loss_start", 0.0):
        out += [(params["loss_start"], "fault: actuator loss"), (params["loss_end"], "fault: actuator back")]
    for i in range(n):
        if _element(params.get("wall_stiffness", 0.0), i) > 0 or _element(params.get("wall_damping", 0.0), i) > 0:
            shape = int(_per_coordinate(system.get("reference.shape"))[i])
            t = _first_crossing(system, _element(params.get("q_wall", math.inf), i), stop, i) if shape == 0 else None
            out += [(t, "fault: q_d reaches the wall")] if t is not None else []
    out.append((min(1.0, stop / 2), "steady stretch (Figs. 8-9)"))
    return [(t, label) for t, label in out if 0.0 <= t < stop]


def windows(system, stop, step, n_steps):
    """The full-rate windows [k0, k1] (step indices, multiples of RECORD_EVERY, merged where they
    overlap) around ``events``, each WINDOW_STEPS long from WINDOW_LEAD steps before its event,
    with their labels: [(k0, k1, label)]."""
    spans = []
    for t, label in sorted(events(system, stop)):
        k0 = max(0, (round(t / step) - WINDOW_LEAD) // RECORD_EVERY * RECORD_EVERY)
        k1 = min(n_steps, k0 + WINDOW_STEPS)
        if spans and k0 <= spans[-1][1]:
            spans[-1] = (spans[-1][0], max(k1, spans[-1][1]), f"{spans[-1][2]}; {label}")
        elif k1 > k0:
            spans.append((k0, k1, label))
    return spans


def _stop(run, quick):
    return run.quick_stop if quick else run.stop


def settle_time(system):
    """5 time constants of the slowest pole of M (11), s^2 + c2 s + c1, for the system's c1, c2
    (c1, c2 > 0): 5 / (zeta wn) = 10 / c2 for an underdamped surface, 10 / (c2 - sqrt(c2^2 - 4 c1))
    for an overdamped one; 0 for a controller without them. An n-DOF controller: the largest
    over its coordinates (each coordinate's own c1_i, c2_i)."""
    try:
        c1s, c2s = (_per_coordinate(system.get(f"controller.{k}")) for k in ("c1", "c2"))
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
        plots = bool(run.traced and _channels(system, run))
        groups.setdefault((tuple(system.instances.items()), tuple(system.connections), run.step, plots), []).append((run, system))
    return dict(_with_envelope(members, key) for key, members in groups.items())


def _with_envelope(members, key):
    """(key, members) of a group; a group of runs the report plots gets one Envelope fed by every
    channel any of them plots (one container for them: an instantiation costs ~50 ms, the Envelope
    ~0.1 us a step and each channel ~0.03 us more; the runs not plotted keep a container without)."""
    if not key[-1]:
        return key[:-1], members
    wanted = [c for r, s in members for c in _channels(s, r)]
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
        channels = envelope_channels(system) if run.traced and _channels(system, run) else {}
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


def _envelope_frame(extras, channels):
    """{channel: DataFrame(lo, hi)} indexed by each bucket's start time, from the trace's reads
    (a read at t_j holds the bucket of the steps since the previous read)."""
    env = extras["envelope"]
    out = {}
    for name, i in channels.items():
        lo, hi = env[f"envelope.lo{i}"].to_numpy()[1:], env[f"envelope.hi{i}"].to_numpy()[1:]
        out[name] = pd.DataFrame({"lo": lo, "hi": hi}, index=pd.Index(env.index.to_numpy()[:-1], name="time"))
    return out


def run_one(job):
    env_cols = tuple(f"envelope.{k}{i}" for i in job.channels.values() for k in ("lo", "hi"))
    frame, monitor, reason, extras = runner.trace(job.loop, job.params, job.columns, RECORD_EVERY, env_cols,
                                                  [(a, b) for a, b, _ in job.windows])
    diverged_at = None
    if reason:
        diverged_at = monitor["diverged_at"] if monitor.get("diverged") else float(frame.index[-1])
    labels = {a: label for a, _, label in job.windows}
    return Outcome(job.run, frame, diverged_at, reason, monitor, envelope=_envelope_frame(extras, job.channels),
                   windows=[(labels.get(k0, ""), w) for k0, w in extras["windows"]], step=job.loop.step)


def all_runs(quick: bool = False) -> tuple[scenarios.Run, ...]:
    """The paper report's runs: the scenarios, the bound check's grid and the robustness sweeps."""
    return (*scenarios.REPORT_RUNS, *scenarios.sweep_runs(quick), *robustness.runs(quick))


def outcome(run: scenarios.Run, quick: bool = False, fmu_dir: str | os.PathLike | None = None) -> Outcome:
    """One run's Outcome (in this process)."""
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
    """Co-simulate every report run (or ``runs``, on the ``plant`` spec's FMUs), ``jobs`` processes at a time (default: one
    per core); returns {key: Outcome} in the order of the runs. ``components`` are the spec's registered component names when
    the caller registered it already. First the build phase (build_phase.build_all, its own progress bar): the runs' FMUs,
    ``fmus`` [(name, FMI version)] the caller needs too, and every container; then the runs' bar."""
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
