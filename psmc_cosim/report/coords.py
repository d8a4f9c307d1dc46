"""Per-coordinate views for the report's checks (n-DOF contract section 4): coordinate i's
Monitor numbers, gains and trace columns. Coordinate i (0-based) of an n-DOF loop is named
``name[i+1]`` (FMI 2 element names); for n = 1 every name is the scalar one, so a check written
per coordinate reads for one coordinate exactly what it read before."""
from __future__ import annotations

import math

import numpy as np

from .format import fmt


def n_of(ctx):
    """The coordinates of the report's plant: 1 for the built-in vehicle and a scalar spec."""
    return 1 if ctx.spec is None else int(getattr(ctx.spec, "n", 1))


def name(base, i, n):
    """A per-coordinate signal or metric of coordinate i: ``base`` for n = 1, else ``base[i+1]``."""
    return base if n == 1 else f"{base}[{i + 1}]"


def monitor(values, i, n):
    """Coordinate i's Monitor numbers by base name: for n = 1 the Monitor's own dict; for n > 1 a
    copy whose per-coordinate entries (``x[i+1]``) replace the maxima over coordinates (``x``)."""
    if n == 1:
        return values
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
    return ctx.spec.coordinates[i] if n_of(ctx) > 1 else ""


def unit(ctx, kind, i, default="m"):
    """The unit of ``kind`` (q, qd, u) of coordinate i: ``default`` for n = 1 (the report's own
    units), else the spec's (one string for every coordinate, or a list)."""
    if n_of(ctx) == 1:
        return default
    units = (getattr(ctx.spec, "units", None) or {}).get(kind, "")
    return element(units, i) if units else ""


def listing(ctx, texts):
    """'shoulder: a; elbow: b' of one text per coordinate (n = 1: the text itself)."""
    if n_of(ctx) == 1:
        return texts[0]
    return "; ".join(f"{label(ctx, i)}: {t}" for i, t in enumerate(texts))


def titled(ctx, i, title):
    """A plot's title for coordinate i: 'shoulder: title' (n = 1: the title itself)."""
    return title if n_of(ctx) == 1 else f"{label(ctx, i)}: {title}"


def rows_of(ctx):
    """What the bound claims count: runs (n = 1), or (run, coordinate) rows."""
    return "runs" if n_of(ctx) == 1 else "(run, coordinate) rows"


def worst(ctx, rows, measured, bound):
    """For n > 1: '; largest measured / bound: shoulder x, elbow y' over each coordinate's rows."""
    n = n_of(ctx)
    if n == 1:
        return ""
    out = []
    for i in range(n):
        suffix = f" ({label(ctx, i)})"
        ratios = [r[measured] / r[bound] for r in rows if r["key"].endswith(suffix) and r[bound]]
        out.append(f"{label(ctx, i)} {fmt(max(ratios, default=math.nan))}")
    return f"; largest {'sup |s|' if measured == 'sup_s' else 'sup |e1|'} / bound: {', '.join(out)}"
