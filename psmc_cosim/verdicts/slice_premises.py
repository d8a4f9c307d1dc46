r"""The slices' premise: on the premise run, q, q̇ and u at every sample lie in the box of that time's slice.

A spec with ``[operating_range] slices = N`` (`plants.slices`) states the operating set as the union of
the tube's slice boxes, slice j holding the states of the times t with t mod window in
[edges[j], edges[j + 1]]. The Monitor's box only says the run stayed in the whole box, so a spec with
slices runs the premise loop traced at every step (`traced_run`: the same container, stepped one
communication step at a time; the Monitor's numbers come from the same run) and `slice_exit` finds,
per coordinate, the first sample outside its slice's box. `premises.range_premise` reports it: the
coordinate, the time, the slice and the margin to widen.

With ``[operating_range] switching`` (`plants.slices`) u's premise is the switching set instead: every sample's
u in $U_j + \hat M(q) Z$, $Z = \{\lvert z_l \rvert \le h k_l\}$ (the run's h and k; `switching_exit`):
first a sufficient test (v = u clipped to U_j, $z = \hat M^{-1}(u - v)$ within Z), a second one (`alternating`:
ROUNDS rounds of z and v, each clipped to its set), then, for the samples both leave undecided, the exact
test, a linear program's feasibility (``scipy.optimize.linprog``) of $v = u - \hat M z \in U_j$, $z \in Z$
(with a relative slack of TOLERANCE; about 4 ms each on the Panda, at most LP_LIMIT of them: on a run whose
smooth torque fills U_j and whose steps point anywhere, most samples need it). A sample outside is named by its
joint (the one furthest outside $U_j \pm \sum_l \lvert \hat M_{il} \rvert h k_l$), time and slice.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..sweep import runner
from ..plants.numeric import gain
from ..plants.slices import switching_mass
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


def traced_row(loop, slices, switching=None):
    """`traced_run`'s row with every coordinate's first exit from its slice's box (`exits`); with ``switching``
    (`Switching`) also u's first exit from its slice's switching set (`switching_row`)."""
    return traced(loop, slices, switching)[0]


def traced(loop, slices, switching=None):
    """(`traced_row`'s row, the run's samples {signal: (n, m)}, its times (m,)): for a caller that also reads the
    samples (the import's premise run, `premise_trace`)."""
    row, samples, times = traced_run(loop)
    out = {"run": 0} | row | exits(slices, samples, times, loop.n)
    if switching is not None:
        out |= switching_row(slices, switching, times, samples, loop.n)
    return out, samples, times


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
    ``slice_exit_<signal>[i]``); unchanged without ``slices``. u with the switching set (the row's
    ``switching_exit_u[i]``): its checks instead (`switching_check`), the box of u alone not being the set."""
    if slices is None:
        return found
    n = len(found)
    if signal == "u" and element_name("switching_exit_u", 0, n) in row:
        return [switching_check(c, row[element_name("switching_exit_u", i, n)], slices, hint) for i, c in enumerate(found)]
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


TOLERANCE = 1e-9
"""The switching set's tests accept z within (1 + TOLERANCE)·h·k, and v within U_j widened by TOLERANCE·(|u| + 1)
(the floats of the solve and of the linear program)."""
ROUNDS = 40
"""The rounds of the second quick test (`alternating`), before the exact one."""
LP_LIMIT = 20000
"""The most samples the exact test (a linear program each) is run on; beyond, the premise is not decided."""


@dataclass(frozen=True)
class Switching:
    r"""The switching set's Z and $\hat M$: ``hk`` = h·k (n,), ``mass``(q (n, m)) -> (m, n, n)."""
    hk: np.ndarray
    mass: object


def switching_of(spec, psmc, step):
    """The `Switching` of a run of ``spec`` with the PSMC values ``psmc`` at the step ``step`` (h·k of the run's
    k), or None when the spec states no ``[operating_range] switching``."""
    mass = switching_mass(spec)
    if mass is None:
        return None
    return Switching(float(step) * np.asarray(gain(psmc, "k", spec.n), float), mass)


@dataclass(frozen=True)
class SwitchExit:
    r"""The first sample whose u is outside its slice's switching set: the time, the slice (0-based), the joint
    ``i`` named, its u, its box [lo, hi] in U_j and reach $\sum_l \lvert \hat M_{il} \rvert h k_l$; ``i`` = −1: not
    decided (more than LP_LIMIT samples needed the exact test)."""
    t: float
    slice: int
    i: int
    value: float
    lo: float
    hi: float
    reach: float

    def text(self, slices):
        if self.i < 0:
            return f"not decided: more than {LP_LIMIT} samples needed the exact test of u in U_j + M̂(q)·Z (up to t = {self.t:.6g} s)"
        a, b = slices.edges[self.slice], slices.edges[self.slice + 1]
        return (f"u left U_j + M̂(q)·Z (|z_l| <= h·k_l) of slice {self.slice + 1} of {slices.count} (t mod {slices.window:g} s "
                f"in [{a:.6g}, {b:.6g}]) at t = {self.t:.6g} s: u[{self.i + 1}] = {self.value:.6g}, its box [{self.lo:.6g}, "
                f"{self.hi:.6g}] ± the step's reach {self.reach:.6g}")


def feasible(mass, u, lo, hi, hk):
    """Whether u = v + M̂z with v in [lo, hi] and |z| <= hk: a linear program's feasibility (scipy's HiGHS)."""
    from scipy.optimize import linprog

    slack = TOLERANCE * (np.abs(u) + 1.0)
    res = linprog(np.zeros(len(u)), A_ub=np.vstack([mass, -mass]), b_ub=np.concatenate([u - lo + slack, hi - u + slack]),
                  bounds=[(-b * (1 + TOLERANCE), b * (1 + TOLERANCE)) for b in hk], method="highs")
    return res.status == 0


def alternating(mass, u, lo, hi, hk, rounds=ROUNDS):
    """(m,) bool: the samples shown in U + M̂·Z by alternating between the two parts (all at once): z = M̂⁻¹(u − v)
    clipped to Z, then v = u − M̂z clipped to U, from v = U's centre; shown where u − v − M̂z is within
    TOLERANCE·(|u| + 1) (v and z always lie in their sets)."""
    if not len(u):
        return np.zeros(0, bool)
    v = 0.5 * lo + 0.5 * hi
    for _ in range(rounds):
        z = np.clip(np.linalg.solve(mass, (u - v)[..., None])[..., 0], -hk, hk)
        v = np.clip(u - np.einsum("mij,mj->mi", mass, z), lo, hi)
    gap = u - v - np.einsum("mij,mj->mi", mass, z)
    return np.all(np.abs(gap) <= TOLERANCE * (np.abs(u) + 1.0), axis=1)


def switching_exit(slices, switching, times, q, u):
    """The first sample whose u is outside its slice's U_j + M̂(q)·Z (module docstring), or None.

    Args:
        slices: The spec's `plants.slices.Slices` (its u boxes U_j).
        switching: The run's `Switching`.
        times: (m,) sample times [s].
        q: (n, m) samples of q (M̂ is taken there).
        u: (n, m) samples of u.

    Returns:
        A `SwitchExit`, or None (every sample inside).
    """
    j = slices.index(times)
    lo, hi = slices.u[j, :, 0], slices.u[j, :, 1]                  # (m, n)
    u = np.asarray(u, float).T
    hk = np.asarray(switching.hk, float)
    mass = np.asarray(switching.mass(np.asarray(q, float)), float)
    finite = np.all(np.isfinite(u), axis=1) & np.all(np.isfinite(mass), axis=(1, 2))
    clipped = np.clip(u, lo, hi)
    with np.errstate(all="ignore"):
        rest = np.where(finite[:, None], u - clipped, 0.0)[..., None]
        z = np.linalg.solve(np.where(finite[:, None, None], mass, np.eye(len(hk))), rest)[..., 0]
    sure = finite & np.all(np.abs(z) <= hk * (1 + TOLERANCE), axis=1)
    rest = np.flatnonzero(finite & ~sure)
    sure[rest] = alternating(mass[rest], u[rest], lo[rest], hi[rest], hk)
    for count, k in enumerate(np.flatnonzero(~sure)):
        if count >= LP_LIMIT:
            return SwitchExit(float(times[k]), int(j[k]), -1, float("nan"), float("nan"), float("nan"), float("nan"))
        if finite[k] and feasible(mass[k], u[k], lo[k], hi[k], hk):
            continue
        reach = np.abs(mass[k]) @ hk if finite[k] else np.zeros(len(hk))
        with np.errstate(all="ignore"):
            excess = np.maximum(lo[k] - reach - u[k], u[k] - hi[k] - reach) / np.maximum(reach, 1e-300)
        i = int(np.nanargmax(np.where(np.isfinite(u[k]), excess, np.inf)))
        return SwitchExit(float(times[k]), int(j[k]), i, float(u[k, i]), float(lo[k, i]), float(hi[k, i]), float(reach[i]))
    return None


def switching_row(slices, switching, times, samples, n):
    """{element name of ``switching_exit_u``: the `SwitchExit` on its joint, None on the others}."""
    found = switching_exit(slices, switching, times, samples["q"], samples["u"])
    return {element_name("switching_exit_u", i, n): found if found is not None and found.i in (i, -1) else None
            for i in range(n)}


def switching_check(check, exit_, slices, hint):
    """A coordinate's u premise over the switching set: held, failed at the exit's time, or not decided."""
    if exit_ is None:
        return PlantCheck(check.name, True, None, "every sample's u in its slice's U_j + M̂(q)·Z (|z_l| <= h·k_l)", check.key)
    if exit_.i < 0:
        return PlantCheck(check.name, None, None, exit_.text(slices), check.key)
    return PlantCheck(check.name, False, exit_.t, f"{exit_.text(slices)}: {hint}", check.key, exit_.t)


def beyond(slices, signal, times, values, reach=None, signed=False):
    r"""How far ``signal``'s samples went outside the boxes of their time's slices, per coordinate and side
    (`design.premise_margins` widens the import's margins by it).

    Args:
        slices: The spec's `plants.slices.Slices`.
        signal: ``"q"``, ``"qd"`` or ``"u"``.
        times: (m,) sample times [s].
        values: (n, m) samples of the signal.
        reach: (n, m) or None: each box widened by it per sample (u with the switching set: the step's reach
            $\sum_l \lvert \hat M_{il} \rvert h k_l$, so the box is the hull of $U_j + \hat M(q) Z$, `switching_reach`).
        signed: Whether the amounts are the signed ones: the largest of (low end − sample) and of (sample −
            high end), negative where every sample stayed that far inside (`design.premise_margins.fit` narrows by it).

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
    wide = 0.0 if reach is None else np.asarray(reach, float)
    gone = np.stack([boxes[j, :, 0].T - wide - x, x - boxes[j, :, 1].T - wide], axis=1)      # (n, 2, m)
    gone = np.where(np.isfinite(gone), gone, -np.inf)
    k = np.argmax(gone, axis=2)
    worst = np.take_along_axis(gone, k[..., None], axis=2)[..., 0]
    return (worst, times[k]) if signed else clipped((worst, times[k]))


def clipped(signed):
    """`beyond`'s amounts from its signed ones (``signed=True``): (the amounts, 0 where every sample stayed inside;
    their times, nan there); None stays None."""
    if signed is None:
        return None
    worst, at = signed
    return np.maximum(worst, 0.0), np.where(worst > 0.0, at, np.nan)


def switching_reach(switching, q):
    r"""(n, m): the switching step's reach $\sum_l \lvert \hat M_{il}(q) \rvert h k_l$ at each sample of q (n, m), the
    half-width the switching set adds to U_j per joint (the hull of $\hat M(q) Z$)."""
    mass = np.asarray(switching.mass(np.asarray(q, float)), float)        # (m, n, n)
    return (np.abs(mass) @ np.asarray(switching.hk, float)).T
