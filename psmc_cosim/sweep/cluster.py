"""The Dask cluster of a sweep or a tune (dask.distributed): a client to an existing scheduler
by its address, or to a new local cluster of worker processes, and its closing. Shared by
sweep.execute and tune.execute.
"""
from __future__ import annotations

import logging
import os
from typing import TYPE_CHECKING

from ..errors import ParameterError

if TYPE_CHECKING:
    from distributed import Client

CONNECT_TIMEOUT = "10s"


def connect(scheduler: str | None = None, workers: int | None = None) -> Client:
    """A dask.distributed Client to a scheduler, else to a new local cluster.

    Args:
        scheduler: The scheduler's address ("tcp://host:port"); None: a new LocalCluster.
        workers: The LocalCluster's worker processes, one thread each (None: one per core).

    Returns:
        The client.

    Raises:
        ParameterError: no scheduler answers at ``scheduler``.
    """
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
    """``workers`` (None: one per core), or ParameterError unless a whole number >= 1."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ParameterError(f"--workers must be a whole number >= 1, got {workers!r}")
    return workers


def close(client, scheduler):
    """Close ``client``, and the local cluster it started (none when it joined ``scheduler``)."""
    cluster = client.cluster if scheduler is None else None
    client.close()
    if cluster is not None:
        cluster.close()
