"""The sweep's rows in one Parquet file, appended as runs finish.

Rows go to ``FILE.partial`` (the rows of an earlier session first, with --resume) in row
groups of at most FLUSH_ROWS rows or FLUSH_SECONDS; closing the store (normal end, an error,
Ctrl-C or SIGTERM) writes the Parquet footer and renames it to FILE. The file's metadata
holds the sweep's digest, so that --resume refuses the rows of another sweep.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import ParameterError

FLUSH_ROWS = 64
FLUSH_SECONDS = 2.0
_DIGEST_KEY = b"psmc_sweep_digest"


def schema(varied, metrics):
    fields = [pa.field("run", pa.int64()), *(pa.field(k, pa.float64()) for k in varied),
              *(pa.field(m, pa.float64()) for m in metrics), pa.field("diverged", pa.bool_()),
              pa.field("reason", pa.string()), pa.field("step_us", pa.float64()), pa.field("seconds", pa.float64())]
    return pa.schema(fields)


def read_done(path, digest):
    """The table of a finished or interrupted sweep at ``path`` for --resume (None if none);
    ParameterError when the file is not this sweep's."""
    path = Path(path)
    if not path.exists():
        return None
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowInvalid) as exc:
        raise ParameterError(f"--resume: {path} is not a readable Parquet file ({exc})") from None
    found = (table.schema.metadata or {}).get(_DIGEST_KEY)
    if found != digest.encode():
        raise ParameterError(f"--resume: {path} holds the rows of another sweep (its spec, values or horizon "
                             "differ); give a new --out or drop --resume")
    return table


class RowStore:
    def __init__(self, path, sweep, previous=None):
        self.path = Path(path)
        self.partial = self.path.with_name(self.path.name + ".partial")
        self.schema = schema(sweep.varied, sweep.metrics).with_metadata({_DIGEST_KEY: sweep.digest.encode()})
        self.writer = pq.ParquetWriter(self.partial, self.schema)
        self.rows, self.written, self.last = [], 0, time.monotonic()
        if previous is not None and previous.num_rows:
            self.writer.write_table(previous.cast(self.schema))
            self.written = previous.num_rows

    def append(self, row):
        self.rows.append(row)
        if len(self.rows) >= FLUSH_ROWS or time.monotonic() - self.last >= FLUSH_SECONDS:
            self.flush()

    def flush(self):
        if self.rows:
            table = pa.Table.from_pylist(self.rows, schema=self.schema)
            self.writer.write_table(table)
            self.written += len(self.rows)
            self.rows = []
        self.last = time.monotonic()

    def close(self):
        """Write what is buffered and the footer, and put the file in place: every row so far."""
        self.flush()
        self.writer.close()
        os.replace(self.partial, self.path)
        return self.written
