"""The slices' premise: on the premise run, q, q̇ and u at every sample lie in the box of that time's slice.

A spec with ``[operating_range] slices = N`` (`plants.slices`) states the operating set as the union of
the tube's slice boxes, slice j holding the states of the times t with t mod window in
[edges[j], edges[j + 1]]. The Monitor's box only says the run stayed in the whole box, so a spec with
slices runs the premise loop traced at every step (`traced_run`: the same container, stepped one
communication step at a time; the Monitor's numbers come from the same run) and `slice_exit` finds,
per coordinate, the first sample outside its slice's box. `premises.range_premise` reports it: the
coordinate, the time, the slice and the margin to widen.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..sweep import runner
from .gains import element_name
from .plant_conditions import PlantCheck

SIGNALS = {"q": "plant.q", "qd": "plant.qd", "u": "controller.u"}
"""The container outputs each signal is read from (element ``[i]`` appended for several coordinates)."""


@dataclass(frozen=True)
class SliceExit:
    """The first sample of coordinate ``i`` outside its slice's box: the time, the value, the slice
    (0-based) and its box [lo, hi]."""
    t: float
    value: float
    slice: int
    lo: float
    hi: float

    def text(self, signal, slices):
        a, b = slices.edges[self.slice], slices.edges[self.slice + 1]
        return (f"{signal} = {self.value:.6g} left the box [{self.lo:.6g}, {self.hi:.6g}] of slice {self.slice + 1} of "
                f"{slices.count} (t mod {slices.window:g} s in [{a:.6g}, {b:.6g}]) at t = {self.t:.6g} s")


def columns(n):
    """{signal: [container output per coordinate]}."""
    return {key: [name if n == 1 else f"{name}[{i + 1}]" for i in range(n)] for key, name in SIGNALS.items()}


def traced_run(loop):
    """One run of ``loop`` recorded at every step: (row as `runner.run` makes it: the loop's metrics and
    ``reason``; {signal: (n, m) samples}, times (m,))."""
    names = columns(loop.n)
    flat = [c for key in SIGNALS for c in names[key]]
    frame, monitor, reason, _ = runner.trace(loop, {}, flat, 1)
    row = {m: float(monitor.get(m, math.nan)) for m in loop.metrics}
    row |= {"diverged": bool(reason), "reason": reason}
    samples = {key: frame[names[key]].to_numpy(float).T for key in SIGNALS}
    return row, samples, frame.index.to_numpy(float)


def traced_row(loop, slices):
    """`traced_run`'s row with every coordinate's first exit from its slice's box (`exits`)."""
    row, samples, times = traced_run(loop)
    return {"run": 0} | row | exits(slices, samples, times, loop.n)


def slice_exit(slices, signal, times, values, i):
    """The first sample of coordinate ``i`` of ``signal`` outside the box of its time's slice, or None.

    Args:
        slices: The spec's `plants.slices.Slices`.
        signal: ``"q"``, ``"qd"`` or ``"u"``.
        times: (m,) sample times [s].
        values: (n, m) samples of the signal.
        i: The coordinate.

    Returns:
        A `SliceExit`, or None (every sample inside, or no box of that signal).
    """
    boxes = getattr(slices, signal)
    if boxes is None:
        return None
    j = slices.index(times)
    x = np.asarray(values[i], float)
    lo, hi = boxes[j, i, 0], boxes[j, i, 1]
    out = np.nonzero(~((lo <= x) & (x <= hi)))[0]
    if not out.size:
        return None
    k = int(out[0])
    return SliceExit(float(times[k]), float(x[k]), int(j[k]), float(lo[k]), float(hi[k]))


def exits(slices, samples, times, n):
    """{element name of ``slice_exit_<signal>``: `SliceExit` or None} for every signal and coordinate."""
    return {element_name(f"slice_exit_{key}", i, n): slice_exit(slices, key, times, samples[key], i)
            for key in SIGNALS for i in range(n)}


def in_slices(found, row, signal, slices, hint):
    """The coordinates' box checks ``found`` of ``signal`` with their slice checks (`with_slices`, from the row's
    ``slice_exit_<signal>[i]``); unchanged without ``slices``."""
    if slices is None:
        return found
    n = len(found)
    return [with_slices(c, row.get(element_name(f"slice_exit_{signal}", i, n)), signal, slices, hint) for i, c in enumerate(found)]


def with_slices(check, exit_, signal, slices, hint):
    """A coordinate's box check with its slice check: failed where the box held but a sample left its slice."""
    if exit_ is None:
        return check if check.holds is False else replace(check, detail=f"{check.detail}; in its slices' boxes")
    text = exit_.text(signal, slices)
    if check.holds is False:     # left the box too: the earlier of the two exits is the premise's time
        at = exit_.t if check.at is None else min(check.at, exit_.t)
        return replace(check, value=at, at=at, detail=f"{check.detail}; {text}")
    return PlantCheck(check.name, False, exit_.t, f"{text}: {hint}; {check.detail}", check.key, exit_.t)


def beyond(slices, signal, times, values):
    """How far ``signal``'s samples went outside the boxes of their time's slices, per coordinate and side
    (`design.premise_margins` widens the import's margins by it).

    Args:
        slices: The spec's `plants.slices.Slices`.
        signal: ``"q"``, ``"qd"`` or ``"u"``.
        times: (m,) sample times [s].
        values: (n, m) samples of the signal.

    Returns:
        (amount, at), each (n, 2): amount[i, 0] the most a sample of coordinate i lay below its slice's low end
        (0 where none did), amount[i, 1] above its high end, and the time of that sample (nan where none);
        None without a box of that signal. A non-finite sample counts as no excursion (the divergence premise
        reports it).
    """
    boxes = getattr(slices, signal)
    if boxes is None:
        return None
    times = np.asarray(times, float)
    j = slices.index(times)
    x = np.asarray(values, float)
    if not times.size:
        return np.zeros((x.shape[0], 2)), np.full((x.shape[0], 2), np.nan)
    gone = np.stack([boxes[j, :, 0].T - x, x - boxes[j, :, 1].T], axis=1)      # (n, 2, m)
    gone = np.where(np.isfinite(gone), gone, -np.inf)
    k = np.argmax(gone, axis=2)
    worst = np.take_along_axis(gone, k[..., None], axis=2)[..., 0]
    return np.maximum(worst, 0.0), np.where(worst > 0.0, times[k], np.nan)
