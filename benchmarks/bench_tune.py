"""psmc tune's targets on examples/tune.toml (prints figures; not a timed test):

* ``overshoot``: a tune of --trials trials (default 100) on a local cluster of 2 workers: the best
  feasible overshoot after the jumps of eq. (18)'s gap, and the first trial at which a feasible
  trial (every constraint held) has an overshoot <= 0.5 % (target: within 100 trials); the best
  trial's `psmc simulate` commands re-run through the CLI and measured by metrics.py against its
  metrics (the largest relative difference).
* ``sample efficiency``: the same (c1, c2) ranges as a 10 x 10 log grid (100 runs of each
  scenario, by psmc sweep): its best feasible overshoot, and the trials each of --seeds tunes
  (sampler seeds 1, 2, 3) takes to match it (<= the grid's best); the median (target: <= 30).
* ``sample efficiency (settling)``: the same with the gap's settling time as the objective and
  the overshoot <= 0.5 % as one more constraint (the overshoot is exactly 0 on a large part of
  the ranges, where q never crosses q_d: a plateau any sampler finds at once), by TPE and by CMA-ES.
* ``overhead``: the tune's wall time against psmc sweep's for exactly the same runs (the trials'
  parameters as the runs of a sweep of each scenario) on the same 2 workers: 1 - sweep/tune is
  what Optuna, its journal storage and the one-trial-at-a-time scheduling cost (target <= 10 %);
  also the workers' busy fraction (sum of the trials' run seconds / (2 x wall)).
* ``scaling``: trials per second of a tune of --scaling-trials trials on 1 worker and on 2
  (target: 2 workers >= 1.7x).

Each cluster is started before its clock starts (LocalCluster, one thread per worker); every
tune and sweep connects to it by address. The machine may be shared: say so with the figures.

    python benchmarks/bench_tune.py [--trials 100] [--seeds 3] [--efficiency-trials 30] [--scaling-trials 20]
                                    [--parts overshoot,efficiency,scaling]
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import statistics
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd

from psmc_cosim.analysis import metrics
from psmc_cosim.sweep import execute as sweep_execute, spec as sweep_spec
from psmc_cosim.tune import execute, report, spec
from psmc_cosim.tune.spec import Goal

from _markdown import Snippet, add_option

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "tune.toml"
TARGET = 0.5   # % overshoot


def cluster(n):
    from distributed import LocalCluster

    return LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                        silence_logs=logging.ERROR)


def tune_once(tune, folder, trials, address, seed=None):
    """(rows, wall seconds) of one tune on the cluster at ``address``."""
    tune = tune if seed is None else dataclasses.replace(tune, seed=seed)
    out = Path(tempfile.mkdtemp(dir=folder)) / "trials.parquet"
    t0 = time.perf_counter()
    rows, _ = execute.run(tune, out, trials=trials, scheduler=address)
    return rows, time.perf_counter() - t0


def objective_column(tune):
    return tune.objectives[0].column


def reached(tune, rows, level):
    """The first trial number (1-based count) at which a feasible trial has the objective <= level."""
    ok = report.feasible_rows(rows).sort_values("run")
    hit = ok[ok[objective_column(tune)] <= level]
    return int(hit["run"].iloc[0]) + 1 if len(hit) else math.inf


def _toml_value(v):
    return json.dumps(v) if isinstance(v, str) else repr(float(v)) if isinstance(v, float) else repr(v)


def sweep_of(tune, run, raw, folder):
    """A psmc sweep (a sweep.spec.Sweep) of one of the tune's scenarios, with its parameters,
    Monitor parameters and metrics, over the 10 x 10 log grid of the searched ranges."""
    table = raw["scenarios"][run.name]
    lines = [f'scenario = "{run.scenario}"', f'controller = "{tune.controller}"', f"stop = {run.stop!r}",
             f"step = {tune.step!r}", f"metrics = {json.dumps(list(run.metrics))}"]
    if tune.plant is not None:
        lines.append(f'plant = "{tune.plant}"')
    lines.append("[parameters]")
    lines += [f'"{k}" = {_toml_value(v)}' for k, v in run.parameters.items()]
    lines.append("[monitor]")
    lines += [f'"{k}" = {_toml_value(v)}' for k, v in table.get("monitor", {}).items()]
    lines.append("[grid]")
    for p in tune.search:
        values = np.geomspace(p.low, p.high, 10) if p.log else np.linspace(p.low, p.high, 10)
        lines.append(f'"{p.key}" = {json.dumps([float(v) for v in values])}')
    path = Path(folder) / f"grid_{run.name}.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return sweep_spec.load(path)


def run_sweeps(sweeps, address):
    """{scenario: rows} and the wall seconds of the sweeps, one after the other on the cluster."""
    t0 = time.perf_counter()
    rows = {name: sweep_execute.run(s, scheduler=address) for name, s in sweeps.items()}
    return rows, time.perf_counter() - t0


def grid_best(tune, grid):
    """The best feasible objective of the grid (the constraints as the tune's), and its point."""
    keys = list(tune.keys)
    merged = None
    for name, rows in grid.items():
        part = rows[keys + [m for m in rows.columns if m in sweep_spec.METRICS] + ["diverged"]]
        part = part.rename(columns={m: f"{name}.{m}" for m in part.columns if m in sweep_spec.METRICS}
                           | {"diverged": f"{name}.diverged"})
        merged = part if merged is None else merged.merge(part, on=keys)
    ok = ~merged[[c for c in merged.columns if c.endswith(".diverged")]].any(axis=1)
    for g in tune.constraints:
        ok &= merged[g.column].apply(lambda v, g=g: g.violation(v) <= 0)
    feasible = merged[ok]
    col = objective_column(tune)
    best = feasible.loc[feasible[col].idxmin()] if tune.objectives[0].sense == "minimize" else \
        feasible.loc[feasible[col].idxmax()]
    return float(best[col]), {k: float(best[k]) for k in keys}, int(ok.sum())


def settling(tune):
    """A variant whose objective is not flat: the gap's settling time, with the overshoot <= 0.5 %
    as one more constraint (the overshoot itself is 0 wherever q never crosses q_d: a plateau)."""
    return dataclasses.replace(tune, objectives=(Goal("gap", "settling_time", "minimize"),),
                               constraints=(*tune.constraints, Goal("gap", "overshoot", "at_most", TARGET)))


def measured(df, monitor):
    """metrics.py on a `psmc simulate` trajectory with a run's Monitor parameters (t0, window)."""
    t, q, q_d = df["time"].to_numpy(), df["plant.q"].to_numpy(), df["reference.q_d"].to_numpy()
    i = np.nonzero(np.abs(np.diff(q_d)) > monitor.get("jump_threshold", 1e-3))[0]
    jumps = [(t[k + 1], q_d[k + 1] - q_d[k]) for k in i]
    window = monitor.get("window", 2.0)
    return {"max_e1": metrics.max_tracking_error(t, df["controller.e1"], 0 * t, monitor.get("t0", 0.0)),
            "peak_u": float(np.max(np.abs(df["controller.u"]))),
            "overshoot": max([metrics.overshoot(t, q, q_d, tj, dj, window) for tj, dj in jumps], default=0.0)}


def reproduce(tune, raw, best, folder):
    """The largest relative difference between the best trial's metrics and metrics.py on the
    trajectories of its `psmc simulate` commands (run through the CLI, Parquet out)."""
    from psmc_cosim.cli import main as psmc

    params, worst = report.params_of(tune, best), 0.0
    for run in tune.runs:
        words = report.command(tune, run, params).split()
        out = Path(folder) / f"reproduce_{run.name}.parquet"
        assert psmc(words[1:-1] + [str(out)]) == 0
        for name, value in measured(pd.read_parquet(out), raw["scenarios"][run.name].get("monitor", {})).items():
            trial = float(best[f"{run.name}.{name}"])
            worst = max(worst, abs(trial - value) / max(abs(value), 1e-300) if value or trial else 0.0)
    return worst


def same_runs(tune, rows, sweeps):
    """The sweeps with exactly the runs of the tune's trials (their parameters)."""
    params = [report.params_of(tune, r) for _, r in rows.sort_values("run").iterrows()]
    return {name: dataclasses.replace(s, runs=[dict(p) for p in params]) for name, s in sweeps.items()}


def part_overshoot(tune, raw, folder, address, args, figures):
    """The 100-trial tune, its best trial reproduced, and the overhead against the sweep of its runs."""
    tune_once(tune, folder, 2, address)                         # warm: containers built, workers loaded
    rows, wall = tune_once(tune, folder, args.trials, address)
    best = report.best(tune, rows)
    figures["overshoot"] = {
        "trials": len(rows), "feasible": int(rows["feasible"].sum()),
        "best_overshoot_percent": None if best is None else float(best[objective_column(tune)]),
        "best_params": None if best is None else report.params_of(tune, best),
        "first_trial_at_or_below_0.5_percent": reached(tune, rows, TARGET), "wall_s": wall}
    if best is not None:
        figures["overshoot"]["reproduced_max_rel_diff"] = reproduce(tune, raw, best, folder)
    print(f"overshoot: best feasible {figures['overshoot']['best_overshoot_percent']:.4g} % after "
          f"{len(rows)} trials ({figures['overshoot']['feasible']} feasible); <= {TARGET} % with every "
          f"constraint held first at trial {figures['overshoot']['first_trial_at_or_below_0.5_percent']}; "
          f"its psmc simulate commands, measured by metrics.py, differ from its metrics by at most "
          f"{figures['overshoot'].get('reproduced_max_rel_diff', math.nan):.2g} (relative)")
    sweeps = {r.name: sweep_of(tune, r, raw, folder) for r in tune.runs}
    same, sweep_wall = run_sweeps(same_runs(tune, rows, sweeps), address)
    busy = float(rows["seconds"].sum()) / (2 * wall)
    figures["overhead"] = {"tune_trials_per_s": len(rows) / wall, "sweep_trials_per_s": len(rows) / sweep_wall,
                           "overhead": 1 - sweep_wall / wall, "workers_busy": busy}
    print(f"overhead: tune {len(rows) / wall:.3f} trials/s, sweep of the same runs {len(rows) / sweep_wall:.3f} "
          f"trials/s ({sum(len(s) for s in same.values())} runs): overhead {100 * (1 - sweep_wall / wall):.1f} %; "
          f"workers busy {100 * busy:.1f} % of the tune's wall time")


def part_efficiency(tune, raw, folder, address, args, figures):
    """The 10 x 10 grid by psmc sweep, and the trials each seeded tune takes to match its best."""
    sweeps = {r.name: sweep_of(tune, r, raw, folder) for r in tune.runs}
    grid, grid_wall = run_sweeps(sweeps, address)
    figures["grid"] = {"runs": sum(len(g) for g in grid.values()), "wall_s": grid_wall}
    variants = (("sample_efficiency", tune), ("sample_efficiency_settling", settling(tune)),
                ("sample_efficiency_settling_cmaes", dataclasses.replace(settling(tune), sampler="cmaes")))
    for name, variant in variants:
        level, point, n_ok = grid_best(variant, grid)
        needed, found = [], []
        for seed in range(1, args.seeds + 1):
            seeded, _ = tune_once(variant, folder, args.efficiency_trials, address, seed=seed)
            needed.append(reached(variant, seeded, level))
            top = report.best(variant, seeded)
            found.append(None if top is None else float(top[objective_column(variant)]))
        median = statistics.median(needed)
        figures[name] = {"objective": str(variant.objectives[0]), "grid_best": level, "grid_point": point,
                         "grid_feasible": n_ok, "trials_to_match": needed, "median": median, "tuner_best": found}
        print(f"{name} ({variant.sampler}): {variant.objectives[0]} subject to {', '.join(map(str, variant.constraints))}: the "
              f"10 x 10 log grid ({n_ok} of 100 points feasible) best {level:.4g} at {point}; trials to match "
              f"it (seeds 1..{args.seeds}, {args.efficiency_trials} trials each): {needed}, median {median}; "
              f"best found {found}")


def part_scaling(tune, folder, args, figures):
    """Trials per second on a local cluster of 1 and of 2 workers, with what the workers did: the
    trial seconds they spent per second of the tune (busy: 1 and 2 when no worker ever waits) and
    the mean seconds of a trial that ran."""
    out = {}
    for n in (1, 2):
        with cluster(n) as c:
            tune_once(tune, folder, n, c.scheduler_address)
            got, wall = tune_once(tune, folder, args.scaling_trials, c.scheduler_address)
            ran = got[got["seconds"] > 0]
            out[n] = {"trials_per_s": len(got) / wall, "busy": float(ran["seconds"].sum()) / wall,
                      "mean_trial_s": float(ran["seconds"].mean())}
    figures["scaling"] = {"trials_per_s_1": out[1]["trials_per_s"], "trials_per_s_2": out[2]["trials_per_s"],
                          "speedup": out[2]["trials_per_s"] / out[1]["trials_per_s"], "workers": out}
    for n, f in out.items():
        print(f"scaling: {n} worker(s): {f['trials_per_s']:.3f} trials/s, workers busy {f['busy']:.3f} "
              f"(of {n}), mean trial {f['mean_trial_s']:.3f} s")
    print(f"scaling: {figures['scaling']['speedup']:.2f}x")


PARTS = ("overshoot", "efficiency", "scaling")
VARIANTS = {"sample_efficiency": "overshoot, TPE", "sample_efficiency_settling": "settling time of the gap, TPE",
            "sample_efficiency_settling_cmaes": "settling time of the gap, CMA-ES"}


def _met(ok):
    return "met" if ok else "**not met**"


def markdown_rows(figures, args):
    """[target, measured, verdict] of each part that ran, from the figures printed."""
    rows = []
    if "overshoot" in figures:
        f = figures["overshoot"]
        first = f["first_trial_at_or_below_0.5_percent"]
        rows.append([f"overshoot ≤ {TARGET} % with every constraint held within {args.trials} trials",
                     f"first at trial {first}; best {f['best_overshoot_percent']:.4g} % at {f['best_params']}; "
                     f"{f['feasible']} of {f['trials']} trials feasible", _met(first <= args.trials)])
        if "reproduced_max_rel_diff" in f:
            rows.append(["the best trial re-run by its `psmc simulate` commands, measured by metrics.py",
                         f"largest relative difference {f['reproduced_max_rel_diff']:.2g}",
                         _met(f["reproduced_max_rel_diff"] <= 1e-9)])
        o = figures["overhead"]
        rows.append(["overhead of optimizer, storage and scheduling ≤ 10 % (2 workers)",
                     f"{100 * o['overhead']:.1f} % against `psmc sweep` of the same runs ({o['tune_trials_per_s']:.3f} "
                     f"against {o['sweep_trials_per_s']:.3f} trials/s); workers busy {100 * o['workers_busy']:.1f} % "
                     f"of the tune's wall time", _met(o["overhead"] <= 0.10)])
    count = lambda n: str(n) if n != math.inf else f"> {args.efficiency_trials}"  # noqa: E731
    for name, label in VARIANTS.items():
        if name in figures:
            f = figures[name]
            rows.append([f"sample efficiency ({label}): match the best of the 10 × 10 log grid in ≤ "
                         f"{args.efficiency_trials} trials, median over {args.seeds} seeds",
                         f"grid best {f['grid_best']:.4g} ({f['grid_feasible']} of 100 points feasible); trials to "
                         f"match it {', '.join(map(count, f['trials_to_match']))}: median {count(f['median'])}",
                         _met(f["median"] <= args.efficiency_trials)])
    if "scaling" in figures:
        f = figures["scaling"]
        rows.append(["2 workers ≥ 1.7× the trials/s of 1", f"{f['speedup']:.2f}× ({f['trials_per_s_1']:.3f} and "
                     f"{f['trials_per_s_2']:.3f} trials/s, {args.scaling_trials} trials)", _met(f["speedup"] >= 1.7)])
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--efficiency-trials", type=int, default=30)
    parser.add_argument("--scaling-trials", type=int, default=20)
    parser.add_argument("--parts", default=",".join(PARTS), help=f"comma-separated: {', '.join(PARTS)}")
    add_option(parser)
    args = parser.parse_args()
    snippet = Snippet.start()
    parts = args.parts.split(",")
    tune = spec.load(EXAMPLE)
    raw = tomllib.loads(EXAMPLE.read_text(encoding="utf-8"))
    figures = {}
    with tempfile.TemporaryDirectory() as folder:
        if "overshoot" in parts or "efficiency" in parts:
            with cluster(2) as two:
                if "overshoot" in parts:
                    part_overshoot(tune, raw, folder, two.scheduler_address, args, figures)
                if "efficiency" in parts:
                    part_efficiency(tune, raw, folder, two.scheduler_address, args, figures)
        if "scaling" in parts:
            part_scaling(tune, folder, args, figures)
    print(json.dumps(figures, default=float))
    if args.markdown:
        snippet.write(args.markdown, ["target", "measured", ""], markdown_rows(figures, args),
                      note="examples/tune.toml, local clusters started before the clock")


if __name__ == "__main__":
    pd.set_option("display.width", 200)
    main()
