"""What the report plots of each run: the channels of its Envelope FMU (the exact min and max of
every step per RECORD_EVERY-step bucket of a plotted signal), the trace's columns, and the full-rate
windows around the events the claims are about (measure.py runs them)."""
from __future__ import annotations

import copy
import math

import pandas as pd

from ..cosim import scenarios
from ..cosim.system import System
from ..plants.symbols import wording

# The report's runs take the sweep's path: the loop and its Monitor in one container FMU, the
# numbers from the Monitor on every step, the plots (and the trace-level numbers) from a trace
# recorded every RECORD_EVERY-th step.
RECORD_EVERY = 100
STEADY = "steady stretch (Figs. 8-9)"   # the label of the every-step window at the Monitor's t0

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


def per_coordinate(value):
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


def plotted_channels(system, run):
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
    A, T, off, phase = (per_coordinate(system.get(f"reference.{k}"))[i] for k in ("amplitude", "period", "offset", "phase"))
    r = (level - off) / A if A else math.inf
    if not -1.0 <= r <= 1.0:
        return None
    w, a = 2 * math.pi / T, math.asin(r)
    times = [(b + 2 * math.pi * n - phase) / w for b in (a, math.pi - a) for n in range(-2, 3)]
    times = [t for t in times if 0.0 < t < stop]
    return min(times) if times else None


def _reference_events(system, stop, i):
    """Coordinate i's reference jumps (eq. 18's gap start and end, the square wave's first four sign changes)."""
    value = lambda key: per_coordinate(system.get(f"reference.{key}"))[i]  # noqa: E731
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
    n = len(per_coordinate(system.get("reference.shape")))
    out = [(0.0, "start: reaching")]
    out += list(dict.fromkeys(e for i in range(n) for e in _reference_events(system, stop, i)))
    params = system.parameters.get("plant", {})
    if params.get("loss_end", 0.0) > params.get("loss_start", 0.0):
        out += [(params["loss_start"], "fault: actuator loss"), (params["loss_end"], "fault: actuator back")]
    for i in range(n):
        if _element(params.get("wall_stiffness", 0.0), i) > 0 or _element(params.get("wall_damping", 0.0), i) > 0:
            shape = int(per_coordinate(system.get("reference.shape"))[i])
            t = _first_crossing(system, _element(params.get("q_wall", math.inf), i), stop, i) if shape == 0 else None
            out += [(t, "fault: q_d reaches the wall")] if t is not None else []
    out.append((min(1.0, stop / 2), STEADY))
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


def envelope_frame(extras, channels):
    """{channel: DataFrame(lo, hi)} indexed by each bucket's start time, from the trace's reads
    (a read at t_j holds the bucket of the steps since the previous read)."""
    env = extras["envelope"]
    out = {}
    for name, i in channels.items():
        lo, hi = env[f"envelope.lo{i}"].to_numpy()[1:], env[f"envelope.hi{i}"].to_numpy()[1:]
        out[name] = pd.DataFrame({"lo": lo, "hi": hi}, index=pd.Index(env.index.to_numpy()[:-1], name="time"))
    return out
