"""Results on disk: CSV in the FMI cross-check style (``time`` first, quoted names)."""
from __future__ import annotations

import csv

import pandas as pd


def write_csv(frame: pd.DataFrame, path):
    """Write ``frame`` (index time) with a quoted header and full double precision."""
    with open(path, "w", newline="") as f:
        csv.writer(f, quoting=csv.QUOTE_ALL).writerow(["time", *frame.columns])
        frame.to_csv(f, header=False, index=True, float_format="%.17g")


def read_csv(path) -> pd.DataFrame:
    return pd.read_csv(path, index_col="time")
