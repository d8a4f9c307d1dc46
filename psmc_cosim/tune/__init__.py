"""``psmc tune``: Optuna proposes instance parameters, the sweep's container runs measure them on
Dask, and the study lives in a journal file beside the trials' Parquet file."""
