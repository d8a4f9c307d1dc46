"""The operating set of a spec: the reference's tube, as box hulls over time.

A verdict holds while the state stays in the operating set; the loop visits a thin tube around
the reference, so the set is that tube rather than the whole box of the hard limits. Per
coordinate i, over the times T (one period when every coordinate is a sine or square wave of one
period, else the default experiment's [0, HORIZON]):

    q_i  in [min_t q_d,i − δq,  max_t q_d,i + δq]
    q̇_i  in [min_t q̇_d,i − δv,  max_t q̇_d,i + δv]
    u_i  in [min_t u_ref,i − δu_i,  max_t u_ref,i + δu_i],   δu_i = u·max_t |u_ref,i| + need_i

with u_ref(t) the torque the model needs along the reference, M̂(q_d)q̈_d + ĉ(q_d, q̇_d) + ĝ(q_d)
(general form: B̂⁻¹(q̈_d − f̂)), given by the caller as ``inverse(q, qd, qdd)``, and ``need_i`` an
absolute torque the caller adds for what the relative margin cannot see (the initial transient,
the model's uncertainty, the chatter). Each interval is then intersected with the hard limits
(joint, velocity and effort limits). The margins are `Margins`: δq absolute (rad or m), δv
absolute (rad/s or m/s), u relative to the largest |u_ref,i| along the reference.

The reference is evaluated with the Reference FMU's formulas (fmus/Reference/model.c): with
ω = 2π/period and θ = ω·t + phase, a sine is offset + amplitude·sin θ (q̇_d = amplitude·ω·cos θ,
q̈_d = −amplitude·ω²·sin θ); "gap" is the sine but 0 (every derivative too) for gap_start <= t <
gap_end; "square" is offset ± amplitude (the sign of sin θ) with zero derivatives. The times
sampled include every extremum of sin θ and cos θ inside T, so a sine's span is exactly
offset ± amplitude and its speed 2π·amplitude/period.

A spec written with the tube (``psmc plant import``) states its margins in a comment line
``# margins: q=0.05,qd=0.2,u=0.3`` (`margins_line`), which `stated_margins` reads back (the
premise run names the margin to widen).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from ..errors import PsmcError

HORIZON = 10.0      # [s]: the default experiment (the premise run's horizon)
POINTS = 801        # times per period sampled (besides the extrema)
SHAPES = {"sine": 0, "gap": 1, "square": 2}
# the Reference FMU's parameter defaults (fmus/Reference/component.toml)
DEFAULTS = {"shape": 0, "amplitude": 0.015, "period": 4.0, "offset": 0.015, "phase": -math.pi / 2,
            "gap_start": 3.0, "gap_end": 5.0}
MARGIN_FORM = "--margin q=RAD,qd=RAD_PER_S,u=FRACTION (each optional, each a finite number >= 0)"


class TubeError(PsmcError):
    """A bad margin or a reference the tube cannot be taken of."""


class KeyedText:
    """A dataclass of a KEY=VALUE flag (`parse_keyed`): ``text()`` writes it back in that form."""

    def text(self):
        return ",".join(f"{f.name}={getattr(self, f.name):g}" for f in fields(self))


@dataclass(frozen=True)
class Margins(KeyedText):
    """δq (absolute, rad or m), δv (absolute, rad/s or m/s), u (relative to max |u_ref|)."""
    q: float = 0.05
    qd: float = 0.2
    u: float = 0.3


@dataclass(frozen=True)
class Allowed:
    """The range a KEY=VALUE number of a flag may take: [lo, hi], or [lo, hi) with ``open_hi``;
    hi = inf means any finite number >= lo."""
    lo: float = 0.0
    hi: float = math.inf
    open_hi: bool = False

    def text(self):
        if math.isinf(self.hi):
            return f"a finite number >= {self.lo:g}"
        return f"in [{self.lo:g}, {self.hi:g}{')' if self.open_hi else ']'}"

    def holds(self, x):
        return math.isfinite(x) and self.lo <= x and (x < self.hi if self.open_hi else x <= self.hi)


def parse_keyed(text, flag, allowed, form, error=None):
    """"a=1,b=2" -> {key: float} for a flag of KEY=VALUE items (each key at most once, any
    subset): ``allowed`` {key: Allowed}; a bad item raises ``error`` (default TubeError) with one
    line naming ``flag``, the item, the key's allowed range and ``form``."""
    error, values = error or TubeError, {}
    for item in (text or "").replace(" ", "").split(","):
        key, eq, value = item.partition("=")
        if not eq or key not in allowed:
            raise error(f"{flag} {text!r}: {item!r} is not KEY=VALUE with KEY one of {', '.join(allowed)}; expected {form}")
        if key in values:
            raise error(f"{flag} {text!r}: {key} given twice; expected {form}")
        try:
            number = float(value)
        except ValueError:
            raise error(f"{flag} {text!r}: {key}={value!r} is not a number; expected {form}") from None
        if not allowed[key].holds(number):
            raise error(f"{flag} {text!r}: {key} must be {allowed[key].text()}, got {value}; expected {form}")
        values[key] = number
    return values


def parse_margins(text, flag="--margin", base=Margins()):
    """"q=0.05,qd=0.2,u=0.3" (any of them; the rest ``base``'s) -> Margins; TubeError naming
    ``flag``, the allowed range and the form otherwise (`parse_keyed`)."""
    return replace(base, **parse_keyed(text, flag, {f.name: Allowed() for f in fields(Margins)}, MARGIN_FORM))


def margins_line(margins):
    """The spec's comment text stating the margins (read back by `stated_margins`)."""
    return f"margins: {margins.text()}"


_STATED = re.compile(r"^#\s*margins:\s*(\S+)\s*$", re.MULTILINE)


def stated_margins(path):
    """The Margins a spec file states in its ``# margins: ...`` line, or None (no such line, or
    the file unreadable, or ``path`` None)."""
    if path is None:
        return None
    try:
        found = _STATED.search(Path(path).read_text(encoding="utf-8"))
        return None if found is None else parse_margins(found.group(1))
    except (OSError, TubeError):
        return None


def parameters(reference, n):
    """{name: (n,) float array} of the Reference's parameters: the spec's [reference] (one value
    or n, shapes by name or number), the FMU's defaults for the rest."""
    out = {}
    for name, default in DEFAULTS.items():
        value = reference.get(name, default)
        values = value if isinstance(value, list | tuple | np.ndarray) else [value] * n
        if len(values) != n:
            raise TubeError(f"reference.{name}: {len(values)} values for {n} coordinates")
        if name == "shape":
            values = [SHAPES.get(v, v) if isinstance(v, str) else v for v in values]
            if any(v not in SHAPES.values() for v in values):
                raise TubeError(f"reference.shape: {value!r} is not one of {', '.join(SHAPES)}")
        out[name] = np.asarray(values, float)
    if np.any(out["period"] <= 0) or not np.all(np.isfinite(out["period"])):
        raise TubeError(f"reference.period must be > 0, got {out['period'].tolist()}")
    return out


def evaluate(par, t):
    """(q_d, q̇_d, q̈_d), each (n, len(t)), at the times ``t`` (the Reference FMU's formulas)."""
    t = np.asarray(t, float)[None, :]
    w = (2.0 * math.pi / par["period"])[:, None]
    a = w * t + par["phase"][:, None]
    A, shape = par["amplitude"][:, None], par["shape"][:, None]
    q = par["offset"][:, None] + A * np.sin(a)
    qd, qdd = A * w * np.cos(a), -A * w * w * np.sin(a)
    square = shape == SHAPES["square"]
    q = np.where(square, par["offset"][:, None] + np.where(np.sin(a) >= 0.0, A, -A), q)
    gap = (shape == SHAPES["gap"]) & (t >= par["gap_start"][:, None]) & (t < par["gap_end"][:, None])
    zero = square | gap
    return np.where(gap, 0.0, q), np.where(zero, 0.0, qd), np.where(zero, 0.0, qdd)


def window(par, horizon=HORIZON):
    """The time span T the hulls are taken over: one period when every coordinate is a sine or
    a square of the same period, else [0, horizon]."""
    periods = set(par["period"].tolist())
    if len(periods) == 1 and not np.any(par["shape"] == SHAPES["gap"]):
        return min(periods.pop(), horizon)
    return horizon


def times(par, span):
    """The sampled times in [0, span]: POINTS per (shortest) period plus, per coordinate, every
    extremum of sin θ and cos θ (θ = kπ/2) and the gap's ends."""
    shortest = float(np.min(par["period"]))
    out = [np.linspace(0.0, span, max(2, int(math.ceil(POINTS * span / shortest)) + 1))]
    for period, phase in zip(par["period"], par["phase"]):
        w = 2.0 * math.pi / period
        k = np.arange(math.ceil(2 * phase / math.pi), math.floor(2 * (w * span + phase) / math.pi) + 1)
        out.append((k * math.pi / 2 - phase) / w)
    out.append(np.concatenate([par["gap_start"], par["gap_end"]]))
    t = np.concatenate(out)
    return np.unique(t[(t >= 0.0) & (t <= span)])


def reference_hull(reference, n, horizon=HORIZON):
    """(t, q_d, q̇_d, q̈_d) sampled over the tube's window, and the hulls [min, max] of q_d and
    q̇_d, each (n, 2)."""
    par = parameters(reference, n)
    t = times(par, window(par, horizon))
    q, qd, qdd = evaluate(par, t)
    return t, q, qd, qdd


def _hull(x):
    return np.stack([x.min(axis=1), x.max(axis=1)], axis=1)


def _clip(box, limits, what):
    """``box`` (n, 2) intersected with the hard ``limits`` (n, 2, ±inf allowed) or None."""
    if limits is None:
        return box
    limits = np.asarray(limits, float)
    out = np.stack([np.maximum(box[:, 0], limits[:, 0]), np.minimum(box[:, 1], limits[:, 1])], axis=1)
    bad = np.nonzero(out[:, 0] >= out[:, 1])[0]
    if bad.size:
        i = int(bad[0])
        raise TubeError(f"the reference's tube of {what}[{i + 1}] [{box[i, 0]:g}, {box[i, 1]:g}] lies outside its "
                        f"limits [{limits[i, 0]:g}, {limits[i, 1]:g}]")
    return out


def operating_set(reference, n, inverse=None, margins=Margins(), limits=None, need=None, points=None,
                  horizon=HORIZON):
    """The tube as {"q", "qd", "u", "u_ref"} boxes (n, 2) (module docstring). ``inverse(q, qd,
    qdd)`` -> u (n, m) on (n, m) arrays: None leaves u (and u_ref) None. ``limits`` {"q", "qd",
    "u"}: hard limits (n, 2) each, or None; ``need`` (n,): the absolute torque added to δu;
    ``points`` (n, m): further torques the u box must hold (e.g. the hold at t = 0)."""
    limits = limits or {}
    _, q_d, qd_d, qdd_d = reference_hull(reference, n, horizon)
    out = {"q": _clip(_hull(q_d) + [-margins.q, margins.q], limits.get("q"), "q"),
           "qd": _clip(_hull(qd_d) + [-margins.qd, margins.qd], limits.get("qd"), "qd"), "u": None, "u_ref": None}
    if inverse is None:
        return out
    u_ref = np.asarray(inverse(q_d, qd_d, qdd_d), float)
    if points is not None:
        u_ref = np.hstack([u_ref, np.asarray(points, float).reshape(n, -1)])
    hull = _hull(u_ref)
    delta = margins.u * np.max(np.abs(u_ref), axis=1) + (0.0 if need is None else np.asarray(need, float))
    out["u_ref"] = hull
    out["u"] = _clip(hull + np.stack([-delta, delta], axis=1), limits.get("u"), "u")
    return out
