"""The tune's HTML page: the optimization history (each trial's objective, feasible or not, and
the best feasible value so far), the Pareto front where there are several objectives, the
parameter importances (optuna.importance, PED-ANOVA: no scikit-learn needed) and the best
trial's traces (every scenario re-run in this process with sweep.runner.trace)."""
from __future__ import annotations

import html as _html
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import interactive
from ..figures import pyplot, svg_of, time_series
from ..sweep import runner
from . import execute, report

if TYPE_CHECKING:
    import optuna
    import pandas as pd

    from .spec import Goal, Tune

TRACE_POINTS = 4000   # samples per trace at most


def _figure():
    return pyplot().subplots(figsize=(6.4, 3.4), dpi=100)


def history(tune: Tune, df: pd.DataFrame, goal: Goal) -> str:
    """Each trial's value of ``goal`` (feasible: filled, infeasible: grey) and the best feasible so far.

    Args:
        tune: The loaded spec (`spec.Tune`).
        df: The trials' rows.
        goal: The objective plotted.

    Returns:
        The SVG text.
    """
    fig, ax = _figure()
    ok = df["feasible"] & (df["state"] == "COMPLETE")
    y = df[goal.column].to_numpy(dtype=float)
    ax.plot(df["run"][~ok], y[~ok], "x", color="0.6", label="infeasible or failed")
    ax.plot(df["run"][ok], y[ok], "o", markersize=4, label="feasible")
    signed = np.where(ok, y if goal.sense == "minimize" else -y, np.inf)
    running = np.minimum.accumulate(signed)
    running = running if goal.sense == "minimize" else -running
    ax.step(df["run"], np.where(np.isfinite(running), running, np.nan), where="post", label="best so far")
    if np.nanmin(np.abs(y[ok]), initial=np.inf) > 0 and np.all(y[ok] > 0):
        ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel(goal.column)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return svg_of(fig)


def front(tune: Tune, df: pd.DataFrame) -> str:
    """The feasible trials in the plane of the first two objectives, the Pareto set marked.

    Args:
        tune: The loaded spec (two objectives or more).
        df: The trials' rows.

    Returns:
        The SVG text.
    """
    fig, ax = _figure()
    a, b = tune.objectives[:2]
    ok = report.feasible_rows(df)
    ax.plot(ok[a.column], ok[b.column], "o", markersize=4, alpha=0.5, label="feasible")
    p = report.pareto(tune, df).sort_values(a.column)
    ax.plot(p[a.column], p[b.column], "o-", color="C3", label="Pareto set")
    ax.set_xlabel(f"{a.column} ({a.sense})")
    ax.set_ylabel(f"{b.column} ({b.sense})")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return svg_of(fig)


def importances(study, tune):
    """{objective column: {param: importance}} by PED-ANOVA; {} where too few trials ran."""
    import warnings

    import optuna

    out = {}
    for i, goal in enumerate(tune.objectives):
        sign = 1.0 if goal.sense == "minimize" else -1.0   # PED-ANOVA ranks what makes the target low
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                out[goal.column] = optuna.importance.get_param_importances(
                    study, evaluator=optuna.importance.PedAnovaImportanceEvaluator(),
                    target=(lambda t, i=i, sign=sign: sign * t.values[i]))
        except (RuntimeError, ValueError, ZeroDivisionError):
            out[goal.column] = {}
    return out


def importance_figure(values) -> str:
    """A bar chart of one objective's parameter importances ({param: importance}), as an SVG."""
    fig, ax = pyplot().subplots(figsize=(6.4, 0.5 + 0.45 * max(1, len(values))), dpi=100)
    names = list(values)[::-1]
    ax.barh(names, [values[n] for n in names])
    ax.set_xlabel("importance (PED-ANOVA)")
    return svg_of(fig)


def traces(tune, params, fmu_dir=None):
    """[(run name, plot of q and q_d, plot of u)] of the best trial, re-run in this process: each
    an interactive plot (every ``every``-th step) over its static SVG."""
    loops = execute.build_loops(tune, fmu_dir)
    out = []
    for run in tune.runs:
        loop = loops[run.name]
        every = max(1, loop.n_steps // TRACE_POINTS)
        frame, _, reason, _ = runner.trace(loop, params, ["plant.q", "reference.q_d", "controller.u"], every)
        t = frame.index.to_numpy()
        title = f"{run.name}: q and q_d{' (' + reason + ')' if reason else ''}"
        q = [("q", t, frame["plant.q"]), ("q_d", t, frame["reference.q_d"])]
        u = [("u", t, frame["controller.u"])]
        out.append((run.name, _plot(q, "position", title), _plot(u, "u", f"{run.name}: control input u")))
    return out


def _plot(series, ylabel, title):
    """An interactive plot of [(label, t, x)] sampled series with their static SVG."""
    lines = [interactive.Series(label, x=np.asarray(t), y=np.asarray(x, dtype=float)) for label, t, x in series]
    return interactive.plot(lines, title, ylabel, svg=time_series(series, ylabel, title))


def write(path: str | os.PathLike, tune: Tune, df: pd.DataFrame, study: optuna.Study, command: str, lines: list[str],
          fmu_dir: str | os.PathLike | None = None) -> Path:
    """Write the page (``lines``: report.summary_lines); returns its path.

    Args:
        path: The HTML file to write.
        tune: The loaded spec (`spec.Tune`).
        df: The trials' rows.
        study: The optuna.Study (for the importances).
        command: The command line that ran the tune, shown on the page.
        lines: The summary (`report.summary_lines`).
        fmu_dir: The FMUs' folder for the best trial's re-run (None: the default build folder).

    Returns:
        The page's path.
    """
    parts = [f"<h1>psmc tune: {_html.escape(tune.path.name)}</h1>", f"<p><code>{_html.escape(command)}</code></p>"]
    parts += [f"<pre>{_html.escape(lines[0])}</pre>"]
    parts.append("<h2>Optimization history</h2>")
    parts += [history(tune, df, g) for g in tune.objectives]
    if len(tune.objectives) > 1:
        parts += ["<h2>Pareto front</h2>", front(tune, df)]
    parts.append("<h2>Parameter importances</h2>")
    for column, values in importances(study, tune).items():
        parts.append(f"<h3>{_html.escape(column)}</h3>")
        parts.append(importance_figure(values) if values else "<p>not enough finished trials to rank them</p>")
    top = report.best(tune, df)
    parts.append("<h2>Best trial</h2>")
    if top is None:
        parts.append("<p>no feasible trial</p>")
    else:
        params = report.params_of(tune, top)
        parts.append(f"<pre>{_html.escape(chr(10).join(lines[1:]))}</pre>")
        for name, q, u in traces(tune, params, fmu_dir):
            parts += [f"<h3>{_html.escape(name)}</h3>", q, u]
    failed = df[~df["feasible"]]
    if len(failed):
        rows = "".join(f"<tr><td>{int(r['run'])}</td><td>{r['state']}</td><td>{_html.escape(str(r['reason']))}</td></tr>"
                       for _, r in failed.iterrows())
        parts.append(f"<h2>Infeasible trials</h2><table><tr><th>trial</th><th>state</th><th>reason</th></tr>{rows}</table>")
    page = ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>psmc tune</title>"
            "<style>body{font-family:sans-serif;max-width:1000px;margin:auto}td,th{padding:2px 8px}"
            "pre,code{white-space:pre-wrap;word-break:break-all}</style>"
            f"{interactive.assets()}</head><body>{''.join(parts)}</body></html>")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(page, encoding="utf-8")
    return path
