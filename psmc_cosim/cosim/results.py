"""Results: CSV in the FMI cross-check style (``time`` first, quoted names) or Parquet,
written in chunks while a run goes, or collected into a DataFrame.

A sink takes chunks of rows (``write(times, rows)``) and is closed once; whatever was
written before a divergence or an interruption is a valid file.
"""
from __future__ import annotations

import contextlib
import csv
import os
import signal
import threading
from collections.abc import Sequence

import typing

import numpy as np

if typing.TYPE_CHECKING:
    import pandas as pd

_HELD = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def _signals_held():
    """Ctrl-C and SIGTERM wait until a chunk is on disk (and counted): the file never ends
    in half a row and the count is the file's. Python runs signal handlers in the main thread
    between bytecodes, so a handler that only records the signal holds it, whatever threads
    the writer uses (a signal mask would not: pyarrow writes from its own threads); the
    signal is delivered to the previous handler once the chunk is written."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending = []
    previous = {s: signal.signal(s, lambda signum, frame: pending.append(signum)) for s in _HELD}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        if pending:
            handler = previous[pending[0]]
            if callable(handler):
                handler(pending[0], None)
            elif handler == signal.SIG_DFL:
                os.kill(os.getpid(), pending[0])


CSV_BYTES_PER_VALUE = 24  # "%.17g" and a comma, at most
PARQUET_BYTES_PER_VALUE = 8


class CsvSink:
    """CSV with a quoted header and full double precision; each chunk is formatted first
    and written with one call, so an interruption never leaves half a line.

    Args:
        path: The file (created or overwritten; the header is written at once).
        columns: The outputs' names (``time`` comes first).
    """

    def __init__(self, path: str | os.PathLike, columns: Sequence[str]):
        self.path, self.rows = path, 0
        self._line = ",".join(["%.17g"] * (len(columns) + 1)) + "\n"
        self._file = open(path, "w", newline="")
        csv.writer(self._file, quoting=csv.QUOTE_ALL).writerow(["time", *columns])
        self._file.flush()

    def write(self, times: np.ndarray, rows: np.ndarray) -> None:
        """Append a chunk, formatted ``%.17g``.

        Args:
            times: The rows' times (s), one per row.
            rows: The values, one row per time and one column per output.
        """
        if len(times):
            # one %-format over the whole chunk (np.savetxt leaves its buffers in reference cycles)
            text = (self._line * len(times)) % tuple(np.column_stack([times, rows]).ravel().tolist())
            with _signals_held():
                self._file.write(text)
                self._file.flush()
                self.rows += len(times)

    def close(self) -> None:
        """Close the file."""
        self._file.close()

    def result(self) -> None:
        """None: the rows are in the file."""
        return None


class ParquetSink:
    """Parquet (one row group per chunk; the footer is written on close).

    Args:
        path: The file (created or overwritten).
        columns: The outputs' names (``time`` comes first).
    """

    def __init__(self, path: str | os.PathLike, columns: Sequence[str]):
        import pyarrow as pa
        import pyarrow.parquet as pq

        self.path, self.rows, self._pa = path, 0, pa
        self._names = ["time", *columns]
        self._writer = pq.ParquetWriter(path, pa.schema([(c, pa.float64()) for c in self._names]))

    def write(self, times: np.ndarray, rows: np.ndarray) -> None:
        """Append a chunk as one row group.

        Args:
            times: The rows' times (s), one per row.
            rows: The values, one row per time and one column per output.
        """
        if len(times):
            arrays = [self._pa.array(np.ascontiguousarray(times))]
            arrays += [self._pa.array(np.ascontiguousarray(rows[:, j])) for j in range(rows.shape[1])]
            table = self._pa.Table.from_arrays(arrays, names=self._names)
            with _signals_held():
                self._writer.write_table(table)
                self.rows += len(times)

    def close(self) -> None:
        """Write the Parquet footer and close the file."""
        self._writer.close()

    def result(self) -> None:
        """None: the rows are in the file."""
        return None


class FrameSink:
    """Collects the chunks; ``result()`` is the DataFrame indexed by time. The rows are kept
    as given (the master hands over a fresh array per chunk), the times are copied.

    Args:
        columns: The outputs' names.
    """

    def __init__(self, columns: Sequence[str]):
        self.columns, self.rows, self._chunks = list(columns), 0, []

    def write(self, times: np.ndarray, rows: np.ndarray) -> None:
        """Keep a chunk: a copy of ``times`` and ``rows`` itself.

        Args:
            times: The rows' times (s), one per row.
            rows: The values, one row per time and one column per output.
        """
        self._chunks.append((np.array(times), rows))
        self.rows += len(times)

    def close(self) -> None:
        """Nothing to close."""
        pass

    def result(self) -> pd.DataFrame:
        """The chunks written so far.

        Returns:
            One DataFrame indexed by ``time``, one column per output.
        """
        if len(self._chunks) == 1:
            times, rows = self._chunks[0]
        elif self._chunks:
            times, rows = (np.concatenate(part) for part in zip(*self._chunks))
        else:
            times, rows = np.empty(0), np.empty((0, len(self.columns)))
        import pandas as pd     # here, not at the top: pandas (~0.5 s) stays out of psmc check
        return pd.DataFrame(rows, index=pd.Index(times, name="time"), columns=self.columns, copy=False)


def is_parquet(path):
    return str(path).lower().endswith(".parquet")


def open_sink(path: str | os.PathLike, columns: Sequence[str]) -> CsvSink | ParquetSink:
    """A file sink for ``path``: Parquet when the name ends in ``.parquet``, else CSV.

    Args:
        path: The file.
        columns: The outputs' names.

    Returns:
        The open sink.
    """
    return ParquetSink(path, columns) if is_parquet(path) else CsvSink(path, columns)


def bytes_per_row(path: str | os.PathLike, n_columns: int) -> int:
    """An upper estimate of the bytes one row of ``n_columns`` outputs (and time) takes on disk.

    Args:
        path: The file (its name says CSV or Parquet).
        n_columns: The number of outputs.

    Returns:
        Bytes per row: 24 per value in CSV, 8 in Parquet.
    """
    per_value = PARQUET_BYTES_PER_VALUE if is_parquet(path) else CSV_BYTES_PER_VALUE
    return per_value * (n_columns + 1)


def write_frame(frame: pd.DataFrame, path: str | os.PathLike) -> None:
    """Write ``frame`` (index time) as CSV (or Parquet, by the name), in the sinks' format.

    Args:
        frame: the outputs, indexed by time, one column per output.
        path: the file; Parquet when its name ends in ``.parquet``, else CSV.
    """
    sink = open_sink(path, frame.columns)
    try:
        sink.write(frame.index.to_numpy(dtype=float), frame.to_numpy(dtype=float))
    finally:
        sink.close()


def read_result(path: str | os.PathLike) -> pd.DataFrame:
    """A result file (CSV or Parquet, by the name) as a DataFrame indexed by time.

    Args:
        path: a file written by `simulate_to_file` or `write_frame`; Parquet when its name ends in ``.parquet``.

    Returns:
        The outputs as floats, indexed by ``time``, one column per output.
    """
    import pandas as pd         # here, not at the top: pandas (~0.5 s) stays out of psmc check
    if is_parquet(path):
        return pd.read_parquet(path).set_index("time")
    return pd.read_csv(path, index_col="time", dtype=np.float64)
