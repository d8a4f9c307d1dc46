"""Run a sweep's runs on Dask (dask.distributed): a local cluster of worker processes by
default, an existing cluster by its scheduler address, or in this process (``inline``).

The container FMU is built once here and broadcast to every worker (``Client.scatter``);
each worker process instantiates it once (runner._instance). Rows reach the store as runs
finish, in any order; a worker that dies takes its runs with it and the scheduler runs them
again elsewhere.
"""
from __future__ import annotations

import logging
import math
import os
import sys
from pathlib import Path

import pandas as pd

from ..errors import ParameterError, RunInterrupted
from ..building.paths import check_output_file
from . import runner, spec, store

CONNECT_TIMEOUT = "10s"


def connect(scheduler=None, workers=None):
    """A dask.distributed Client: to the scheduler at ``scheduler`` ("tcp://host:port"), else
    to a new LocalCluster of ``workers`` processes (default one per core), one thread each."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            return Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ParameterError(f"--scheduler: cannot reach a Dask scheduler at {scheduler!r} ({exc})") from None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    return Client(cluster)


def check_workers(workers):
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ParameterError(f"--workers must be a whole number >= 1, got {workers!r}")
    return workers


def _inline(sweep, loops, todo):
    for index, params in todo:
        yield runner.run(loops[spec.step_of(sweep, params)], index, params)


def _on_cluster(client, sweep, loops, todo):
    from distributed import as_completed

    shared = {h: client.scatter(loop, broadcast=True, hash=False) for h, loop in loops.items()}
    futures = {client.submit(runner.run, shared[spec.step_of(sweep, p)], i, p, key=f"psmc-run-{sweep.digest}-{i}",
                             pure=False): (i, p) for i, p in todo}
    for future in as_completed(futures):
        try:
            yield future.result()
        except Exception as exc:  # e.g. KilledWorker: the run's worker died too often
            i, p = futures[future]
            yield {"run": i, **p, "diverged": True, "reason": f"failed on the cluster: {type(exc).__name__}: {exc}"}


def _complete(row, sweep):
    """A row with every column (a cluster failure carries no metrics)."""
    full = {m: float("nan") for m in sweep.metrics} | {"step_us": float("nan"), "seconds": float("nan")}
    return full | row


def run(sweep, out=None, scheduler=None, workers=None, resume=False, progress=False, inline=False, fmu_dir=None,
        on_row=None):
    """Run every run of ``sweep`` (a spec.Sweep or the path of a spec) not yet in ``out``
    (with ``resume``); returns the rows as a DataFrame sorted by run. With ``out`` the rows
    are appended to that Parquet file as they finish; an interruption keeps the finished ones.
    ``on_row(row)`` is called in this process as each run finishes."""
    from tqdm import tqdm

    sweep = sweep if isinstance(sweep, spec.Sweep) else spec.load(sweep)
    check_workers(workers)
    out = None if out is None else check_output_file(out)
    previous = store.read_done(out, sweep) if (out is not None and resume) else None
    rows = [] if previous is None else previous.to_pylist()
    done = {r["run"] for r in rows}
    todo = [(i, p) for i, p in enumerate(sweep.runs) if i not in done]
    client = None if inline else connect(scheduler, workers)  # before any file is made
    sink = None if out is None else store.RowStore(out, sweep, previous)
    bar = tqdm(total=len(sweep.runs), initial=len(done), desc="psmc sweep", unit="run", disable=not progress,
               file=sys.stderr)
    try:
        loops = runner.build_loops(sweep, fmu_dir)
        finished = _inline(sweep, loops, todo) if client is None else _on_cluster(client, sweep, loops, todo)
        _collect(finished, sweep, rows, sink, on_row, bar)
    except KeyboardInterrupt:
        kept = f"; they are in {out}, and --resume runs the rest" if out is not None else ""
        raise RunInterrupted(f"{len(rows)} of {len(sweep.runs)} runs finished{kept}", time=math.nan,
                             where="sweep") from None
    finally:
        bar.close()
        if sink is not None:
            sink.close()
        if client is not None:
            _close(client, scheduler)
    return frame(rows, sweep)


def _collect(finished, sweep, rows, sink, on_row, bar):
    """Each finished run's row, completed, into ``rows``, the store and ``on_row``."""
    for row in finished:
        row = _complete(row, sweep)
        rows.append(row)
        if sink is not None:
            sink.append(row)
        if on_row is not None:
            on_row(row)
        bar.update()


def _close(client, scheduler):
    cluster = client.cluster if scheduler is None else None
    client.close()
    if cluster is not None:
        cluster.close()


def frame(rows, sweep):
    """Rows as a DataFrame in the store's column order, sorted by run."""
    columns = store.schema(sweep.varied, sweep.metrics).names
    df = pd.DataFrame(rows, columns=columns)
    return df.sort_values("run", kind="stable").reset_index(drop=True)


def read(path):
    """The rows of a sweep's Parquet file, sorted by run."""
    return pd.read_parquet(Path(path)).sort_values("run", kind="stable").reset_index(drop=True)
