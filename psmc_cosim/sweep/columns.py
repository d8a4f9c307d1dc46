"""A run's row columns from the Monitor's outputs, for a loop of n coordinates.

A metric the Monitor measures per coordinate is a column per coordinate, its element
(`symbols.element`: ``max_e1[1]`` .. ``max_e1[n]``), and ``max_e1``, their aggregate over the
coordinates (contract section 4: the FMU gives only the elements). For n = 1 the one element is
the metric itself, its own aggregate: one column, the Monitor output of that name, as before.
The aggregates:

    m = max_i m[i]                       for every metric but the ones below,
    min_x = min_i min_x[i]               (x = q, qd, u: the lowest value any coordinate took),
    first-time metrics (box_exit_x, s_exit_time; -1 while none) = the earliest t >= 0 over
                                         the coordinates, -1 when no coordinate has one,
    fault_error = the element of largest magnitude (a signed error, as per coordinate).

A metric the Monitor gives as a scalar (box_exit_time, box_exit_signal) is one column for
every n. ``box_exit_signal`` codes the first signal out of its box as 3 (i - 1) + 1, 2, 3 for
q_i, qd_i, u_i (`decode_box_exit_signal`).
"""
from __future__ import annotations

import math

from ..plants.symbols import elements, indexed

FIRST_TIMES = ("box_exit_q", "box_exit_qd", "box_exit_u", "s_exit_time")
MINIMA = ("min_q", "min_qd", "min_u")
SIGNED = ("fault_error",)
SIGNALS = ("q", "qd", "u")


def element(name, i):
    """The Monitor output of coordinate ``i`` (1-based) of metric ``name``."""
    return f"{name}[{i}]"


def base(name):
    """``max_e1`` of ``max_e1[2]`` (a name without an index is its own base)."""
    return name.partition("[")[0]


def per_coordinate(metric, outputs):
    """True when the Monitor (its output names ``outputs``) has ``metric`` per coordinate."""
    return element(metric, 1) in outputs


def expand(metrics, n, outputs=None):
    """The row columns of ``metrics`` for a loop of ``n`` coordinates: each per-coordinate metric's
    n elements followed by its aggregate, the metric itself (``outputs``: the Monitor's output
    names; None: every metric but box_exit_time and box_exit_signal is per coordinate, as the
    Monitor declares them). For n = 1 the element is the metric: ``metrics`` itself."""
    out = []
    for m in metrics:
        if (per_coordinate(m, outputs) if outputs is not None else m not in ("box_exit_time", "box_exit_signal")):
            out.extend(e for e in elements(m, n) if e != m)
        out.append(m)
    return tuple(out)


def aggregate(metric, values):
    """The aggregate over coordinates of ``metric``'s per-coordinate ``values`` (module docstring)."""
    values = [float(v) for v in values]
    if metric in MINIMA:
        return min(values)
    if metric in FIRST_TIMES:
        times = [v for v in values if v >= 0.0]
        return min(times) if times else -1.0
    if metric in SIGNED:
        return max(values, key=abs)
    if any(math.isnan(v) for v in values):
        return math.nan
    return max(values)


def with_aggregates(values, metrics, n):
    """``values`` (the Monitor's outputs by name, elements ``m[i]``) with the aggregate column of
    every per-coordinate metric of ``metrics`` added (n = 1: no elements, a copy of ``values``)."""
    row = dict(values)
    for m in metrics:
        if m not in row and per_coordinate(m, row):
            row[m] = aggregate(m, [row[element(m, i)] for i in range(1, n + 1)])
    return row


def decode_box_exit_signal(code, n=1):
    """(signal, coordinate) of the Monitor's box_exit_signal ``code``: 3 (i - 1) + 1, 2, 3 mean
    q_i, qd_i, u_i (for n = 1: 1, 2, 3 are q, qd, u); (None, None) for 0 (nothing left its box).
    ValueError for a code outside 0 .. 3 n."""
    code = int(code)
    if code == 0:
        return None, None
    if not 1 <= code <= 3 * n:
        raise ValueError(f"box_exit_signal = {code} is outside 0 .. {3 * n} for {n} coordinate(s)")
    i, j = divmod(code - 1, 3)
    return SIGNALS[j], i + 1


def box_exit_text(code, n=1, coordinates=None):
    """The box_exit_signal ``code`` of a loop of ``n`` coordinates as a name: "q", "qd", "u" for
    n = 1; "qd[2]" (or "qd[elbow]" given the coordinates' names) for several; "" for 0."""
    signal, i = decode_box_exit_signal(code, n)
    if signal is None:
        return ""
    return indexed(signal, coordinates[i - 1] if coordinates else i, n)
