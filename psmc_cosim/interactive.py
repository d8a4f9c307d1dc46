"""Interactive plots for the HTML pages (report, sweep, tune): offline, zoomable down to single steps.

A page calls ``plot(series, ...)`` for each plot (an HTML fragment: the interactive element, its
data, and the static SVG for print, PDF and readers without JavaScript) and puts ``assets()`` once
in the page (the vendored uPlot library, psmc_cosim/vendor/uplot/, and the script that draws every
plot: the page makes no request). Each interactive plot is a ``<div class="psmc-plot">`` that the
script marks ``data-ready="true"`` once drawn. The reader drags to zoom, shift-drags or
shift-wheels to pan, wheels to zoom at the cursor, double-clicks to reset, reads the values under
the cursor in the legend and clicks a legend entry to hide or show its series; a button per
full-rate window zooms to it.

A series is one of
- points ``x, y``: drawn as given (``points=True``: markers only); more points than the plot has
  pixel columns are folded to the min and max per column, on the page, as they are shown;
- an ``Envelope``: the exact min and max of every step per column of the whole run (the overview),
  optionally with ``Window``s: every step of short stretches (t0 + i h), shown whenever the view
  lies inside one of them; a view with more steps than columns folds them to min/max per column.

Within a column of width dt the overview draws a vertical stroke from min to max: a signal that
chatters by A within dt shows a band of height A, never an alias of a sampled trace.

For example, the tune page's plot of the trials:

```python
from psmc_cosim import interactive
html = interactive.plot([interactive.Series("objective", x=trials, y=values, points=True)],
                        title="trials", ylabel="max |e1| [m]", xlabel="trial", svg=static_svg)
page = f"<html><head>{interactive.assets()}</head><body>{html}</body></html>"
```

The data travel as base64 float32 (values) and float64 (explicit x); times of envelopes and windows
as (t0, dt) in JSON.
"""
from __future__ import annotations

import base64
import itertools
import json
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from typing import TYPE_CHECKING

import markupsafe
import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence

    from numpy.typing import ArrayLike

COLUMNS = 1200
"""The overview's columns: about the pixels of a plot across the page."""
_IDS = itertools.count()


@dataclass(frozen=True)
class Envelope:
    """min ``lo[i]`` and max ``hi[i]`` of a signal over every step in [t0 + i dt, t0 + (i + 1) dt)."""
    t0: float
    """The first bucket's start (s)."""
    dt: float
    """The buckets' width (s)."""
    lo: np.ndarray
    """The minimum per bucket."""
    hi: np.ndarray
    """The maximum per bucket."""


@dataclass(frozen=True)
class Window:
    """Every step of a stretch: ``values[i]`` at t0 + i h; ``label`` names it on the page."""
    t0: float
    """The first step's time (s)."""
    h: float
    """The step (s)."""
    values: np.ndarray
    """The signal at every step."""
    label: str = ""
    """The stretch's name (its zoom button)."""

    @property
    def t1(self) -> float:
        """The last step's time (s)."""
        return self.t0 + (len(self.values) - 1) * self.h


@dataclass(frozen=True)
class Series:
    """One plotted series: points (``x``, ``y``) or an ``envelope`` with full-rate ``windows``."""
    label: str
    """The legend's name."""
    x: np.ndarray | None = None
    """The points' x (with ``y``), or None for an envelope."""
    y: np.ndarray | None = None
    """The points' y."""
    envelope: Envelope | None = None
    """The whole run's envelope, or None for points."""
    windows: tuple = field(default=())
    """`Window`s at full rate, shown when the view lies inside one."""
    points: bool = False
    """Markers only, no line (a scatter)."""
    exact: bool = True
    """False: the envelope is of a sampled trace, not of every step."""


def fold(t0: float, dt: float, lo: ArrayLike, hi: ArrayLike, columns: int = COLUMNS) -> Envelope:
    r"""Bucket envelopes merged into at most ``columns`` columns of whole buckets: min of the lows,
    max of the highs (exact: a min of mins is the min over the union).

    Args:
        t0: The first bucket's start (s).
        dt: The buckets' width (s).
        lo: The minimum of bucket i, over $[t_0 + i\,dt, t_0 + (i + 1)\,dt)$.
        hi: The maximum of bucket i.
        columns: The most columns.

    Returns:
        The Envelope of the columns, each the same whole number of buckets wide (the last one's missing buckets empty).
    """
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    per = max(1, -(-lo.size // columns))           # buckets per column, rounded up
    n = -(-lo.size // per)
    pad = n * per - lo.size
    lo = np.concatenate([lo, np.full(pad, np.inf)]).reshape(n, per).min(axis=1)
    hi = np.concatenate([hi, np.full(pad, -np.inf)]).reshape(n, per).max(axis=1)
    return Envelope(float(t0), float(dt) * per, lo, hi)


def zigzag(envelope: Envelope) -> tuple[np.ndarray, np.ndarray]:
    """An Envelope as a line for a static plot, as the page draws it.

    Args:
        envelope: The Envelope.

    Returns:
        (t, x): per column, its min and its max at the column's centre, alternately min first and max first.
    """
    e = envelope
    t = np.repeat(e.t0 + (np.arange(len(e.lo)) + 0.5) * e.dt, 2)
    up = np.arange(len(e.lo)) % 2 == 0
    x = np.column_stack([np.where(up, e.lo, e.hi), np.where(up, e.hi, e.lo)]).ravel()
    return t, x


def envelope_of(t: ArrayLike, x: ArrayLike, columns: int = COLUMNS) -> Envelope:
    """The Envelope of samples (each sample its own bucket, centred on its time).

    Args:
        t: Uniformly spaced times.
        x: The samples, one per time.
        columns: The most columns (`fold`).

    Returns:
        The Envelope.
    """
    t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
    dt = (t[-1] - t[0]) / (t.size - 1) if t.size > 1 else 1.0
    return fold(t[0] - dt / 2, dt, x, x, columns)


def _b64(a, dtype):
    return base64.b64encode(np.ascontiguousarray(a, dtype=dtype).tobytes()).decode("ascii")


def _series_data(s):
    d = {"label": s.label, "points": s.points, "exact": s.exact}
    if s.x is not None:
        d |= {"x": _b64(s.x, "<f8"), "y": _b64(s.y, "<f4")}
    if s.envelope is not None:
        e = s.envelope
        d["env"] = {"t0": e.t0, "dt": e.dt, "lo": _b64(e.lo, "<f4"), "hi": _b64(e.hi, "<f4")}
    d["windows"] = [{"t0": w.t0, "h": w.h, "v": _b64(w.values, "<f4"), "label": w.label} for w in s.windows]
    return d


def _extent(series):
    """(xmin, xmax) over every series."""
    lo, hi = [], []
    for s in series:
        if s.x is not None and len(s.x):
            lo.append(float(np.min(s.x)))
            hi.append(float(np.max(s.x)))
        if s.envelope is not None:
            lo.append(s.envelope.t0)
            hi.append(s.envelope.t0 + s.envelope.dt * len(s.envelope.lo))
        for w in s.windows:
            lo.append(w.t0)
            hi.append(w.t1)
    a, b = (min(lo), max(hi)) if lo else (0.0, 1.0)
    return (a, b) if b > a else (a - 0.5 * (abs(a) or 1.0), b + 0.5 * (abs(b) or 1.0))


def _marks(series):
    """The distinct windows of every series, (t0, t1, label), in time order: the zoom buttons."""
    seen = {}
    for s in series:
        for w in s.windows:
            seen.setdefault((round(w.t0, 12), round(w.t1, 12)), (w.t0, w.t1, w.label))
    return [{"t0": a, "t1": b, "label": label} for _, (a, b, label) in sorted(seen.items())]


def plot(series: Sequence[Series], title: str, ylabel: str, xlabel: str = "t [s]", svg: str = "", logy: bool = False,
         logx: bool = False, plot_id: str | None = None) -> markupsafe.Markup:
    """The HTML fragment of one interactive plot, with its static SVG for print and for no JavaScript.

    Args:
        series: The `Series` to plot.
        title: The plot's title.
        ylabel: The y axis's label.
        xlabel: The x axis's label.
        svg: The static figure: an inline ``<svg>``, or a `figures.draw` placeholder.
        logy: A logarithmic y axis (positive values).
        logx: A logarithmic x axis (positive values).
        plot_id: The element's id (None: a fresh one).

    Returns:
        markupsafe.Markup: the fragment; the page carries `assets()` once.
    """
    plot_id = plot_id or f"psmc-plot-{next(_IDS)}"
    xmin, xmax = _extent(series)
    data = {"title": title, "xlabel": xlabel, "ylabel": ylabel, "logy": bool(logy), "logx": bool(logx), "xmin": xmin, "xmax": xmax,
            "series": [_series_data(s) for s in series], "marks": _marks(series)}
    text = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    return markupsafe.Markup(
        f'<figure class="psmc-figure"><div class="psmc-interactive"><div class="psmc-plot" id="{plot_id}"></div>'
        f'<script type="application/json" class="psmc-plot-data" data-for="{plot_id}">{text}</script></div>'
        f'<div class="psmc-static">{svg}</div></figure>')


@cache
def _vendor(name):
    return resources.files("psmc_cosim").joinpath("vendor", "uplot", name).read_text(encoding="utf-8")


@cache
def _own(name):
    return resources.files("psmc_cosim").joinpath("templates", name).read_text(encoding="utf-8")


def assets() -> markupsafe.Markup:
    """What every page with plots carries once (uPlot inlined: no request).

    Returns:
        The ``<style>`` and ``<script>`` elements, uPlot's and the plots' own.
    """
    return markupsafe.Markup(
        f"<style>{_vendor('uPlot.min.css')}\n{_own('interactive.css')}</style>\n"
        f"<script>{_vendor('uPlot.iife.min.js')}</script>\n<script>{_own('interactive.js')}</script>")
