"""The sweep path on n-DOF loops: a decoupled 2-DOF plant spec equals its two scalar specs run
alone (metrics of every group and a trace, to 1e-14), a one-coordinate spec in vector form equals
the scalar spec bit for bit, parameters addressed per element and all at once, an index out of
range refused before any run, the per-coordinate columns and their aggregate, and the shipped
arm examples (a sweep and a tune whose best trial `psmc simulate` reproduces)."""
import math
import shlex
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from psmc_cosim.analysis import metrics as numpy_metrics
from psmc_cosim.cli import main
from psmc_cosim.errors import ParameterError
from psmc_cosim.sweep import columns, execute, runner, spec
from psmc_cosim.tune import execute as tune_execute, report, spec as tune_spec

ROOT = Path(__file__).resolve().parents[1]
PLANTS = ROOT / "tests" / "plants"
EXAMPLES = ROOT / "examples"
STOP = 0.3
# Every metric the Monitor keeps but the box's two scalars (a 2-DOF loop's first exit of the box
# is one number for both coordinates); the aggregates are checked separately.
COMPARED = tuple(m for m in spec.METRICS if m not in ("box_exit_time", "box_exit_signal"))


def write(folder, name, plant, grid, metrics=spec.METRICS, stop=STOP, extra=""):
    lines = [f'plant = "{plant}"', f"stop = {stop}", "step = 1e-5",
             "metrics = [" + ", ".join(f'"{m}"' for m in metrics) + "]", extra, "[monitor]", "t0 = 0.1", "[grid]"]
    lines += [f'"{k}" = [{", ".join(repr(float(v)) for v in values)}]' for k, values in grid.items()]
    path = Path(folder) / name
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def decoupled(tmp_path_factory, fmu_dir):
    """The rows of the decoupled 2-DOF spec over lambda (every element at once) x c2[2] (one
    element), and of each scalar spec over the same values."""
    folder = tmp_path_factory.mktemp("decoupled")
    both = write(folder, "both.toml", PLANTS / "decoupled2.toml",
                 {"controller.lambda": [1.0, 3.0], "controller.c2[2]": [40.0, 80.0]})
    x = write(folder, "x.toml", PLANTS / "decoupled_x.toml", {"controller.lambda": [1.0, 3.0]})
    y = write(folder, "y.toml", PLANTS / "decoupled_y.toml",
              {"controller.lambda": [1.0, 3.0], "controller.c2": [40.0, 80.0]})
    sweeps = {k: spec.load(p) for k, p in (("both", both), ("x", x), ("y", y))}
    rows = {k: execute.run(s, inline=True, fmu_dir=fmu_dir) for k, s in sweeps.items()}
    return sweeps, rows


def _close(a, b, tol=1e-14):
    return (math.isinf(a) and a == b) or abs(a - b) <= tol * max(1.0, abs(b))


def test_decoupled_2dof_metrics_equal_two_scalar_runs(decoupled):
    sweeps, rows = decoupled
    both, x, y = rows["both"], rows["x"], rows["y"]
    assert len(both) == 4 and not both["diverged"].any() and not x["diverged"].any() and not y["diverged"].any()
    for r in range(4):
        lam, c2y = both.loc[r, "controller.lambda"], both.loc[r, "controller.c2[2]"]
        rx = x[x["controller.lambda"] == lam].iloc[0]
        ry = y[(y["controller.lambda"] == lam) & (y["controller.c2"] == c2y)].iloc[0]
        for m in COMPARED:
            for i, scalar in ((1, rx), (2, ry)):
                got, want = float(both.loc[r, f"{m}[{i}]"]), float(scalar[m])
                assert _close(got, want), (m, i, r, got, want)
    # the runs differ where they should: the elbow's c2 reaches coordinate 2 only, lambda both
    assert both.loc[0, "sup_g[2]"] != both.loc[1, "sup_g[2]"] and both.loc[0, "sup_g[1]"] == both.loc[1, "sup_g[1]"]
    assert both.loc[0, "sup_s[1]"] != both.loc[2, "sup_s[1]"]


def test_aggregate_columns(decoupled):
    _, rows = decoupled
    both = rows["both"]
    for _, row in both.iterrows():
        assert row["max_e1"] == max(row["max_e1[1]"], row["max_e1[2]"])
        assert row["sup_s"] == max(row["sup_s[1]"], row["sup_s[2]"])
        assert row["min_q"] == min(row["min_q[1]"], row["min_q[2]"])
        assert row["max_q"] == max(row["max_q[1]"], row["max_q[2]"])
    assert "box_exit_time[1]" not in both.columns and "box_exit_signal" in both.columns
    # n = 1: exactly the metric names, no index
    assert list(rows["x"].columns[2:2 + len(spec.METRICS)]) == list(spec.METRICS)


def test_decoupled_2dof_trace_equals_two_scalar_traces(decoupled, fmu_dir):
    sweeps, _ = decoupled
    names = ("plant.q", "plant.qd", "controller.u", "controller.s", "controller.p")
    traces = {}
    for key in ("both", "x", "y"):
        s = sweeps[key]
        loop = runner.build_loop(s, s.step, fmu_dir)
        cols = [f"{c}[{j}]" for c in names for j in (1, 2)] if key == "both" else list(names)
        traces[key] = runner.trace(loop, s.runs[0], cols, 100)[0]
    both = traces["both"]
    assert len(both) == 301
    for j, key in ((1, "x"), (2, "y")):
        for c in names:
            a, b = both[f"{c}[{j}]"].to_numpy(), traces[key][c].to_numpy()
            assert np.all(np.abs(a - b) <= 1e-14 * np.maximum(1.0, np.abs(b))), (c, j)
            assert np.any(a != 0.0)


def test_one_coordinate_vector_spec_equals_the_scalar_spec_bit_for_bit(tmp_path, fmu_dir):
    vector = write(tmp_path, "v.toml", PLANTS / "pendulum_vector.toml", {"controller.c2": [10.0, 40.0]})
    scalar = write(tmp_path, "s.toml", PLANTS / "pendulum.toml", {"controller.c2": [10.0, 40.0]})
    a, b = (execute.run(spec.load(p), inline=True, fmu_dir=fmu_dir) for p in (vector, scalar))
    assert list(a.columns) == list(b.columns)
    for m in spec.METRICS:
        assert (a[m].to_numpy() == b[m].to_numpy()).all() or np.array_equal(a[m], b[m], equal_nan=True), m
    assert a["max_e1"].iloc[0] > 0 and a["max_e1"].iloc[0] != a["max_e1"].iloc[1]


@pytest.mark.parametrize("where", ["parameters", "grid", "monte_carlo"])
def test_index_out_of_range_exits_2_naming_the_key_before_any_run(tmp_path, capsys, where):
    entry = {"parameters": '[parameters]\n"controller.c1[3]" = 5e3',
             "grid": '[grid]\n"controller.c1[3]" = [5e3]',
             "monte_carlo": '[monte_carlo]\ndraws = 2\n"controller.c1[3]" = {uniform = [1e3, 2e3]}'}[where]
    text = f'plant = "{EXAMPLES / "plants" / "arm2.toml"}"\nstop = 0.1\n'
    if where != "grid":
        text += '[grid]\n"controller.k" = [1e5]\n'
    path = tmp_path / "bad.toml"
    path.write_text(text + entry + "\n", encoding="utf-8")
    with pytest.raises(ParameterError, match=r"controller\.c1\[3\].*allowed: c1\[1\] \.\. c1\[2\]"):
        spec.load(path)
    assert main(["sweep", str(path), "--out", str(tmp_path / "rows.parquet"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "controller.c1[3]" in err and "c1[1] .. c1[2]" in err and "Traceback" not in err
    assert not (tmp_path / "rows.parquet").exists()


def test_tune_search_index_out_of_range_exits_2(tmp_path, capsys):
    text = (EXAMPLES / "tune_arm2.toml").read_text(encoding="utf-8").replace('"controller.c2[2]"', '"controller.c2[3]"')
    text = text.replace('plant = "plants/arm2.toml"', f'plant = "{EXAMPLES / "plants" / "arm2.toml"}"')
    path = tmp_path / "t.toml"
    path.write_text(text, encoding="utf-8")
    assert main(["tune", str(path), "--out", str(tmp_path / "t.parquet"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "search.controller.c2[3]" in err and "c2[1] .. c2[2]" in err
    bad_metric = text.replace('metric = "peak_u[2]"', 'metric = "peak_u[3]"').replace('"controller.c2[3]"',
                                                                                       '"controller.c2[2]"')
    path.write_text(bad_metric, encoding="utf-8")
    with pytest.raises(ParameterError, match=r"constraints\[1\]\.metric: 'peak_u\[3\]'.*peak_u\[1\] \.\. peak_u\[2\]"):
        tune_spec.load(path)
    path.write_text(bad_metric.replace('metric = "peak_u[3]"', 'metric = "box_exit_time[1]"'), encoding="utf-8")
    with pytest.raises(ParameterError, match=r"box_exit_time is one number for every coordinate"):
        tune_spec.load(path)


def test_monte_carlo_scale_of_an_array_with_different_elements_is_refused(tmp_path):
    path = tmp_path / "mc.toml"
    path.write_text(f'plant = "{PLANTS / "decoupled2.toml"}"\nstop = 0.1\n[monte_carlo]\ndraws = 2\n'
                    '"controller.c1" = {scale = [0.5, 2.0]}\n', encoding="utf-8")
    with pytest.raises(ParameterError, match=r"controller\.c1 has elements \[10000\.0, 2500\.0\]"):
        spec.load(path)


def test_box_exit_signal_decoded_per_coordinate():
    assert columns.decode_box_exit_signal(0, 2) == (None, None)
    assert [columns.decode_box_exit_signal(c, 1) for c in (1, 2, 3)] == [("q", 1), ("qd", 1), ("u", 1)]
    assert [columns.decode_box_exit_signal(c, 2) for c in (4, 5, 6)] == [("q", 2), ("qd", 2), ("u", 2)]
    assert columns.box_exit_text(5, 2, ("shoulder", "elbow")) == "qd[elbow]" and columns.box_exit_text(2) == "qd"
    with pytest.raises(ValueError, match="outside 0 .. 6"):
        columns.decode_box_exit_signal(7, 2)


def test_aggregate_rules():
    assert columns.aggregate("box_exit_q", [-1.0, 0.5]) == 0.5 and columns.aggregate("s_exit_time", [-1, -1]) == -1
    assert columns.aggregate("fault_error", [0.1, -0.3]) == -0.3 and columns.aggregate("min_u", [2.0, -1.0]) == -1.0
    assert columns.aggregate("reaching_time", [0.1, math.inf]) == math.inf
    assert columns.expand(("max_e1", "box_exit_time"), 1) == ("max_e1", "box_exit_time")
    assert columns.expand(("max_e1", "box_exit_time"), 3) == ("max_e1[1]", "max_e1[2]", "max_e1[3]", "max_e1",
                                                              "box_exit_time")


def test_arm2_sweep_example_runs(fmu_dir, tmp_path):
    sweep = spec.load(EXAMPLES / "sweep_arm2.toml")
    assert sweep.varied == ("controller.c1", "controller.c2[1]", "controller.k[2]") and len(sweep.runs) == 8
    sweep.stop = 0.05
    sweep.runs = sweep.runs[:2]
    rows = execute.run(sweep, inline=True, fmu_dir=fmu_dir)
    assert not rows["diverged"].any()
    assert {"max_e1[1]", "max_e1[2]", "max_e1", "peak_u[2]"} <= set(rows.columns)
    assert (rows["max_e1"] == rows[["max_e1[1]", "max_e1[2]"]].max(axis=1)).all()


def _arm_measured(df, t0):
    """metrics.py on a `psmc simulate` trajectory of the arm, per joint."""
    t = df["time"].to_numpy()
    out = {}
    for i in (1, 2):
        out[f"max_e1[{i}]"] = numpy_metrics.max_tracking_error(t, df[f"controller.e1[{i}]"], 0 * t, t0)
        out[f"peak_u[{i}]"] = float(np.max(np.abs(df[f"controller.u[{i}]"])))
    out["max_e1"] = max(out["max_e1[1]"], out["max_e1[2]"])
    return out


def test_arm2_tune_best_trial_rerun_by_psmc_simulate(tmp_path, fmu_dir, monkeypatch):
    tune = tune_spec.load(EXAMPLES / "tune_arm2.toml")
    assert tune.keys == ("controller.c1[1]", "controller.c1[2]", "controller.c2[1]", "controller.c2[2]")
    assert [str(g) for g in tune.objectives] == ["minimize sine.max_e1"]
    tune = replace(tune, runs=(replace(tune.runs[0], stop=0.3),))
    rows, _ = tune_execute.run(tune, tmp_path / "trials.parquet", trials=3, inline=True, fmu_dir=fmu_dir)
    assert len(rows) == 3 and rows["feasible"].any()
    best = report.best(tune, rows)
    params = report.params_of(tune, best)
    assert len(set(params.values())) == 4          # four different per-joint gains
    words = shlex.split(report.command(tune, tune.runs[0], params))
    out = tmp_path / "sine.parquet"
    monkeypatch.chdir(tmp_path)
    assert main(words[1:-1] + [str(out)]) == 0
    measured = _arm_measured(pd.read_parquet(out), 0.25)
    for name, value in measured.items():
        assert best[f"sine.{name}"] == pytest.approx(value, rel=1e-9, abs=1e-15), name
