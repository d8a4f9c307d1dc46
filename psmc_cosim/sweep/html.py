"""The sweep's HTML page: per metric, a heatmap over the first two grid parameters (the
median over the other parameters and the draws) or a curve over a single one, and the
distribution over every run that finished; diverged and failed runs are listed with reasons."""
from __future__ import annotations

from pathlib import Path

import jinja2
import numpy as np

from ..figures import pyplot, svg_of


def _figure():
    return pyplot().subplots(figsize=(4.6, 3.4), dpi=100)


def heatmap(ok, x, y, metric):
    """Median of ``metric`` over the runs at each (x, y) grid point, as an SVG."""
    table = ok.pivot_table(index=y, columns=x, values=metric, aggfunc="median")
    fig, ax = _figure()
    image = ax.imshow(table.to_numpy(), origin="lower", aspect="auto", cmap="viridis")
    ax.set_xticks(range(table.shape[1]), [f"{v:.3g}" for v in table.columns])
    ax.set_yticks(range(table.shape[0]), [f"{v:.3g}" for v in table.index])
    for (i, j), value in np.ndenumerate(table.to_numpy()):
        ax.text(j, i, f"{value:.3g}", ha="center", va="center", color="w", fontsize=7)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    fig.colorbar(image, ax=ax, label=metric)
    return svg_of(fig)


def curve(ok, x, metric):
    """Median and range of ``metric`` over the runs at each value of ``x``."""
    g = ok.groupby(x)[metric]
    fig, ax = _figure()
    ax.plot(g.median().index, g.median().to_numpy(), "o-", label="median")
    ax.fill_between(g.min().index, g.min().to_numpy(), g.max().to_numpy(), alpha=0.25, label="range")
    ax.set_xlabel(x)
    ax.set_ylabel(metric)
    ax.legend(fontsize=8)
    return svg_of(fig)


def histogram(ok, metric):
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


def write(path, rows, sweep, command):
    """Write the page for ``rows`` (execute.frame) to ``path``; returns the path."""
    ok = rows[~rows["diverged"]]
    sections = [(m, _plots(ok, sweep.grid, m) if len(ok) else []) for m in sweep.metrics]
    env = jinja2.Environment(loader=jinja2.PackageLoader("psmc_cosim", "templates"), autoescape=True)
    html = env.get_template("sweep.html.j2").render(
        sweep=sweep, rows=rows, failed=rows[rows["diverged"]], sections=sections, command=command)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html, encoding="utf-8")
    return path
