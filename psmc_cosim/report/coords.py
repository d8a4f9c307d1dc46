"""Per-coordinate views for the report's checks (n-DOF contract section 4): coordinate i's
Monitor numbers, gains and trace columns. Coordinate i (0-based) of an n-DOF loop is named
``name[i+1]`` (FMI 2 element names); for n = 1 every name is the scalar one, so a check written
per coordinate reads for one coordinate exactly what it read before."""
from __future__ import annotations

import math

import numpy as np

from ..plants.symbols import element as element_name
from ..plants.symbols import wording
from .format import fmt


def n_of(ctx):
    """The coordinates of the report's plant: 1 for the built-in vehicle and a scalar spec."""
    return 1 if ctx.spec is None else ctx.spec.n


def name(base, i, n):
    """A per-coordinate signal or metric of coordinate i: ``base`` for n = 1, else ``base[i+1]``."""
    return element_name(base, i, n)


def monitor(values, i, n):
    """Coordinate i's Monitor numbers by base name: a copy of the Monitor's dict whose per-coordinate
    entries (``x[i+1]``) replace the maxima over coordinates (``x``); a Monitor of one coordinate
    has no such entries, so its copy is its own numbers."""
    suffix = f"[{i + 1}]"
    return dict(values) | {k[:-len(suffix)]: v for k, v in values.items() if k.endswith(suffix)}


def element(value, i):
    """Coordinate i's value of a parameter given as one value (every coordinate) or a list."""
    return value[i] if isinstance(value, (list, tuple, np.ndarray)) else value


def param(run, quick, key, i=0):
    """The run's value of parameter ``key`` for coordinate i (a scalar parameter: itself)."""
    return element(run.system(quick).get(key), i)


def label(ctx, i):
    """Coordinate i's name from spec.coordinates ("" for n = 1)."""
    return wording(n_of(ctx), "", ctx.spec.coordinates[i] if ctx.spec is not None else "")


def prefix(ctx, i):
    """What a row of coordinate i starts with: 'shoulder: ' (n = 1: nothing)."""
    return wording(n_of(ctx), "", f"{label(ctx, i)}: ")


def unit(ctx, kind, i, default="m"):
    """The unit of ``kind`` (q, qd, u) of coordinate i: ``default`` for n = 1 (the report's own
    units), else the spec's (one string for every coordinate, or a list)."""
    units = ctx.spec.units.get(kind) if ctx.spec is not None else None
    return wording(n_of(ctx), default, (element(units, i) if units else None) or "")


def listing(ctx, texts):
    """'shoulder: a; elbow: b' of one text per coordinate (n = 1: the text itself)."""
    return wording(n_of(ctx), texts[0], "; ".join(f"{label(ctx, i)}: {t}" for i, t in enumerate(texts)))


def titled(ctx, i, title):
    """A plot's title for coordinate i: 'shoulder: title' (n = 1: the title itself)."""
    return wording(n_of(ctx), title, f"{label(ctx, i)}: {title}")


def rows_of(ctx):
    """What the bound claims count: runs (n = 1), or (run, coordinate) rows."""
    return wording(n_of(ctx), "runs", "(run, coordinate) rows")


def worst(ctx, rows, measured, bound):
    """'; largest measured / bound: shoulder x, elbow y' over each coordinate's rows ("" for one
    coordinate: its rows are the runs', keyed by run alone)."""
    n, out = n_of(ctx), []
    for i in range(n):
        suffix = f" ({label(ctx, i)})"
        ratios = [r[measured] / r[bound] for r in rows if r.get("key", "").endswith(suffix) and r[bound]]
        out.append(f"{label(ctx, i)} {fmt(max(ratios, default=math.nan))}")
    return wording(n, "", f"; largest {'sup |s|' if measured == 'sup_s' else 'sup |e1|'} / bound: {', '.join(out)}")
