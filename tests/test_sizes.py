"""Sizes of psmc sweep (psmc_cosim/sweep/sizes.py, spec.Runs): what is too big is refused at
once with exit 2 naming the count, the limit and the option; runs are made when asked for,
with the same numbers as drawing them all at once; a sweep of 10**6 short runs starts at once
and stays flat in memory."""
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from psmc_cosim.cli import main
from psmc_cosim.errors import ParameterError, RunInterrupted
from psmc_cosim.sweep import execute, sizes, spec, store

KEYS = ("controller.c1", "controller.c2", "controller.k", "controller.lambda", "controller.P", "controller.D")
GRID_6X20 = 'scenario = "sine"\nstop = 0.1\n[grid]\n' + "\n".join(
    f'"{k}" = [{", ".join(str(100.0 + i) for i in range(20))}]' for k in KEYS) + "\n"
TINY = ('scenario = "sine"\nstop = 1e-4\nmetrics = ["max_e1"]\n[monte_carlo]\ndraws = {draws}\nseed = {seed}\n'
        '"plant.d_amp" = {{uniform = [0.0, 1.0]}}\n')


def write(folder, text, name="sweep.toml"):
    path = Path(folder) / name
    path.write_text(text, encoding="utf-8")
    return path


def rss_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


def _limit_memory():  # in the child: 4 GB of address space, so that a regression fails, not the machine
    resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))


# ---------------------------------------------------------------- refusals
def test_64_million_runs_refused_at_once_in_flat_memory(tmp_path):
    """6 parameters x 20 values: exit 2 naming the count, the limit and --max-runs, within
    seconds and a few hundred MB (it used to grow to 15 GB in 60 s)."""
    out = tmp_path / "r.parquet"
    cmd = ["/usr/bin/time", "-f", "maxrss %M", sys.executable, "-m", "psmc_cosim.cli", "sweep",
           str(write(tmp_path, GRID_6X20)), "--out", str(out), "--no-progress"]
    t0 = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, preexec_fn=_limit_memory)
    elapsed = time.monotonic() - t0
    error, rss = proc.stderr.strip().splitlines()[0], proc.stderr.strip().splitlines()[-1]
    assert proc.returncode == 2 and "6.4e+07 runs" in error and "limit 1000000" in error and "--max-runs" in error
    assert int(rss.split()[1]) < 400_000 and elapsed < 30 and not out.exists()


def test_a_run_of_1e12_seconds_is_refused(tmp_path, capsys):
    path = write(tmp_path, 'scenario = "sine"\nstop = 1e12\n[grid]\n"controller.k" = [1.0]\n')
    assert main(["sweep", str(path), "--out", str(tmp_path / "r.parquet"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "a run of 1e+17 communication steps" in err and "limit 1e+09" in err and err.count("\n") == 1


def test_1e8_draws_refused_at_once(tmp_path, capsys):
    path = write(tmp_path, TINY.format(draws=10**8, seed=1))
    t0 = time.monotonic()
    assert main(["sweep", str(path), "--out", str(tmp_path / "r.parquet"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "1e+08 runs" in err and "--max-runs" in err and time.monotonic() - t0 < 10


def test_options_raise_and_lower_the_limits(tmp_path, capsys):
    path, out = write(tmp_path, TINY.format(draws=10**8, seed=1)), str(tmp_path / "r.parquet")
    assert main(["sweep", str(path), "--out", out, "--max-runs", "1e9", "--max-steps", "1e8", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "1e+09 communication steps in all, more than the limit 1e+08; --max-steps raises it" in err
    small = write(tmp_path, TINY.format(draws=8, seed=1), "small.toml")
    assert main(["sweep", str(small), "--out", out, "--max-runs", "7", "--no-progress"]) == 2
    assert "8 runs, more than the limit 7; --max-runs raises it" in capsys.readouterr().err
    assert main(["sweep", str(small), "--out", out, "--max-steps", "79", "--no-progress"]) == 2
    assert "80 communication steps in all, more than the limit 79" in capsys.readouterr().err
    for option in ("--max-runs", "--max-steps"):
        assert main(["sweep", str(small), "--out", out, option, "0.5", "--no-progress"]) == 2
        assert f"{option} must be a whole number >= 1" in capsys.readouterr().err


@pytest.mark.parametrize("n_runs,steps,total,ok", [
    (10**6, 10, None, True), (10**6 + 1, 10, None, False),
    (1, 10**9, None, True), (1, 10**9 + 1, None, False),
    (100, 10**9, 10**11, True), (101, 10**9, None, False),
])
def test_check_refuses_exactly_beyond_each_limit(n_runs, steps, total, ok):
    if ok:
        size = sizes.check(n_runs, steps, total)
        assert size == sizes.Size(n_runs, steps, n_runs * steps if total is None else total)
    else:
        with pytest.raises(ParameterError, match="more than the limit"):
            sizes.check(n_runs, steps, total)


def test_check_names_the_callers_options_and_none_is_no_limit():
    with pytest.raises(ParameterError, match=r"tune: 31 runs, more than the limit 30; --trials"):
        sizes.check(31, 10, max_runs=30, runs_option="--trials", what="tune")
    assert sizes.check(10**7, 1, max_runs=None, max_steps=None).n_runs == 10**7


def test_estimate_is_steps_and_runs_at_the_measured_speed_over_workers():
    t = sizes.estimate(2 * 10**6, 100, workers=2)
    assert t == pytest.approx((2e6 * sizes.US_PER_STEP * 1e-6 + 100 * sizes.S_PER_RUN) / 2)
    line = sizes.describe(sizes.Size(100, 20000, 2 * 10**6), workers=2)
    assert line.startswith("psmc sweep: 100 runs, 2e+06 steps: about ") and "on 2 workers" in line


def test_the_estimate_is_announced_before_the_runs(tmp_path, fmu_dir):
    lines, rows = [], []
    path = write(tmp_path, TINY.format(draws=3, seed=1))
    execute.run(path, inline=True, fmu_dir=fmu_dir, announce=lines.append, on_row=lambda r: rows.append(len(lines)))
    expected = sizes.describe(sizes.Size(3, 10, 30), 1)
    assert lines == [expected] and rows == [1, 1, 1]


# ---------------------------------------------------------------- runs made when asked for
def test_runs_are_the_numbers_of_drawing_them_all_at_once(tmp_path):
    """Grid point major (the last key fastest), draw minor; draws = rows of one
    default_rng(seed).random((n, k)) matrix, across the blocks of spec.Draws."""
    n = spec.Draws.BLOCK + 904
    text = ('scenario = "sine"\nstop = 0.1\n[grid]\n"controller.c2" = [100.0, 200.0, 300.0]\nstep = [1e-5, 2e-5]\n'
            f'[monte_carlo]\ndraws = {n}\nseed = 7\n"plant.m0" = {{scale = [0.7, 1.3]}}\n'
            '"plant.d_amp" = {uniform = [0.0, 2.0]}\n')
    sweep = spec.load(write(tmp_path, text))
    m0 = sweep.system.get("plant.m0")
    u = np.random.default_rng(7).random((n, 2))
    draws = np.asarray([0.7 * m0, 0.0]) + u * (np.asarray([1.3 * m0, 2.0]) - np.asarray([0.7 * m0, 0.0]))
    assert len(sweep.runs) == 6 * n
    for i in (0, 1, n - 1, n, spec.Draws.BLOCK, 4 * n + spec.Draws.BLOCK + 3, 6 * n - 1):
        point, d = divmod(i, n)
        expected = {"controller.c2": (100.0, 200.0, 300.0)[point // 2], "step": (1e-5, 2e-5)[point % 2],
                    "plant.m0": draws[d, 0], "plant.d_amp": draws[d, 1]}
        assert sweep.runs[i] == expected and sweep.runs[i - 6 * n] == expected
    assert list(sweep.runs)[n:n + 5] == sweep.runs[n:n + 5]
    assert spec.step_counts(sweep) == {1e-5: 3 * n, 2e-5: 3 * n}
    with pytest.raises(IndexError):
        sweep.runs[6 * n]


def test_a_million_runs_load_at_once_and_the_digest_follows_the_axes(tmp_path):
    rss0, t0 = rss_mb(), time.monotonic()
    a = spec.load(write(tmp_path, TINY.format(draws=10**6, seed=1)))
    assert time.monotonic() - t0 < 5 and rss_mb() - rss0 < 50 and len(a.runs) == 10**6
    b = spec.load(write(tmp_path, TINY.format(draws=10**6, seed=1), "b.toml"))
    c = spec.load(write(tmp_path, TINY.format(draws=10**6, seed=2), "c.toml"))
    d = spec.load(write(tmp_path, TINY.format(draws=10**6 - 1, seed=1), "d.toml"))
    assert a.digest == b.digest and len({a.digest, c.digest, d.digest}) == 3


@pytest.mark.parametrize("table,message", [
    ('[monte_carlo]\ndraws = 4\n"controller.D" = {uniform = [0.0, 1.0]}', "controller.D = 0.0 is out of range"),
    ('[monte_carlo]\ndraws = 4\n"controller.D" = {scale = [-1.0, 1.0]}', "controller.D = -1.0 is out of range"),
    ('[monte_carlo]\ndraws = 4\n"plant.n_sub" = {uniform = [1.0, 3.0]}', "plant.n_sub must be an integer"),
    ('[monte_carlo]\ndraws = 4\nstep = {uniform = [1e-5, 2e-5]}', "can be varied on the [grid], not drawn"),
    ('[grid]\n"controller.D" = [1.0, 2.0, -3.0]', "controller.D = -3.0 is out of range"),
    ('[grid]\nstep = [1e-5, 0.5]', "grid.step: must be <= stop"),
])
def test_every_axis_is_checked_before_any_run(tmp_path, capsys, table, message):
    """Per axis: a Monte Carlo range is refused when an end is outside the declaration, even
    though no draw is likely to hit that end."""
    path = write(tmp_path, f'scenario = "sine"\nstop = 0.1\n{table}\n')
    assert main(["sweep", str(path), "--out", str(tmp_path / "r.parquet"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


# ---------------------------------------------------------------- a million short runs
def test_a_million_short_runs_start_at_once_flat_in_memory_and_resume(tmp_path, fmu_dir, monkeypatch):
    """In this process (inline), rows to Parquet: the first row within seconds, RSS the same
    after 3000 and after 40000 rows (37000 rows kept in memory would be 18 MB) (a row group every 1000 rows here, so that the rows
    buffered for the next group do not blur it); interrupted, then --resume goes on from
    where it stopped."""
    monkeypatch.setattr(store, "FLUSH_ROWS", 1000)
    path, out = write(tmp_path, TINY.format(draws=10**6, seed=1)), tmp_path / "rows.parquet"
    rss0, t0, seen, marks = rss_mb(), time.monotonic(), set(), {}

    def on_row(row):
        seen.add(row["run"])
        n = len(seen)
        if n == 1:
            marks["first_s"], marks["rss_first"] = time.monotonic() - t0, rss_mb()
        if n in (3000, 40000):
            marks[n] = rss_mb()
        if n == 40000:
            raise KeyboardInterrupt

    with pytest.raises(RunInterrupted, match="40000 of 1000000 runs finished"):
        execute.run(path, out=out, inline=True, fmu_dir=fmu_dir, on_row=on_row)
    assert marks["first_s"] < 10 and marks["rss_first"] - rss0 < 100
    assert marks[40000] - marks[3000] < 8 and seen == set(range(40000))
    more = []

    def stop_after_100(row):
        more.append(row["run"])
        if len(more) == 100:
            raise KeyboardInterrupt

    with pytest.raises(RunInterrupted, match="40100 of 1000000"):
        execute.run(path, out=out, resume=True, inline=True, fmu_dir=fmu_dir, on_row=stop_after_100)
    assert more == list(range(40000, 40100)) and sorted(execute.read(out)["run"]) == list(range(40100))


def test_a_million_runs_on_a_cluster_keep_a_bounded_window_of_tasks(tmp_path, fmu_dir):
    """On a local cluster of one worker: rows arrive within seconds of the cluster's start,
    and the scheduler never holds more than IN_FLIGHT tasks a worker thread (plus the
    broadcast loop and runs)."""
    from distributed import get_client

    path, peak, t0 = write(tmp_path, TINY.format(draws=10**6, seed=1)), [0], time.monotonic()
    first = []

    def on_row(row):
        if not first:
            first.append(time.monotonic() - t0)
        peak[0] = max(peak[0], len(get_client().cluster.scheduler.tasks))
        if row["run"] >= 3000:
            raise KeyboardInterrupt

    with pytest.raises(RunInterrupted):
        execute.run(path, out=tmp_path / "rows.parquet", workers=1, fmu_dir=fmu_dir, on_row=on_row)
    assert first[0] < 30 and 2 <= peak[0] <= execute.IN_FLIGHT + 2
