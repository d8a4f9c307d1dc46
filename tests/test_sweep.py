"""psmc sweep: the spec, a run at C speed against the Python master, Parquet rows, --resume,
and real Dask clusters (a `dask scheduler` with two `dask worker` processes on 127.0.0.1,
one of them killed in the middle of a sweep)."""
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from psmc_cosim.analysis import metrics
from psmc_cosim.cli import main
from psmc_cosim.errors import ParameterError, RunInterrupted
from psmc_cosim.cosim.master import simulate
from psmc_cosim.sweep import execute, runner, spec

TIMING = ["step_us", "seconds"]  # the only columns that differ between two runs of a sweep
SPEC = """
scenario = "sine"
stop = {stop}
metrics = ["max_e1", "sup_s", "reaching_time", "chattering_u", "chattering_q", "chattering_p"]
[monitor]
t0 = 0.05
[grid]
"controller.c2" = [100.0, 200.0]
"controller.k" = [1.0, 1e5]
[monte_carlo]
draws = {draws}
seed = 3
"plant.m0" = {{scale = [0.7, 1.3]}}
"plant.d_amp" = {{uniform = [0.0, 2.0]}}
"""


def write_spec(folder, text=None, stop=0.2, draws=2, name="sweep.toml"):
    path = Path(folder) / name
    path.write_text(text if text is not None else SPEC.format(stop=stop, draws=draws), encoding="utf-8")
    return path


def values(df):
    return df.drop(columns=TIMING)


# ---------------------------------------------------------------- the spec
def test_spec_expands_grid_times_draws_reproducibly(tmp_path):
    a, b = spec.load(write_spec(tmp_path)), spec.load(write_spec(tmp_path))
    assert len(a.runs) == 2 * 2 * 2 and a.runs == b.runs and a.digest == b.digest
    assert a.varied == ("controller.c2", "controller.k", "plant.m0", "plant.d_amp")
    nominal = a.system.get("plant.m0")
    assert all(0.7 * nominal <= r["plant.m0"] <= 1.3 * nominal and 0 <= r["plant.d_amp"] <= 2 for r in a.runs)
    assert {(r["controller.c2"], r["controller.k"]) for r in a.runs} == {(100, 1), (100, 1e5), (200, 1), (200, 1e5)}
    c = spec.load(write_spec(tmp_path, SPEC.format(stop=0.2, draws=2).replace("seed = 3", "seed = 4")))
    assert c.runs != a.runs and c.digest != a.digest


BAD_SPECS = [
    ('"nosuch.k" = [1.0]', "unknown instance 'nosuch'"),
    ('"controller.nosuch" = [1.0]', "has no variable 'nosuch'"),
    ('"controller.k" = []', "grid.controller.k: must be a non-empty list"),
    ('"controller.D" = [-1.0]', "controller.D"),
    ('"controller.u" = [1.0]', "is not a parameter"),
]


@pytest.mark.parametrize("grid_line,message", BAD_SPECS)
def test_bad_grid_exits_2_naming_the_problem(tmp_path, capsys, grid_line, message):
    path = write_spec(tmp_path, f'scenario = "sine"\nstop = 0.1\n[grid]\n{grid_line}\n')
    out = tmp_path / "rows.parquet"
    assert main(["sweep", str(path), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and not out.exists()


@pytest.mark.parametrize("draws,message", [("-1", "monte_carlo.draws: must be a whole number >= 0"),
                                           ("1.5", "monte_carlo.draws: must be a whole number >= 0"),
                                           ("0", "needs draws >= 1")])
def test_bad_draw_count_exits_2(tmp_path, capsys, draws, message):
    path = write_spec(tmp_path, SPEC.format(stop=0.1, draws=draws))
    assert main(["sweep", str(path), "--out", str(tmp_path / "r.parquet"), "--no-progress"]) == 2
    assert message in capsys.readouterr().err


def test_draw_outside_the_declared_range_exits_2(tmp_path, capsys):
    text = SPEC.format(stop=0.1, draws=3).replace("scale = [0.7, 1.3]", "uniform = [-1.0, 1.0]")
    assert main(["sweep", str(write_spec(tmp_path, text)), "--out", str(tmp_path / "r.parquet")]) == 2
    assert "plant.m0" in capsys.readouterr().err


@pytest.mark.parametrize("args,message", [
    (["--workers", "0"], "--workers must be a whole number >= 1"),
    (["--workers", "two"], "--workers must be a whole number >= 1"),
    (["--scheduler", "tcp://127.0.0.1:9"], "--scheduler: cannot reach a Dask scheduler"),
    (["--html", "/proc/version/x.html"], "--html"),
])
def test_bad_options_exit_2_before_any_run(tmp_path, capsys, args, message):
    out = tmp_path / "r.parquet"
    t0 = time.monotonic()
    assert main(["sweep", str(write_spec(tmp_path)), "--out", str(out), "--no-progress", *args]) == 2
    assert message in capsys.readouterr().err and not out.exists()
    assert time.monotonic() - t0 < 30


def test_unwritable_out_exits_2(tmp_path, capsys):
    assert main(["sweep", str(write_spec(tmp_path)), "--out", "/proc/version/r.parquet"]) == 2
    assert "--out" in capsys.readouterr().err


# ---------------------------------------------------------------- one run at C speed
def test_sweep_run_equals_metrics_of_the_master_trajectory(tmp_path, fmu_dir):
    """The fast path (container + Monitor, no Python per step) against metrics.py on the Python
    master's recorded trajectory of the same parameters."""
    sweep = spec.load(write_spec(tmp_path, stop=0.3, draws=1))
    params = sweep.runs[1]
    row = runner.run(runner.build_loop(sweep, sweep.step, fmu_dir), 1, params)
    system = sweep.system.with_parameters(**params)
    df = simulate(system, stop=sweep.stop, step=sweep.step, fmu_dir=fmu_dir)
    t, s = df.index.to_numpy(), df["controller.s"].to_numpy()
    tr = metrics.reaching_time(t, s)
    expected = {"max_e1": metrics.max_tracking_error(t, df["controller.e1"], 0 * t, 0.05),
                "reaching_time": tr, "sup_s": metrics.sup_after(t, s, tr),
                **{f"chattering_{x}": metrics.chattering_index(t, df[c]) for x, c in
                   (("u", "controller.u"), ("q", "plant.q"), ("p", "controller.p"))}}
    for name, value in expected.items():
        rtol = 1e-9 if name.startswith("chattering") else 1e-12
        assert row[name] == pytest.approx(value, rel=rtol, abs=0), name
    assert row["diverged"] is False and row["reason"] == ""


def test_diverged_runs_are_rows_with_their_reason(tmp_path, fmu_dir):
    text = ('scenario = "sine"\nstop = 1.0\nmetrics = ["max_e1"]\n[monitor]\nq_limit = 0.1\n'
            '[grid]\n"controller.c1" = [10000.0, -10000.0]\n')
    df = execute.run(write_spec(tmp_path, text), inline=True, fmu_dir=fmu_dir)
    ok, bad = df.iloc[0], df.iloc[1]
    assert not ok["diverged"] and ok["reason"] == "" and ok["max_e1"] < 1e-3
    assert bad["diverged"] and bad["reason"].startswith("diverged: |plant.q| > 0.1 m at t = ")
    assert float(bad["reason"].rsplit("t = ", 1)[1].split()[0]) < 1.0


# ---------------------------------------------------------------- Parquet rows and --resume
def test_interrupted_sweep_keeps_its_rows_and_resume_runs_only_the_rest(tmp_path, fmu_dir):
    path, out = write_spec(tmp_path), tmp_path / "rows.parquet"
    full = execute.run(path, inline=True, fmu_dir=fmu_dir)

    seen = []

    def stop_after_three(row):
        seen.append(row["run"])
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(RunInterrupted, match="3 of 8 runs finished"):
        execute.run(path, out=out, inline=True, fmu_dir=fmu_dir, on_row=stop_after_three)
    assert sorted(execute.read(out)["run"]) == [0, 1, 2]
    ran = []
    resumed = execute.run(path, out=out, resume=True, inline=True, fmu_dir=fmu_dir, on_row=lambda r: ran.append(r["run"]))
    assert sorted(ran) == [3, 4, 5, 6, 7]
    pd.testing.assert_frame_equal(values(execute.read(out)), values(full))
    pd.testing.assert_frame_equal(values(resumed), values(full))


def test_resume_refuses_another_sweeps_file(tmp_path, fmu_dir, capsys):
    out = tmp_path / "rows.parquet"
    execute.run(write_spec(tmp_path, stop=0.1, draws=1), out=out, inline=True, fmu_dir=fmu_dir)
    other = write_spec(tmp_path, stop=0.1, draws=2, name="other.toml")
    assert main(["sweep", str(other), "--out", str(out), "--resume", "--no-progress"]) == 2
    assert "holds the rows of another sweep" in capsys.readouterr().err


# ---------------------------------------------------------------- Dask
def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask(*args):
    exe = Path(sys.executable).with_name("dask")
    cmd = [str(exe)] if exe.exists() else [shutil.which("dask") or "dask"]
    return subprocess.Popen(cmd + list(args), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "OMP_NUM_THREADS": "1"})


@pytest.fixture
def cluster():
    """A real `dask scheduler` and two `dask worker` processes (no nanny: a killed worker stays
    dead) on 127.0.0.1; yields (address, [worker processes])."""
    from distributed import Client

    address = f"tcp://127.0.0.1:{_free_port()}"
    procs = [_dask("scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1],
                   "--no-dashboard")]
    workers = [_dask("worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard", "--host", "127.0.0.1")
               for _ in range(2)]
    procs += workers
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                with Client(address, timeout="2s") as client:
                    client.wait_for_workers(2, timeout=max(1, deadline - time.monotonic()))
                break
            except (OSError, TimeoutError):
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        yield address, workers
    finally:
        for p in procs[::-1]:
            p.send_signal(signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def test_dask_cluster_rows_equal_the_in_process_rows(tmp_path, fmu_dir, cluster):
    from distributed import Client

    address, _ = cluster
    path, out = write_spec(tmp_path), tmp_path / "rows.parquet"
    inline = execute.run(path, inline=True, fmu_dir=fmu_dir)
    distributed = execute.run(path, out=out, scheduler=address, fmu_dir=fmu_dir)
    pd.testing.assert_frame_equal(values(distributed), values(inline))
    pd.testing.assert_frame_equal(values(execute.read(out)), values(inline))
    with Client(address) as client:  # each worker instantiated the one container once
        cached = client.run(runner.cached_loops)
    assert len(cached) == 2 and all(len(v) <= 1 for v in cached.values())
    assert sum(len(v) for v in cached.values()) >= 1


def test_killed_worker_the_sweep_still_finishes_every_row(tmp_path, fmu_dir, cluster):
    address, workers = cluster
    path = write_spec(tmp_path, stop=0.6, draws=3)   # 12 runs of 0.6 s
    inline = execute.run(path, inline=True, fmu_dir=fmu_dir)
    killed = []

    def kill_one(row):
        if not killed:
            workers[0].kill()
            killed.append(row["run"])

    rows = execute.run(path, out=tmp_path / "rows.parquet", scheduler=address, fmu_dir=fmu_dir, on_row=kill_one)
    assert killed and workers[0].wait(timeout=10) != 0
    assert sorted(rows["run"]) == list(range(12)) and not rows["diverged"].any()
    pd.testing.assert_frame_equal(values(rows), values(inline))


def test_cli_sweep_local_cluster_writes_rows_and_heatmaps(tmp_path, capsys):
    out, page = tmp_path / "rows.parquet", tmp_path / "sweep.html"
    example = Path(__file__).resolve().parents[1] / "examples" / "sweep.toml"
    assert main(["sweep", str(example), "--out", str(out), "--workers", "2", "--html", str(page),
                 "--no-progress"]) == 0
    rows = execute.read(out)
    assert len(rows) >= 4 and list(rows["run"]) == list(range(len(rows))) and not rows["diverged"].any()
    assert np.all(np.isfinite(rows["max_e1"])) and math.isfinite(rows["chattering_u"].max())
    html = page.read_text()
    assert html.count("<svg") == 2 * len(spec.load(example).metrics) and 'id="metric-max_e1"' in html
    assert f"{len(rows)} runs" in capsys.readouterr().out


def test_api_rejects_bad_workers_and_missing_spec(tmp_path):
    with pytest.raises(ParameterError, match="--workers"):
        execute.run(write_spec(tmp_path), workers=-2)
    with pytest.raises(ParameterError, match="cannot read the sweep spec"):
        spec.load(tmp_path / "missing.toml")


def test_sweep_of_a_plant_spec(tmp_path, fmu_dir):
    """`plant = ...` sweeps a plant of class (1) from its spec: its own Plant and PSMC FMUs."""
    plants = Path(__file__).resolve().parents[1] / "examples" / "plants"
    text = (f'scenario = "sine"\nplant = "{plants / "maglev.toml"}"\nstop = 0.2\nmetrics = ["max_error", "sup_s"]\n'
            '[grid]\n"controller.k" = [1.0, 1e5]\n')
    sweep = spec.load(write_spec(tmp_path, text))
    assert sweep.system.instances["plant"].endswith("Plant") and sweep.system.instances["plant"] != "Plant"
    rows = execute.run(sweep, inline=True, fmu_dir=fmu_dir)
    assert list(rows["run"]) == [0, 1] and not rows["diverged"].any()
    assert rows["sup_s"][1] > 100 * rows["sup_s"][0]  # the switching gain shows in sup |s|


def test_sweep_killed_outright_resumes_from_its_journal(tmp_path, fmu_dir):
    """SIGKILL leaves no Parquet footer: the rows written so far are in RESULTS.parquet.journal,
    and --resume takes them and runs only the rest."""
    path, out = write_spec(tmp_path, stop=2.0, draws=2), tmp_path / "rows.parquet"
    journal = out.with_name(out.name + ".journal")
    env = {**os.environ, "PSMC_BUILD_DIR": str(fmu_dir)}
    proc = subprocess.Popen([sys.executable, "-m", "psmc_cosim.cli", "sweep", str(path), "--out", str(out),
                             "--workers", "1", "--no-progress"], env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not journal.exists() or journal.read_text().count("\n") < 3):
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    kept = journal.read_text().count("\n") - 1
    assert 2 <= kept < 8 and not out.exists()
    ran = []
    rows = execute.run(path, out=out, resume=True, inline=True, fmu_dir=fmu_dir, on_row=lambda r: ran.append(r["run"]))
    assert len(ran) == 8 - kept and sorted(rows["run"]) == list(range(8)) and not journal.exists()
    pd.testing.assert_frame_equal(values(execute.read(out)), values(execute.run(path, inline=True, fmu_dir=fmu_dir)))
