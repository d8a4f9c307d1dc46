"""Run a tune: Optuna's ask-and-tell in this process, the trials on Dask (the sweep's cluster
code, sweep.cluster.connect) or in this process (``inline``), asynchronously: as many trials in
flight as the cluster has worker threads, and a worker that finishes gets the next trial at once
(one trial more is asked ahead in this process, so that the worker does not wait for Optuna).

A trial runs every scenario of the spec as one sweep run each (sweep.runner.run: the container
FMU of the loop and its Monitor, no Python per step). A trial the analytic conditions reject
never runs. Every finished trial is told to the study (its journal file) and appended to the
trials' Parquet file by the sweep's row store (sweep.store.RowStore), one row per trial.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import pandas as pd
import pyarrow as pa

from ..building.paths import check_output_file
from ..errors import ParameterError, RunInterrupted
from ..sweep import runner, sizes, store
from ..sweep.cluster import check_workers, close, connect
from . import objective, spec, study as studies

if TYPE_CHECKING:
    import os
    from collections.abc import Callable

    import optuna

ATTR = studies.ATTR
EXTRA = (pa.field("feasible", pa.bool_()), pa.field("state", pa.string()))


@dataclass(frozen=True)
class Columns:
    """The trials' row layout for the row store: the parameters, every metric of every scenario
    (``scenario.metric``), the constraint values (<= 0 holds), then feasible and state."""
    varied: tuple
    metrics: tuple
    digest: str
    extra: tuple = EXTRA


def metric_columns(tune):
    return tuple(f"{r.name}.{m}" for r in tune.runs for m in r.metrics)


def constraint_column(goal):
    return str(goal)


def columns(tune):
    return Columns(tune.keys, (*metric_columns(tune), *(constraint_column(g) for g in tune.constraints)), tune.digest)


def build_loops(tune, fmu_dir=None):
    """{scenario name: sweep Loop} with the searched parameters exposed."""
    return {r.name: runner.make_loop(r.system, r.stop, tune.step, tune.keys, r.metrics, fmu_dir) for r in tune.runs}


def run_trial(names, number, params, *loops):
    """One trial on a worker: every scenario run; {"metrics": {scenario.metric: value}, "reason":
    why a scenario stopped early ("" when none did), "seconds", "step_us"}."""
    metrics, reasons, seconds, busy, total = {}, [], 0.0, 0.0, 0
    for name, loop in zip(names, loops):
        row = runner.run(loop, number, params)
        metrics |= {f"{name}.{m}": row[m] for m in loop.metrics}
        if row["reason"]:
            reasons.append(f"{name}: {row['reason']}")
        seconds += row["seconds"]
        if math.isfinite(row["step_us"]):
            busy, total = busy + row["step_us"] * loop.n_steps, total + loop.n_steps
    return {"metrics": metrics, "reason": "; ".join(reasons), "seconds": seconds,
            "step_us": busy / total if total else math.nan}


def suggest(tune, trial):
    """The trial's parameters {key: value} from Optuna's sampler."""
    return {p.key: (trial.suggest_int(p.key, int(p.low), int(p.high), log=p.log) if p.integer
                    else trial.suggest_float(p.key, p.low, p.high, log=p.log)) for p in tune.search}


def tell(study, tune, trial, result, rejected=False):
    """Tell Optuna the trial's outcome and keep its numbers in its user attrs; returns the
    FrozenTrial. A trial that ran with finite objective values is COMPLETE (an infeasible one too:
    TPE and NSGA-II learn from its constraint values); one the analytic conditions rejected is
    PRUNED with its analytic constraint violated (TPE counts it among the bad trials without a
    value); one whose objective is not finite (an FMU failed) is FAIL. CMA-ES is told penalised
    values instead (objective.penalised), a rejected trial included."""
    from optuna.trial import TrialState

    metrics, reason = result["metrics"], result["reason"]
    values = objective.objective_values(tune, metrics)
    true = objective.constraint_values(tune, metrics, bool(reason))
    told = objective.told_constraints(tune, true, rejected)
    ok = not rejected and objective.feasible(true)
    if not ok and not reason:
        reason = "; ".join(f"{g} fails: {objective.value(metrics, g):.6g}" for g, c in zip(tune.constraints, true)
                           if not objective.feasible([c]))
    attrs = {"metrics": metrics, "reason": reason, "seconds": result["seconds"], "step_us": result["step_us"],
             "feasible": ok, "diverged": bool(result["reason"]) and not rejected}
    trial.set_user_attr(ATTR, attrs | {"constraints": told})   # one journal line (each is written and synced)
    if tune.sampler == "cmaes":
        return study.tell(trial, objective.penalised(tune, values, told))
    trial.set_constraint(objective.TOTAL, sum(max(c, 0.0) for c in told.values()))  # TPE and NSGA-II sum them anyway
    if rejected:
        return study.tell(trial, state=TrialState.PRUNED)
    if not all(math.isfinite(v) for v in values):
        return study.tell(trial, state=TrialState.FAIL)
    return study.tell(trial, values)


def row_of(tune, trial):
    """A trial's row (a FrozenTrial of the study)."""
    a = trial.user_attrs.get(ATTR, {})
    metrics = a.get("metrics", {})
    row = {"run": trial.number, **{k: float(trial.params.get(k, math.nan)) for k in tune.keys}}
    row |= {c: float(metrics.get(c, math.nan)) for c in metric_columns(tune)}
    row |= {constraint_column(g): g.violation(objective.value(metrics, g)) for g in tune.constraints}
    row |= {"diverged": bool(a.get("diverged", False)), "reason": a.get("reason", ""),
            "step_us": float(a.get("step_us", math.nan)), "seconds": float(a.get("seconds", math.nan)),
            "feasible": bool(a.get("feasible", False)), "state": trial.state.name}
    return row


def frame(tune, rows):
    df = pd.DataFrame(rows, columns=store.schema(*_layout(tune)).names)
    return df.sort_values("run", kind="stable").reset_index(drop=True)


def _layout(tune):
    c = columns(tune)
    return c.varied, c.metrics, c.extra


class _Inline:
    """Trials in this process, one at a time."""
    slots, ahead = 1, False

    def __init__(self, loops):
        self.names, self.loops, self.queue = tuple(loops), tuple(loops.values()), []

    def submit(self, number, params):
        self.queue.append((number, params))
        return number

    def next(self):
        number, params = self.queue.pop(0)
        return number, run_trial(self.names, number, params, *self.loops)


class _Cluster:
    """Trials on a Dask cluster: the Loops broadcast once, one task per trial."""
    ahead = True

    def __init__(self, client, loops, digest):
        from distributed import as_completed

        self.client, self.names, self.digest = client, tuple(loops), digest
        self.shared = [client.scatter(loop, broadcast=True, hash=False) for loop in loops.values()]
        self.slots = max(1, sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values()))
        self.done = as_completed()

    def submit(self, number, params):
        future = self.client.submit(run_trial, self.names, number, params, *self.shared, pure=False,
                                    key=f"psmc-trial-{self.digest}-{number}")
        self.done.add(future)
        return future

    def next(self):
        future = next(self.done)
        try:
            return future, future.result()
        except Exception as exc:  # e.g. KilledWorker: the trial's worker died too often
            return future, {"metrics": {}, "reason": f"failed on the cluster: {type(exc).__name__}: {exc}",
                            "seconds": math.nan, "step_us": math.nan}


REJECTED = {"metrics": {}, "seconds": 0.0, "step_us": math.nan}


def _drive(study, tune, todo, pool, record):
    """Ask, run and tell ``todo`` trials with ``pool.slots`` of them in flight. On a cluster one more
    trial is asked ahead while the workers are busy, so that a worker that finishes gets the next
    trial before this process tells Optuna the finished one (the sampler's constant liar counts the
    trial asked ahead as running); a trial the analytic conditions reject is told at once."""
    asked, in_flight, ahead = 0, {}, None

    def ask():
        nonlocal asked
        while asked < todo:
            trial = study.ask()
            asked += 1
            params = suggest(tune, trial)
            reason = objective.rejection(tune, params)
            if not reason:
                return trial, params
            record(tell(study, tune, trial, REJECTED | {"reason": reason}, rejected=True))
        return None

    def submit(item):
        trial, params = item
        in_flight[pool.submit(trial.number, params)] = trial

    while True:
        while len(in_flight) < pool.slots:
            item, ahead = ahead or ask(), None
            if item is None:
                break
            submit(item)
        if not in_flight:
            return
        if ahead is None and pool.ahead:
            ahead = ask()
        handle, result = pool.next()
        trial = in_flight.pop(handle)
        if ahead is not None:
            submit(ahead)
            ahead = None
        record(tell(study, tune, trial, result))


def check_resume(tune, out, resume):
    """The checks of `studies.open_study` before anything is made: exit 2 early."""
    path = studies.study_path(out)
    if path.exists() and not resume:
        raise ParameterError(f"--out: {path} already holds a tune's study; give --resume to continue it or a new --out")


def size(tune: spec.Tune, trials: int, max_steps: int | None = sizes.MAX_STEPS) -> sizes.Size:
    """The tune's size for the shared limits (sweep.sizes): trials x scenarios runs, the longest
    scenario's steps, trials x the steps of every scenario in all.

    Args:
        tune: The loaded spec.
        trials: The number of trials.
        max_steps: The most communication steps in all (None: no limit).

    Returns:
        The size.

    Raises:
        ParameterError: beyond a limit.
    """
    longest = max(spec.steps(r.stop, tune.step) for r in tune.runs)
    return sizes.check(trials * len(tune.runs), longest, tune.total_steps(trials), max_runs=None, max_steps=max_steps,
                       what="psmc tune", run_hint="lower the scenario's stop or raise step")


def _study_and_client(tune, out, resume, cluster):
    """(the study, the Dask client or None): an existing study of another spec is refused before the
    cluster (``(scheduler, workers)``; None: inline) starts, a new study made only once it is up."""
    existing = resume and studies.study_path(out).exists()
    study = studies.open_study(tune, out, resume)[0] if existing else None   # another spec's: refused here
    client = None if cluster is None else connect(*cluster)                  # before a new study is made
    if study is None:
        try:
            study = studies.open_study(tune, out, resume)[0]
        except BaseException:
            if client is not None:
                close(client, cluster[0])
            raise
    return study, client


def _rows_and_sink(tune, study, out):
    """The rows of the study's finished trials, and the row store that holds them and takes the next."""
    rows = [row_of(tune, t) for t in study.get_trials(deepcopy=False) if t.state.is_finished()]
    previous = pa.Table.from_pylist(rows, schema=store.schema(*_layout(tune))) if rows else None
    return rows, store.RowStore(out, columns(tune), previous)


def run(tune: spec.Tune | str | os.PathLike, out: str | os.PathLike, trials: int | None = None, scheduler: str | None = None,
        workers: int | None = None, resume: bool = False, inline: bool = False, fmu_dir: str | os.PathLike | None = None,
        on_trial: Callable[[dict], Any] | None = None, progress: bool = False, max_steps: int | None = sizes.MAX_STEPS,
        announce: Callable[[str], Any] | None = None) -> tuple[pd.DataFrame, optuna.Study]:
    """Run a tune until its study holds ``trials`` finished trials, its size checked first (`size`).

    Args:
        tune: A `spec.Tune`, or a tune spec's path.
        out: The trials' Parquet file (the study's journal beside it).
        trials: The finished trials to reach (None: the spec's).
        scheduler: A Dask scheduler's address (None: a new local cluster).
        workers: The local cluster's worker processes (None: one per core).
        resume: Continue the study at ``out`` (else one there is refused).
        inline: Run the trials in this process, without Dask.
        fmu_dir: The FMUs' folder (None: the default build folder).
        on_trial: Called in this process with each finished trial's row.
        progress: Show a progress bar on stderr.
        max_steps: The most communication steps in all (None: no limit).
        announce: Called with the time estimate's line (sweep.sizes.describe).

    Returns:
        (the rows as a DataFrame sorted by trial, the Optuna study).

    Raises:
        RunInterrupted: On Ctrl-C: the finished trials are kept, ``--resume`` runs the rest.
    """
    from tqdm import tqdm

    tune = tune if isinstance(tune, spec.Tune) else spec.load(tune)
    n = spec.check_trials(tune.trials if trials is None else trials)
    check_workers(workers)
    out = check_output_file(out)
    measure = size(tune, n, max_steps)
    check_resume(tune, out, resume)
    study, client = _study_and_client(tune, out, resume, None if inline else (scheduler, workers))
    todo = max(0, n - len(studies.finished(study)))
    if announce is not None:
        announce(sizes.describe(measure, 1 if client is None else sum(client.nthreads().values()), "tune"))
    rows, sink = _rows_and_sink(tune, study, out)
    bar = tqdm(total=n, initial=n - todo, desc="psmc tune", unit="trial", disable=not progress, file=sys.stderr)
    def record(trial):
        row = row_of(tune, trial)
        rows.append(row)
        sink.append(row)
        bar.update()
        if on_trial is not None:
            on_trial(row)
    try:
        loops = build_loops(tune, fmu_dir)
        pool = _Inline(loops) if client is None else _Cluster(client, loops, tune.digest)
        _drive(study, tune, todo, pool, record)
    except KeyboardInterrupt:
        raise RunInterrupted(f"{len(studies.finished(study))} of {n} trials finished; they are in {out} and its "
                             "study, and --resume runs the rest", time=math.nan, where="tune") from None
    finally:
        bar.close()
        sink.close()
        if client is not None:
            close(client, scheduler)
    return frame(tune, rows), study
