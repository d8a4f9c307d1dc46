r"""The import's own premise run: where the loop leaves its tube's slices, the margins widened.

``psmc plant import`` writes the operating set from its margins (`spec_writer.ROBOT_MARGINS` or ``--margin``) and
gains for it; ``psmc check --plant`` then runs the loop and verifies that the state stayed in the set. At a small
h the rule's reduced bandwidth lets the start transient leave the slices (the Panda at 1 ms: q̇ of joint 6 went
0.042 rad/s below its slice's box at t = 0.032 s), so the import's own spec failed its check. Unless
``--no-premise-run``, the import therefore runs that same premise run itself (`premise_run`, by
`verdicts.premise_trace.traced_premises`: the spec written, loaded and registered as ``psmc check --plant`` does
it, `verdicts.premises.loop_system` with the spec's gains and sample time, traced at every step by
`verdicts.slice_premises.traced`, over `premises.DEFAULT_HORIZON`, the checks by `premises.premise_checks`),
measures per coordinate and side how far the state went beyond its
slice's box (`slice_premises.beyond`), and widens (`widen`):

- q and q̇ per joint and side: a slice's margins are the written box's per-side distances to the reference's
  hull (`plants.slices`), so that side of the box moves out until its margin is WIDEN times the state's
  deviation from the reference's slice hull (the margin in effect plus the excursion), within the joint's hard
  limits (`spec_writer.joint_limits`; a side already there is reported as limited);
- u through the global relative margin u (the u box is the model's torque $\pm$ (u·max|u_ref| + the plants'
  spread + the switching's step), `spec_writer.u_tube`, one u for every joint): u grows until every side that
  left holds WIDEN times its deviation, each joint's deviation measured in its own max|u_ref|.

The fit (``settle``'s ``first``: the import's default margins, not a ``--margin`` the user gave): the default margins
are a guess made once for every robot and step (`spec_writer.ROBOT_MARGINS`, 1.3 times the largest deviation seen on
three arms), several times what one arm's loop visits (the Panda at 1 ms: q 0.01 rad against a deviation of 0.0023),
and the proofs' enclosures grow with the slices' widths. So a first run with the sampled gains measures, per joint
and side of q and q̇, the deviation from the reference's slice hull (the side's margin plus `slice_premises.beyond`'s
signed amount), and each side's margin becomes WIDEN times it, at least FIT_FLOORS, never more than before (`fit`).
Measured on the Panda at 1 ms (link masses 1.2x in the model, ±10 %; order-2 forms; `python benchmarks/bench_panda.py
--spec SPEC --slices '' --whole 150`): the bound of max_i W_i/k_i after 150-200 s of CPU was 11.9 with the default
margins over 64 slices (estimate 0.72), 2.42 with q 0.004, qd 0.03 over 64 and 0.88 over 256. The fit gave q
0.001-0.0034 rad and qd 0.01-0.061 rad/s, its premise held with no widening, and ``psmc check --plant`` proved
every condition (max_i W_i/k_i ≤ 0.80, the switching set included).

The import then re-derives the tube's gains on the widened set (the rule's need is taken over the set: a wider
box raises W and so k) and runs again, at most ROUNDS widenings (`settle`). `Outcome.lines` is what the spec's
header and the terminal say: each widening (coordinate, side, time, excursion, margin before and after) and
whether the last run verified the premises.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..plants import tube
from ..verdicts.premise_trace import traced_premises
from ..verdicts.premises import DEFAULT_HORIZON
from . import tube_bounds

WIDEN = 1.5
"""A widened side's margin is WIDEN times the deviation the run showed (margin + excursion): the rule of
`spec_writer.ROBOT_MARGINS` (at least 1.3 times) with room for the larger k the wider set brings."""
ROUNDS = 3
"""The most widenings the import makes (each one re-derives the gains and runs the loop once more)."""
FIT_FLOORS = tube.Margins(q=1e-3, qd=1e-2, u=0.0)
"""The least q and q̇ margins the fit narrows to (`fit`): a tenth of `spec_writer.ROBOT_MARGINS`' q and q̇."""
SIDES = ("low", "high")
ABSOLUTE = ("q", "qd")
SIGNALS = ("q", "qd", "u")


@dataclass(frozen=True)
class Excursion:
    """A coordinate's side that left its slices' boxes on a run, and the margin widened for it.

    Attributes:
        signal: ``"q"``, ``"qd"`` or ``"u"``.
        coordinate: The joint's name.
        side: 0 (below the low ends) or 1 (above the high ends).
        t: The time of the farthest sample [s].
        amount: How far that sample lay outside its slice's box.
        before: The margin in effect: that side's distance of the box to the reference's hull (q, q̇), or
            the global relative u.
        after: The widened margin (same kind).
        limited: Whether a hard limit stopped the widening short of WIDEN times the deviation.
    """
    signal: str
    coordinate: str
    side: int
    t: float
    amount: float
    before: float
    after: float
    limited: bool = False

    def text(self):
        where = ("below", "above")[self.side]
        what = "the relative margin u" if self.signal == "u" else f"its {SIDES[self.side]} margin"
        return (f"{self.signal}[{self.coordinate}] went {self.amount:.4g} {where} its slice's box at t = {self.t:.4g} s: "
                f"{what} {self.before:.4g} -> {self.after:.4g}" + (" (held by its hard limit)" if self.limited else ""))


@dataclass
class Widening:
    """The margins in effect: the global ones (u widened there) and, per (signal, joint, side) of q and q̇, an
    absolute margin that replaces the written box's side; ``rounds`` the excursions each widening answered."""
    margins: tube.Margins
    sides: dict = field(default_factory=dict)
    rounds: list = field(default_factory=list)
    fitted: list = field(default_factory=list)      # `fit`'s (signal, joint, side, before, after), if it ran

    def apply(self, data, limits):
        """``data`` (the spec's data before its gains) with the widened sides of [operating_range] q and qd: the
        reference's hull $\\mp$ the side's margin, within the hard ``limits`` (`spec_writer.joint_limits`)."""
        hulls = reference_hulls(data)
        for (signal, i, side), margin in self.sides.items():
            edge = hulls[signal][i, side] + (margin if side else -margin)
            hard = limits[signal][i, side]
            data["operating_range"][signal][i][side] = float(min(edge, hard) if side else max(edge, hard))
        return data


@dataclass
class Run:
    """One premise run: the checks (`premises.PREMISES` order), {signal: `slice_premises.beyond`} and {"q", "qd": the
    same, signed}."""
    checks: list
    beyond: dict
    signed: dict = field(default_factory=dict)

    def left(self):
        """Whether some coordinate left its slices' boxes."""
        return any(found is not None and np.any(found[0] > 0.0) for found in self.beyond.values())

    def summary(self):
        mark = {True: "held", False: "FAILED", None: "not measured"}
        return ", ".join(f"{c.key} {mark[c.holds]}" for c in self.checks)


@dataclass
class Outcome:
    """What the import's premise runs found: the widening and the last run."""
    widening: Widening
    last: Run
    horizon: float

    def held(self):
        """Whether the last run verified every premise (`premises.PREMISES`: the slices, the sampled bound, no
        divergence)."""
        return all(c.holds is True for c in self.last.checks)

    def lines(self):
        """The spec's header lines (and the terminal's)."""
        out = [f"premise run (psmc check --plant's: the spec's loop for T = {self.horizon:g} s, traced, every sample "
               f"against its slice's box), widening a side that left to {WIDEN:g}x its deviation, at most {ROUNDS} rounds:"]
        out += fit_lines(self.widening.fitted)
        for number, found in enumerate(self.widening.rounds, 1):
            out += [f"  round {number}: {x.text()}" for x in found]
        count = len(self.widening.rounds)
        state = "verified" if self.held() else "NOT verified"
        out.append(f"  premise {state} {after(count)}: {self.last.summary()}")
        return out

    def warning(self):
        """The one-line warning when the last run did not verify the premises, else None."""
        if self.held():
            return None
        count = len(self.widening.rounds)
        if not self.last.left():
            return (f"warning: the premise run {after(count)} does not verify every "
                    f"premise ({self.last.summary()}): psmc check --plant will say which and why")
        gone = [f"{signal}[{i + 1}]" for signal, found in self.last.beyond.items() if found is not None
                for i in np.nonzero(np.any(found[0] > 0.0, axis=1))[0]]
        return (f"warning: {after(count)} the premise run still leaves its slices "
                f"({', '.join(gone)}): psmc check --plant will fail its premise; widen --margin by hand")


def fit_lines(fitted):
    """The header's lines of `fit`: per signal, how many sides were narrowed and the range of their margins."""
    out = []
    for signal in ABSOLUTE:
        rows = [x for x in fitted if x[0] == signal]
        if rows:
            after_ = [x[4] for x in rows]
            out.append(f"  fit: {signal} margins narrowed to {WIDEN:g}x a first run's deviation on {len(rows)} sides "
                       f"(now {min(after_):.4g}..{max(after_):.4g}, floor {getattr(FIT_FLOORS, signal):g})")
    return out


def after(count):
    """'with no widening', 'after 1 widening' or 'after N widenings'."""
    return "with no widening" if count == 0 else f"after {count} widening{'' if count == 1 else 's'}"


def reference_hulls(data):
    """{"q", "qd"}: the hulls (n, 2) of the reference's q_d and q̇_d over the tube's window (`tube.operating_set`
    without margins or limits)."""
    found = tube.operating_set(data["reference"], len(data["q"]), margins=tube.Margins(0.0, 0.0, 0.0))
    return {key: found[key] for key in ABSOLUTE}


def premise_run(path, horizon=DEFAULT_HORIZON, fmu_dir=None):
    """The premise run of ``psmc check --plant PATH`` (its loop, gains, step and horizon; traced): a `Run`
    (`verdicts.premise_trace.traced_premises`)."""
    return Run(*traced_premises(path, horizon, fmu_dir))


def fit(widening, data, run, floors, factor=WIDEN):
    """Narrow ``widening``'s q and q̇ sides to ``factor`` times the deviation ``run`` showed (module docstring:
    the fit): each side's margin becomes max(floor, ``factor``·deviation), where the deviation is the side's margin
    in effect plus ``run``'s signed amount there (how far the state went beyond the reference's slice hull on that
    side, negative inside it), and ``floors`` (`tube.Margins`) the least absolute q and q̇ margins. A side is only
    narrowed, never widened (`widen` does that). Returns (signal, joint, side, before, after) of each side narrowed."""
    hulls, found = reference_hulls(data), []
    for signal in ABSOLUTE:
        if run.signed.get(signal) is None:
            continue
        amount = run.signed[signal][0]
        box = np.asarray(data["operating_range"][signal], float)
        floor = getattr(floors, signal)
        for i in range(box.shape[0]):
            for side in (0, 1):
                before = float(box[i, 1] - hulls[signal][i, 1] if side else hulls[signal][i, 0] - box[i, 0])
                want = max(floor, factor * (before + float(amount[i, side])))
                if want < before:
                    widening.sides[(signal, i, side)] = want
                    found.append((signal, i, side, before, want))
    return found


def widen(widening, data, inputs, run, limits, factor=WIDEN):
    """Widen ``widening`` where ``run`` left its slices (module docstring), from the set of ``data`` (the spec's
    data the run was on) and its ``inputs`` (`spec_writer.TubeInputs`); ``limits`` the hard limits {"q", "qd",
    "u"} (n, 2). Returns the `Excursion`s (also appended to ``widening.rounds``)."""
    names, hulls, found = list(data["q"]), reference_hulls(data), []
    for signal in ABSOLUTE:
        if run.beyond.get(signal) is None:
            continue
        amount, at = run.beyond[signal]
        box = np.asarray(data["operating_range"][signal], float)
        for i, side in np.argwhere(amount > 0.0):
            before = float(box[i, 1] - hulls[signal][i, 1] if side else hulls[signal][i, 0] - box[i, 0])
            want = factor * (before + float(amount[i, side]))
            room = float(limits[signal][i, 1] - hulls[signal][i, 1] if side else hulls[signal][i, 0] - limits[signal][i, 0])
            after = max(before, min(want, room))
            widening.sides[(signal, int(i), int(side))] = after
            found.append(Excursion(signal, names[i], int(side), float(at[i, side]), float(amount[i, side]), before, after,
                                   after < want))
    found += _widen_u(widening, data, inputs, run, limits, factor)
    widening.rounds.append(found)
    return found


def _widen_u(widening, data, inputs, run, limits, factor):
    """The u part of `widen`: the global relative margin u raised so that every side that left holds ``factor``
    times its deviation (each joint's in its own max|u_ref|; the written box's δ = its distance to the hull)."""
    if run.beyond.get("u") is None or not np.any(run.beyond["u"][0] > 0.0):
        return []
    amount, at = run.beyond["u"]
    found = tube.operating_set(data["reference"], len(data["q"]), tube_bounds.inverse(inputs.estimate),
                               replace(widening.margins, u=0.0), points=inputs.points)
    hull, box = found["u_ref"], np.asarray(data["operating_range"]["u"], float)
    scale = np.max(np.abs(hull), axis=1)
    delta = np.stack([hull[:, 0] - box[:, 0], box[:, 1] - hull[:, 1]], axis=1)
    left = np.argwhere(amount > 0.0)
    raise_by = [((factor * (delta[i, s] + amount[i, s]) - delta[i, s]) / scale[i]) if scale[i] > 0.0 else 0.0 for i, s in left]
    before = widening.margins.u
    widening.margins = replace(widening.margins, u=before + max(raise_by))
    hard = np.asarray(limits["u"], float)
    return [Excursion("u", data["q"][i], int(s), float(at[i, s]), float(amount[i, s]), before, widening.margins.u,
                      bool(scale[i] == 0.0 or box[i, s] == hard[i, s])) for i, s in left]


def settle(widening, derive, write, path, limits, rounds=ROUNDS, horizon=DEFAULT_HORIZON, log=print, first=None):
    """The import's premise runs.

    ``derive(widening)`` -> (data, inputs, header lines) derives the set and its gains for ``widening``,
    ``write(data, widening, lines)`` writes the spec to ``path``; then the premise run (`premise_run`) and, while
    it leaves the slices, at most ``rounds`` widenings (`widen`, each excursion logged by ``log``), each followed
    by a new derivation and run. The spec is written last with the outcome's lines (`Outcome.lines`; its data
    is the last run's, bit for bit). With ``first`` (a quick ``derive``, the sampled gains), the fit comes
    before: the spec of ``first(widening)`` is run once and its q and q̇ margins are narrowed to what that run
    visited (`fit`), then the rounds above start from the narrowed set.

    Args:
        widening: The margins to start from (`Widening`), changed in place.
        derive: The set and gains of a widening.
        write: Writes the spec.
        path: The spec's file.
        limits: The hard limits {"q", "qd", "u"} (n, 2) the set lies within.
        rounds: The most widenings.
        horizon: The premise run's T [s].
        log: Called with each widening's line.

    Returns:
        The `Outcome`.
    """
    if first is not None:
        data, _, lines = first(widening)
        write(data, widening, lines)
        widening.fitted = fit(widening, data, premise_run(path, horizon), FIT_FLOORS)
        if widening.fitted:
            log("premise run: " + "; ".join(line.strip() for line in fit_lines(widening.fitted)))
    data, inputs, lines = derive(widening)
    for number in range(rounds + 1):
        write(data, widening, lines)
        run = premise_run(path, horizon)
        if not run.left() or number == rounds:
            break
        before = (widening.margins, dict(widening.sides))
        for x in widen(widening, data, inputs, run, limits):
            log(f"premise run: widened {x.text()}")
        if (widening.margins, widening.sides) == before:     # every side that left is held by its hard limit
            break
        data, inputs, lines = derive(widening)
    outcome = Outcome(widening, run, horizon)
    write(data, widening, lines + outcome.lines())
    return outcome
