"""A tune's answer: the best trial (or, for several objectives, the Pareto set of the feasible
trials), the `psmc simulate` commands that reproduce each of its scenarios, and its `psmc check`
verdicts: the analytic ones (verdicts.surface.analyze) and, for a plant spec, the premise run
(verdicts.premises.verify).

Best: among the feasible trials, the least (minimize) or largest (maximize) objective. Pareto:
the feasible trials no other feasible trial dominates (no worse in every objective, better in one).
"""
from __future__ import annotations

import math
import os
import shlex
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from ..analysis import conditions
from ..errors import PsmcError
from ..verdicts import surface
from . import objective

if TYPE_CHECKING:
    import pandas as pd

    from .spec import Run, Tune


def _signed(tune, df):
    """The objective columns of ``df`` as an array to minimise (maximised ones negated)."""
    cols = [df[g.column].to_numpy(dtype=float) * (1.0 if g.sense == "minimize" else -1.0) for g in tune.objectives]
    return np.column_stack(cols) if cols else np.empty((len(df), 0))


def feasible_rows(df):
    """The rows of the trials that completed and held every constraint."""
    return df[df["feasible"] & (df["state"] == "COMPLETE")]


def pareto(tune: Tune, df: pd.DataFrame) -> pd.DataFrame:
    """The rows of the Pareto set of the feasible trials (one row for one objective: the best).

    Args:
        tune: The loaded spec (`spec.Tune`).
        df: The trials' rows (`execute.frame` of the trials' Parquet file).

    Returns:
        pandas.DataFrame: the rows of the Pareto set (empty when no trial is feasible).
    """
    rows = feasible_rows(df)
    if rows.empty:
        return rows
    y = _signed(tune, rows)
    if y.shape[1] == 1:
        return rows.iloc[[int(np.argmin(y[:, 0]))]]
    keep = [i for i in range(len(y)) if not any(np.all(y[j] <= y[i]) and np.any(y[j] < y[i]) for j in range(len(y)))]
    return rows.iloc[keep]


def best(tune: Tune, df: pd.DataFrame) -> pd.Series | None:
    """The best feasible row (the first objective decides within a Pareto set), or None.

    Args:
        tune: The loaded spec (`spec.Tune`).
        df: The trials' rows (`execute.frame` of the trials' Parquet file).

    Returns:
        pandas.Series | None: the best row.
    """
    front = pareto(tune, df)
    if front.empty:
        return None
    return front.iloc[int(np.argmin(_signed(tune, front)[:, 0]))]


def params_of(tune: Tune, row: Mapping) -> dict[str, float]:
    """{key: value} of a row's searched parameters (whole numbers for integer parameters).

    Args:
        tune: The loaded spec (`spec.Tune`).
        row: A trial's row.

    Returns:
        {parameter key: value}.
    """
    return {p.key: (int(row[p.key]) if p.integer else float(row[p.key])) for p in tune.search}


def _text(value):
    return repr(float(value)) if isinstance(value, float) else str(value)


def command(tune: Tune, run: Run, params: Mapping[str, float]) -> str:
    """The `psmc simulate` command of one scenario of a trial: its fixed parameters and the
    trial's, every value in full (repr: the float itself).

    Args:
        tune: The loaded spec (`spec.Tune`).
        run: One of its scenarios (``tune.runs``).
        params: The trial's parameters (`params_of`).

    Returns:
        The command line, shell-quoted.
    """
    words = ["psmc", "simulate", run.scenario, "--step", repr(tune.step), "--stop", repr(run.stop),
             "--controller", tune.controller]
    if tune.plant is not None:
        words += ["--plant", str(tune.plant)]
    for key, value in (dict(run.parameters) | params).items():
        words += ["--set", f"{key}={_text(value)}"]
    words += ["--out", f"{run.name}.parquet"]
    return " ".join(shlex.quote(w) for w in words)


def metrics_of(tune: Tune, row: Mapping) -> dict[str, dict[str, float | None]]:
    """{scenario: {metric: value}} of a row (Monitor metric names).

    Args:
        tune: The loaded spec (`spec.Tune`).
        row: A trial's row.

    Returns:
        The metrics per scenario; None for a non-finite value.
    """
    return {r.name: {m: _plain(row[f"{r.name}.{m}"]) for m in r.metrics} for r in tune.runs}


def _plain(x):
    x = float(x)
    return x if math.isfinite(x) else None


def analytic(tune, params):
    """surface.analyze of the trial's gains (with the sampling and, given dmax, the reaching
    condition), or None for a controller without a surface (PID)."""
    g = objective.gains(tune, params)
    if not {"c1", "c2"} <= set(g) or _vector(g):
        return None
    try:
        return surface.analyze(g["c1"], g["c2"], k=g.get("k"), lam=g.get("lambda"), P=g.get("P"), D=g.get("D"),
                               step=tune.step, dmax=tune.dmax, m_hat=g.get("m_hat", conditions.DEFAULT_M_HAT))
    except PsmcError:
        return None


def plant_conditions(tune, params):
    """verdicts.plant_conditions.evaluate_all of a plant spec for the trial's gains ([] without a plant spec)."""
    g = objective.gains(tune, params)
    if tune.plant is None or _vector(g):
        return []
    from ..verdicts.plant_conditions import evaluate_all

    spec, _ = objective.plant_spec(tune.plant)
    return evaluate_all(spec, c2=g["c2"], k=g["k"], D=g["D"], P=g["P"], step=tune.step)


def _vector(gains):
    """The gains of an n-DOF controller (lists): the scalar verdicts below do not apply."""
    return any(isinstance(v, list) for v in gains.values())


def premises(tune, params, fmu_dir=None):
    """The premise run of a plant spec (verdicts.premises.verify): a list of PlantCheck, or a line
    saying why the premises were not verified."""
    if tune.plant is None:
        return "premises: the built-in plant has no premise run"
    if _vector(objective.gains(tune, params)):
        return (f"premises: not run for a loop of several coordinates here; run psmc check --plant {tune.plant} "
                "with the gains above")
    from ..verdicts.premises import verify

    spec, names = objective.plant_spec(tune.plant)
    horizon = max(r.stop for r in tune.runs)
    return verify(spec, names, objective.gains(tune, params), tune.step, horizon, fmu_dir=fmu_dir)


def verdict_lines(tune, params, fmu_dir=None):
    """The `psmc check` verdicts of a trial as lines."""
    lines = []
    result = analytic(tune, params)
    if result is not None:
        lines.append(f"check: {result.verdict}")
        lines += [f"check: note: {n}" for n in result.notes
                  if tune.plant is None or not n.startswith("reaching condition not checked")]  # the spec's own below
    checks = plant_conditions(tune, params)
    found = premises(tune, params, fmu_dir) if tune.plant is not None else None
    if checks or found is not None:
        from ..verdicts.plant_conditions import format_lines

        lines += [f"check: plant {tune.plant.name}:", *format_lines(checks)]
        lines += [found] if isinstance(found, str) else ["check: premises (a run):", *format_lines(found)]
    return lines


def _goal_lines(tune, row):
    lines = [f"  {g.column} = {row[g.column]:.6g} ({g.sense})" for g in tune.objectives]
    for g in tune.constraints:
        v = row[g.column]
        lines.append(f"  {g}: {v:.6g} {'holds' if objective.feasible([g.violation(v)]) else 'FAILS'}")
    return lines


def counts(df) -> dict:
    """{"trials", "feasible", "rejected" (by the analytic conditions), "failed"}: the numbers of trials."""
    reasons = df["reason"].fillna("")
    return {"trials": int(len(df)), "feasible": int(len(feasible_rows(df))),
            "rejected": int(reasons.str.startswith("rejected").sum()),
            "failed": int(((df["state"] == "FAIL") & ~reasons.str.startswith("rejected")).sum())}


def summary_lines(tune: Tune, df: pd.DataFrame, out: str | os.PathLike, study_file: str | os.PathLike,
                  fmu_dir: str | os.PathLike | None = None) -> list[str]:
    """The human report: counts, the best trial (or the Pareto set), its commands and verdicts.

    Args:
        tune: The loaded spec (`spec.Tune`).
        df: The trials' rows (`execute.frame` of the trials' Parquet file).
        out: The trials' Parquet file.
        study_file: The study's journal file.
        fmu_dir: The FMUs' folder for the premise run (None: the default build folder).

    Returns:
        list[str]: the lines ``psmc tune`` prints.
    """
    c = counts(df)
    lines = [f"tune: {c['trials']} trials ({c['feasible']} feasible, {c['rejected']} rejected by the analytic "
             f"conditions, {c['failed']} failed) in {out} (study {study_file})"]
    top = best(tune, df)
    if top is None:
        return lines + ["tune: no feasible trial: no trial held every constraint (see the reason and constraint "
                        "columns); widen the search or loosen the constraints"]
    front = pareto(tune, df)
    if len(tune.objectives) > 1:
        lines.append(f"pareto: {len(front)} feasible trials no other dominates: "
                     + ", ".join(str(int(n)) for n in front["run"]))
    params = params_of(tune, top)
    lines.append(f"best: trial {int(top['run'])}: " + ", ".join(f"{k} = {_text(v)}" for k, v in params.items()))
    lines += _goal_lines(tune, top)
    lines.append("reproduce (metrics.py on each run's trace gives the metrics above):")
    lines += [f"  {command(tune, r, params)}" for r in tune.runs]
    return lines + verdict_lines(tune, params, fmu_dir)


def summary(tune: Tune, df: pd.DataFrame, out: str | os.PathLike, study_file: str | os.PathLike) -> dict:
    """The --json object: best (params as --set keys, metrics per scenario), the Pareto set, counts.

    Args:
        tune: The loaded spec (`spec.Tune`).
        df: The trials' rows (`execute.frame` of the trials' Parquet file).
        out: The trials' Parquet file.
        study_file: The study's journal file.

    Returns:
        dict: what ``psmc tune --json`` prints (JSON-ready).
    """
    top = best(tune, df)
    data = {"spec": str(tune.path), "out": str(out), "study": str(study_file), **counts(df), "best": None, "pareto": []}
    if top is None:
        return data
    params = params_of(tune, top)
    data["best"] = {"trial": int(top["run"]), "params": params, "metrics": metrics_of(tune, top),
                    "commands": {r.name: command(tune, r, params) for r in tune.runs}}
    if len(tune.objectives) > 1:
        data["pareto"] = [{"trial": int(r["run"]), "params": params_of(tune, r),
                           "objectives": {g.column: _plain(r[g.column]) for g in tune.objectives}}
                          for _, r in pareto(tune, df).iterrows()]
    return data
