"""The sweep's rows in one Parquet file, appended as runs finish.

Rows go to ``FILE.partial`` (the rows of an earlier session first, with --resume) in row
groups of FLUSH_SECONDS of rows (at most FLUSH_ROWS rows: a group's metadata stays in the
writer until the footer, so a group per few rows would grow memory with the number of
runs); closing the store (normal end, an error, Ctrl-C or SIGTERM) writes the Parquet footer and renames it to FILE. The file's metadata
holds the sweep's digest, so that --resume refuses the rows of another sweep.

Each row is also written at once to ``FILE.journal`` (JSON lines after a header with the
digest), removed when the store closes: a process killed outright (SIGKILL, a lost machine)
leaves its rows there, and --resume takes them.
"""
from __future__ import annotations

import json
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import ParameterError

FLUSH_ROWS = 65536
FLUSH_SECONDS = 2.0
_DIGEST_KEY = b"psmc_sweep_digest"


def schema(varied: Sequence[str], metrics: Sequence[str], extra: Sequence[pa.Field] = ()) -> pa.Schema:
    """The rows' columns: run, the varied parameters, the metrics, diverged, reason, step_us, seconds.

    Args:
        varied: The names of the varied parameters (float64 columns).
        metrics: The names of the metric columns (float64).
        extra: More pyarrow fields, for the rows of other tools (psmc tune's trials).

    Returns:
        The pyarrow schema.
    """
    fields = [pa.field("run", pa.int64()), *(pa.field(k, pa.float64()) for k in varied),
              *(pa.field(m, pa.float64()) for m in metrics), pa.field("diverged", pa.bool_()),
              pa.field("reason", pa.string()), pa.field("step_us", pa.float64()), pa.field("seconds", pa.float64()),
              *extra]
    return pa.schema(fields)


def journal_of(path) -> Path:
    """The journal beside the Parquet file ``path`` (``<name>.journal``): a JSON line per row, until it closes."""
    path = Path(path)
    return path.with_name(path.name + ".journal")


def _journal_rows(path, digest):
    """The rows of a killed session's journal (none without one); ParameterError for another sweep's."""
    journal = journal_of(path)
    if not journal.exists():
        return []
    records = []
    for line in journal.read_text(encoding="utf-8").splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:  # the last line of a killed writer may be cut short
            break
    header, rows = (records[0], records[1:]) if records else ({}, [])
    if header.get("digest") != digest:
        raise ParameterError(f"--resume: {journal} holds the rows of another sweep; give a new --out or drop --resume")
    return rows


def read_done(path: str | os.PathLike, sweep: Any) -> pa.Table | None:
    """The rows of a finished, interrupted or killed sweep at ``path``, for --resume.

    Args:
        path: The sweep's Parquet file (its journal beside it).
        sweep: The loaded spec (its ``digest``, ``varied`` and ``metrics``).

    Returns:
        pyarrow.Table | None: the Parquet file's rows and its journal's, or None if neither exists.

    Raises:
        ParameterError: the file or the journal holds another sweep's rows, or is not readable.
    """
    path = Path(path)
    table = _parquet(path, sweep.digest) if path.exists() else None
    extra = _journal_rows(path, sweep.digest)
    if not extra:
        return table
    rows = {} if table is None else {r["run"]: r for r in table.to_pylist()}
    rows |= {r["run"]: r for r in extra}
    return pa.Table.from_pylist(list(rows.values()), schema=schema(sweep.varied, sweep.metrics))


def _parquet(path, digest):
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
    """The rows of a sweep (or a tune) written as they come: a ``.partial`` Parquet file flushed
    every FLUSH_ROWS rows or FLUSH_SECONDS, a journal line per row (what a kill leaves), and on
    `close` the file put in place.

    Args:
        path: The Parquet file to write.
        sweep: The spec (``varied``, ``metrics``, ``digest``; ``extra`` fields if it has them).
        previous: A pyarrow Table of rows already done (`read_done`), written first.
    """

    def __init__(self, path: str | os.PathLike, sweep: Any, previous: pa.Table | None = None):
        self.path = Path(path)
        self.partial = self.path.with_name(self.path.name + ".partial")
        self.schema = schema(sweep.varied, sweep.metrics, getattr(sweep, "extra", ())).with_metadata(
            {_DIGEST_KEY: sweep.digest.encode()})
        self.writer = pq.ParquetWriter(self.partial, self.schema)
        self.journal = open(journal_of(path), "w", encoding="utf-8")  # closed in close()
        self._journal({"digest": sweep.digest})
        self.rows, self.written, self.last = [], 0, time.monotonic()
        if previous is not None and previous.num_rows:
            self.writer.write_table(previous.cast(self.schema))
            self.written = previous.num_rows
            for row in previous.to_pylist():
                self._journal(row)

    def _journal(self, record):
        self.journal.write(json.dumps(record) + "\n")
        self.journal.flush()

    def append(self, row: dict) -> None:
        """Add one row: journalled now, written at the next flush.

        Args:
            row: {column: value}.
        """
        self._journal(row)
        self.rows.append(row)
        if len(self.rows) >= FLUSH_ROWS or time.monotonic() - self.last >= FLUSH_SECONDS:
            self.flush()

    def flush(self) -> None:
        """Write the buffered rows to the Parquet file."""
        if self.rows:
            table = pa.Table.from_pylist(self.rows, schema=self.schema)
            self.writer.write_table(table)
            self.written += len(self.rows)
            self.rows = []
        self.last = time.monotonic()

    def close(self) -> int:
        """Write what is buffered and the footer, and put the file in place: every row so far.

        Returns:
            The number of rows in the file.
        """
        self.flush()
        self.writer.close()
        os.replace(self.partial, self.path)
        self.journal.close()
        os.remove(self.journal.name)
        return self.written
