"""Run a sweep's runs on Dask (dask.distributed): a local cluster of worker processes by
default, an existing cluster by its scheduler address (cluster.py), or in this process (``inline``).

The container FMU is built once here and broadcast to every worker (``Client.scatter``);
each worker process instantiates it once (runner._instance). Rows reach the store as runs
finish, in any order; a worker that dies takes its runs with it and the scheduler runs them
again elsewhere.
"""
from __future__ import annotations

import itertools
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd

from ..errors import RunInterrupted
from ..building.paths import check_output_file
from . import runner, sizes, spec, store
from .cluster import check_workers, close, connect

if TYPE_CHECKING:
    import os
    from collections.abc import Callable


def _inline(sweep, loops, todo):
    for index, params in todo:
        yield runner.run(loops[spec.step_of(sweep, params)], index, params)


BATCH_SECONDS = 0.2   # a task's runs take about this long at the estimated speed (sizes.py)
BATCH_MAX = 1000      # runs in one task
IN_FLIGHT = 4         # tasks submitted and not yet finished, per worker thread


def batch_size(sweep, n_todo, workers):
    """Runs per Dask task: one for runs of BATCH_SECONDS or more, more for short runs (a task
    costs the scheduler about a millisecond), never so many that a worker gets fewer than
    IN_FLIGHT tasks."""
    longest = max(spec.steps(sweep.stop, h) for h in spec.step_counts(sweep))
    per_run = sizes.estimate(longest, 1)
    return max(1, min(BATCH_MAX, int(BATCH_SECONDS / per_run), math.ceil(n_todo / (IN_FLIGHT * max(workers, 1)))))


def _batches(sweep, todo, size):
    """``todo``'s (index, params) in lists of at most ``size`` consecutive runs of one step."""
    batch = []
    for item in todo:
        if batch and (len(batch) >= size or spec.step_of(sweep, item[1]) != spec.step_of(sweep, batch[0][1])):
            yield batch
            batch = []
        batch.append(item)
    if batch:
        yield batch


def run_batch(loop, runs, indices):
    """The rows of runs ``indices`` of ``runs`` (spec.Runs, made here) on one worker, in order."""
    return [runner.run(loop, i, runs[i]) for i in indices]


def _indices(batch):
    """The run indices of ``batch``: a range when they follow each other (a task's message
    then costs the same whatever the batch's size)."""
    first, last = batch[0][0], batch[-1][0]
    return range(first, last + 1) if last - first + 1 == len(batch) else [i for i, _ in batch]


def _on_cluster(client, sweep, loops, todo, n_todo=None):
    """Rows of ``todo`` as their tasks finish, with at most IN_FLIGHT tasks per worker thread
    submitted at a time (a task is one batch of runs, sent as run indices: the workers make
    the runs from the broadcast spec.Runs), so that neither this process nor the scheduler
    holds more than a window of the runs."""
    from distributed import as_completed

    threads = max(sum(client.nthreads().values()), 1)
    n_todo = len(todo) if n_todo is None else n_todo
    size = batch_size(sweep, n_todo, threads)
    shared = {h: client.scatter(loop, broadcast=True, hash=False) for h, loop in loops.items()}
    runs, = client.scatter([sweep.runs], broadcast=True, hash=False)
    batches = _batches(sweep, todo, size)
    pending, queue = {}, as_completed()

    def submit():
        for batch in itertools.islice(batches, IN_FLIGHT * threads - len(pending)):
            future = client.submit(run_batch, shared[spec.step_of(sweep, batch[0][1])], runs, _indices(batch),
                                   key=f"psmc-run-{sweep.digest}-{batch[0][0]}", pure=False)
            pending[future.key] = batch
            queue.add(future)

    submit()
    for future in queue:
        batch = pending.pop(future.key)
        try:
            rows = future.result()
        except Exception as exc:  # e.g. KilledWorker: the run's worker died too often
            why = f"failed on the cluster: {type(exc).__name__}: {exc}"
            rows = [{"run": i, **p, "diverged": True, "reason": why} for i, p in batch]
        future.release()
        submit()
        yield from rows


def _complete(row, sweep):
    """A row with every column (a cluster failure carries no metrics)."""
    full = {m: float("nan") for m in sweep.metrics} | {"step_us": float("nan"), "seconds": float("nan")}
    return full | row


def run(sweep: spec.Sweep | str | os.PathLike, out: str | os.PathLike | None = None, scheduler: str | None = None,
        workers: int | None = None, resume: bool = False, progress: bool = False, inline: bool = False,
        fmu_dir: str | os.PathLike | None = None, on_row: Callable[[dict], Any] | None = None,
        max_runs: int | None = None, max_steps: int | None = None, announce: Callable[[str], Any] | None = None) -> pd.DataFrame:
    """Run every run of ``sweep`` not yet in ``out``, counted first (`spec.size`); ``out`` gets each row as it finishes.

    Args:
        sweep: a `spec.Sweep`, or the path of a sweep spec.
        out: the Parquet file the rows are appended to (None: kept in memory only).
        scheduler: a dask scheduler's address ("tcp://host:port"); None: a local cluster.
        workers: the local cluster's worker processes (None: one per core).
        resume: skip the runs already in ``out``.
        progress: show a progress bar on stderr.
        inline: run in this process, without dask.
        fmu_dir: the folder the FMUs are built into (None: the default build folder).
        on_row: called with each finished run's row.
        max_runs: the most runs allowed (None: sizes.MAX_RUNS).
        max_steps: the most communication steps over all runs (None: sizes.MAX_STEPS).
        announce: called with the one-line time estimate before the runs start.

    Returns:
        The rows, one per run (its varied values and metrics), as a DataFrame sorted by ``run``.

    Raises:
        ParameterError: beyond ``max_runs`` / ``max_steps``, or a bad option.
        RunInterrupted: on Ctrl-C (``out`` keeps the finished rows; ``--resume`` runs the rest).
    """
    from tqdm import tqdm

    sweep = sweep if isinstance(sweep, spec.Sweep) else spec.load(sweep)
    size = spec.size(sweep, max_runs, max_steps)
    check_workers(workers)
    out = None if out is None else check_output_file(out)
    previous = store.read_done(out, sweep) if (out is not None and resume) else None
    rows = [] if previous is None or out is not None else previous.to_pylist()
    done = set() if previous is None else set(previous.column("run").to_pylist())
    n_todo = len(sweep.runs) - len(done)
    todo = ((i, p) for i, p in enumerate(sweep.runs) if i not in done)
    client = None if inline else connect(scheduler, workers)  # before any file is made
    if announce is not None:
        announce(sizes.describe(size, 1 if client is None else sum(client.nthreads().values())))
    sink = None if out is None else store.RowStore(out, sweep, previous)
    bar = tqdm(total=len(sweep.runs), initial=len(done), desc="psmc sweep", unit="run", disable=not progress,
               file=sys.stderr)
    count = [len(done)]
    try:
        loops = runner.build_loops(sweep, fmu_dir)
        finished = _inline(sweep, loops, todo) if client is None else _on_cluster(client, sweep, loops, todo, n_todo)
        _collect(finished, sweep, rows if out is None else None, sink, on_row, bar, count)
    except KeyboardInterrupt:
        kept = f"; they are in {out}, and --resume runs the rest" if out is not None else ""
        raise RunInterrupted(f"{count[0]} of {len(sweep.runs)} runs finished{kept}", time=math.nan,
                             where="sweep") from None
    finally:
        bar.close()
        if sink is not None:
            sink.close()
        if client is not None:
            close(client, scheduler)
    return frame(rows, sweep) if out is None else read(out)


def _collect(finished, sweep, rows, sink, on_row, bar, count):
    """Each finished run's row, completed, into ``rows`` (unless None), the store and ``on_row``."""
    for row in finished:
        row = _complete(row, sweep)
        if rows is not None:
            rows.append(row)
        if sink is not None:
            sink.append(row)
        count[0] += 1
        if on_row is not None:
            on_row(row)
        bar.update()


def frame(rows: list[dict], sweep: spec.Sweep) -> pd.DataFrame:
    """Rows as a DataFrame in the store's column order, sorted by run.

    Args:
        rows: One dict per run (its columns).
        sweep: The sweep (its varied keys and metrics name the columns).

    Returns:
        The DataFrame, sorted by ``run``.
    """
    columns = store.schema(sweep.varied, sweep.metrics).names
    df = pd.DataFrame(rows, columns=columns)
    return df.sort_values("run", kind="stable").reset_index(drop=True)


def read(path: str | os.PathLike) -> pd.DataFrame:
    """The rows of a sweep's Parquet file, sorted by run.

    Args:
        path: The file ``psmc sweep --out`` wrote.

    Returns:
        The rows, sorted by ``run``.
    """
    return pd.read_parquet(Path(path)).sort_values("run", kind="stable").reset_index(drop=True)
