"""benchmarks/bench_ur5.py's tune table row (``tune_summary``) on hand-made trial tables: the best
feasible trial, and a row that says no trial was feasible (with the trials' reasons) instead of an
IndexError on an empty frame. No tune runs."""
import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from bench_ur5 import tune_summary  # noqa: E402


def trials(feasible, reasons, e1):
    return pd.DataFrame({"controller.c1": [100.0, 200.0, 300.0][:len(e1)], "controller.c2": [10.0, 20.0, 30.0][:len(e1)],
                         "sine.max_e1": e1, "feasible": feasible, "reason": reasons})


def test_the_best_feasible_trial_is_the_one_of_least_max_e1():
    rows = trials([True, False, True], ["", "rejected: reaching", ""], [2e-3, 1e-4, 1e-3])
    assert tune_summary(rows, 12.4) == [3, 1, "300", "30", "0.001", "12 s"]


def test_no_feasible_trial_is_a_row_with_the_reasons_by_kind():
    rows = trials([False, False, False], ["rejected: reaching: W_2 >= 1950 vs k = 951 FAILS", "diverged at t = 0.1 s",
                                          "rejected: reaching: W_2 >= 3438.9 vs k = 951 FAILS"], [float("nan")] * 3)
    assert tune_summary(rows, 3.0) == [3, 2, "-", "-", "no trial was feasible (2 × rejected: reaching; 1 × diverged at t = 0.1 s; "
                                       "the shortest: W_2 >= 1950 vs k = 951 FAILS)", "3 s"]


def test_a_long_reason_is_cut_at_200_characters():
    rows = trials([False], ["rejected: reaching: " + "x" * 250], [float("nan")])
    assert tune_summary(rows, 1.0)[4] == "no trial was feasible (1 × rejected: reaching; the shortest: " + "x" * 200 + "…)"
