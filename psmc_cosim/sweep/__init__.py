"""Gain and uncertainty sweeps: a TOML spec (spec.py), one run at C speed in a container FMU
with the Monitor (runner.py), runs on Dask (execute.py), rows in Parquet (store.py) and an
HTML page of heatmaps and distributions (html.py)."""
