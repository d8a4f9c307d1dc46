"""The sweep's HTML page: per metric, a heatmap over the first two grid parameters (the
median over the other parameters and the draws) or a curve over a single one, and the
distribution over every run that finished; diverged and failed runs are listed with reasons.
Each metric also has an interactive plot (psmc_cosim/interactive.py): its median against the first
grid parameter, one series per value of the second (or the median and range over a single one, or
every run's value against its number without a grid)."""
from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import jinja2
import numpy as np

from .. import interactive
from ..figures import pyplot, svg_of

if TYPE_CHECKING:
    import pandas as pd


def _figure():
    return pyplot().subplots(figsize=(4.6, 3.4), dpi=100)


def luminance(rgb):
    """WCAG 2 relative luminance of an sRGB colour (components in [0, 1]):
    L = 0.2126 R + 0.7152 G + 0.0722 B of the linearised components c / 12.92 (c <= 0.04045)
    or ((c + 0.055) / 1.055)^2.4."""
    c = np.asarray(rgb[:3], dtype=float)
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return float(lin @ np.array([0.2126, 0.7152, 0.0722]))


def contrast(a, b):
    """WCAG 2 contrast ratio (L1 + 0.05) / (L2 + 0.05) of two colours, L1 the lighter."""
    la, lb = sorted((luminance(a), luminance(b)), reverse=True)
    return (la + 0.05) / (lb + 0.05)


def label_colour(cell):
    """Black or white, whichever contrasts more with ``cell`` (always >= 4.58:1, WCAG AA's 4.5:1)."""
    return "k" if contrast(cell, (0, 0, 0)) >= contrast(cell, (1, 1, 1)) else "w"


def heatmap(ok: pd.DataFrame, x: str, y: str, metric: str) -> str:
    """Median of ``metric`` over the runs at each (x, y) grid point, as an SVG (vector cells; each
    label black or white by contrast with its cell, an SVG group with id heatmap-label-I-J).

    Args:
        ok: The rows that did not diverge.
        x: The grid key on the x axis.
        y: The grid key on the y axis.
        metric: The metric column.

    Returns:
        The SVG text.
    """
    table = ok.pivot_table(index=y, columns=x, values=metric, aggfunc="median")
    fig, ax = _figure()
    values = table.to_numpy(dtype=float)
    image = ax.pcolormesh(np.ma.masked_invalid(values), cmap="viridis")
    ax.set_xticks(np.arange(table.shape[1]) + 0.5, [f"{v:.3g}" for v in table.columns])
    ax.set_yticks(np.arange(table.shape[0]) + 0.5, [f"{v:.3g}" for v in table.index])
    for (i, j), value in np.ndenumerate(values):
        cell = image.cmap(image.norm(value)) if np.isfinite(value) else ax.get_facecolor()
        ax.text(j + 0.5, i + 0.5, f"{value:.3g}", ha="center", va="center", color=label_colour(cell), fontsize=7,
                gid=f"heatmap-label-{i}-{j}")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    bar = fig.colorbar(image, ax=ax, label=metric)
    bar.solids.set_rasterized(False)  # vector, as the cells: no embedded image
    bar.solids.set_edgecolor("face")
    return svg_of(fig)


def curve(ok: pd.DataFrame, x: str, metric: str) -> str:
    """Median and range of ``metric`` over the runs at each value of ``x``.

    Args:
        ok: The rows that did not diverge.
        x: The grid key on the x axis.
        metric: The metric column.

    Returns:
        The SVG text.
    """
    g = ok.groupby(x)[metric]
    fig, ax = _figure()
    ax.plot(g.median().index, g.median().to_numpy(), "o-", label="median")
    ax.fill_between(g.min().index, g.min().to_numpy(), g.max().to_numpy(), alpha=0.25, label="range")
    ax.set_xlabel(x)
    ax.set_ylabel(metric)
    ax.legend(fontsize=8)
    return svg_of(fig)


def histogram(ok: pd.DataFrame, metric: str) -> str:
    """The histogram of ``metric`` over the runs ``ok`` (its finite values), as an SVG.

    Args:
        ok: The rows that did not diverge.
        metric: The metric column.

    Returns:
        The SVG text.
    """
    values = ok[metric].to_numpy(dtype=float)
    values = values[np.isfinite(values)]
    fig, ax = _figure()
    ax.hist(values, bins=min(30, max(5, values.size // 3)))
    ax.set_xlabel(metric)
    ax.set_ylabel("runs")
    ax.tick_params(axis="x", labelrotation=30)
    return svg_of(fig)


def _plots(ok, grid_keys, metric):
    plots = [histogram(ok, metric)]
    if len(grid_keys) >= 2:
        plots.insert(0, heatmap(ok, grid_keys[0], grid_keys[1], metric))
    elif len(grid_keys) == 1:
        plots.insert(0, curve(ok, grid_keys[0], metric))
    return plots


def _finite(v):
    v = np.asarray(v, dtype=float)
    return np.where(np.isfinite(v), v, np.nan)


def explorable(ok, grid_keys, metric):
    """The interactive plot of ``metric`` (module docstring); x on a log axis when the grid spans
    more than two decades of positive values."""
    if len(grid_keys) >= 2:
        x, y = grid_keys[0], grid_keys[1]
        table = ok.pivot_table(index=y, columns=x, values=metric, aggfunc="median")
        xs = table.columns.to_numpy(dtype=float)
        series = [interactive.Series(f"{y} = {v:.3g}", x=xs, y=_finite(row)) for v, row in zip(table.index, table.to_numpy())]
    elif len(grid_keys) == 1:
        x = grid_keys[0]
        g = ok.groupby(x)[metric]
        xs = g.median().index.to_numpy(dtype=float)
        series = [interactive.Series(f"{name} over the draws", x=xs, y=_finite(getattr(g, name)().to_numpy()))
                  for name in ("median", "min", "max")]
    else:
        x, xs = "run", ok["run"].to_numpy(dtype=float)
        series = [interactive.Series(metric, x=xs, y=_finite(ok[metric].to_numpy()), points=True)]
    logx = bool(xs.size and np.all(xs > 0) and xs.max() / xs.min() > 100)
    return interactive.plot(series, f"{metric} against {x}", metric, xlabel=x, logx=logx)


def write(path: str | os.PathLike, rows: pd.DataFrame, sweep: Any, command: str) -> Path:
    """Write the page for ``rows`` (execute.frame) to ``path``; returns the path.

    Args:
        path: The HTML file to write (its folder is made).
        rows: The sweep's rows (`execute.frame`), diverged runs included.
        sweep: The loaded spec (`spec.Sweep`).
        command: The command line that ran the sweep, shown on the page.

    Returns:
        ``path``.
    """
    ok = rows[~rows["diverged"]]
    sections = [(m, _plots(ok, sweep.grid, m) if len(ok) else [], explorable(ok, sweep.grid, m) if len(ok) else "")
                for m in sweep.metrics]
    env = jinja2.Environment(loader=jinja2.PackageLoader("psmc_cosim", "templates"), autoescape=True)
    html = env.get_template("sweep.html.j2").render(
        sweep=sweep, rows=rows, failed=rows[rows["diverged"]], sections=sections, command=command,
        plot_assets=interactive.assets())
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html, encoding="utf-8")
    return path
