"""Results stream to the file while the run goes: the same rows as the DataFrame, chunk by
chunk; a diverged or interrupted run leaves a valid file with every row so far; peak memory
does not grow with the run length."""
import _thread
import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pandas as pd
import pytest

from psmc_cosim.cosim import master, scenarios
from psmc_cosim.errors import DivergenceError, RunInterrupted
from psmc_cosim.cosim.results import read_result

SINE = scenarios.get("sine")


@pytest.fixture(autouse=True)
def _use_session_fmus(fmu_dir, monkeypatch):
    monkeypatch.setattr("psmc_cosim.building.build.DEFAULT_BUILD_DIR", fmu_dir)


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
@pytest.mark.parametrize("record_every", [1, 3])
def test_file_holds_exactly_the_rows_of_the_frame_across_chunks(tmp_path, monkeypatch, suffix, record_every):
    monkeypatch.setattr(master, "CHUNK_ROWS", 7)  # many chunk boundaries, a ragged last chunk
    system = SINE.system({"controller.k": 1.0})
    frame = master.simulate(system, stop=0.002, step=1e-5, record_every=record_every)
    path = tmp_path / f"run{suffix}"
    rows = master.simulate_to_file(system, path, stop=0.002, step=1e-5, record_every=record_every)
    streamed = read_result(path)
    assert rows == len(frame) == len(streamed)
    assert list(streamed.columns) == list(frame.columns)
    np.testing.assert_array_equal(streamed.index.to_numpy(), frame.index.to_numpy())
    np.testing.assert_array_equal(streamed.to_numpy(), frame.to_numpy())  # %.17g reads back exactly


def test_diverged_run_keeps_every_row_computed(tmp_path, monkeypatch):
    monkeypatch.setattr(master, "CHUNK_ROWS", 1000)
    system = SINE.system({"controller.surface": "literal"})
    with pytest.raises(DivergenceError) as api:
        master.simulate(system, stop=2.0, step=1e-5)
    path = tmp_path / "literal.csv"
    with pytest.raises(DivergenceError) as streamed:
        master.simulate_to_file(system, path, stop=2.0, step=1e-5)
    assert streamed.value.rows == len(api.value.result) > 1000
    on_disk = read_result(path)
    pd.testing.assert_frame_equal(on_disk, api.value.result, check_exact=True)


@pytest.fixture
def sigint_handled():
    """Python's own SIGINT handler for the test: a shell that starts pytest in the background (``&``)
    starts it with SIGINT ignored, and then neither Ctrl-C nor interrupt_main raises."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def test_keyboard_interrupt_in_the_api_returns_what_ran(sigint_handled):
    timer = threading.Timer(1.0, _thread.interrupt_main)
    timer.start()
    try:
        with pytest.raises(RunInterrupted) as stopped:
            master.simulate(SINE.system(), stop=60.0, step=1e-5, record_every=100)
    finally:
        timer.cancel()
    frame = stopped.value.result
    assert 0 < len(frame) < 60.0 / 1e-3
    np.testing.assert_allclose(np.diff(frame.index.to_numpy()), 1e-3, rtol=1e-9)
    assert frame.index[-1] <= stopped.value.time


def _start(args, tmp_path, fmu_dir):
    # SIGINT back to its default in the child: pytest run in the background inherits it ignored
    return subprocess.Popen([sys.executable, "-m", "psmc_cosim.cli", *args], cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=os.environ | {"PSMC_BUILD_DIR": str(fmu_dir)},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _wait_for_rows(path, proc, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if path.exists() and path.stat().st_size > 200_000:
            return
        time.sleep(0.1)
    raise AssertionError(f"no rows appeared in {path}: {proc.communicate()}")


@pytest.mark.parametrize("sig,suffix", [(signal.SIGINT, ".csv"), (signal.SIGTERM, ".csv"), (signal.SIGTERM, ".parquet")])
def test_signal_leaves_a_valid_file_and_exit_130(tmp_path, fmu_dir, sig, suffix):
    out = tmp_path / f"long{suffix}"
    proc = _start(["simulate", "sine", "--step", "1e-5", "--stop", "100", "--out", out.name], tmp_path, fmu_dir)
    if suffix == ".csv":
        _wait_for_rows(out, proc)
    else:
        time.sleep(6.0)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    # a 100 s run at 1e-5 s may take GBs: psmc simulate warns first (one line), then the interruption's one line
    warning, err = err.split("\n", 1)
    assert warning.startswith("psmc: warning:") and "--record-every" in warning, warning
    assert err.startswith("psmc: interrupted") and "rows computed so far" in err and err.count("\n") == 1, err
    frame = read_result(out)
    kept = int(err.split("; ")[-1].split()[0])
    assert len(frame) == kept > 0
    assert np.isfinite(frame.to_numpy()).all()
    np.testing.assert_allclose(np.diff(frame.index.to_numpy()), 1e-5, rtol=1e-6)


# VmHWM: this process's own peak resident set (ru_maxrss would carry over pytest's peak through exec).
_PEAK = """
import sys
from psmc_cosim.cli import main
code = main(sys.argv[1:])
print(next(line.split()[1] for line in open("/proc/self/status") if line.startswith("VmHWM:")))
sys.exit(code)
"""


def _peak_rss_mb(tmp_path, fmu_dir, stop):
    proc = subprocess.run([sys.executable, "-c", _PEAK, "simulate", "sine", "--step", "1e-5", "--stop", str(stop),
                           "--out", f"run{stop}.csv"], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          env=os.environ | {"PSMC_BUILD_DIR": str(fmu_dir)})
    assert proc.returncode == 0, proc.stderr
    return int(proc.stdout.split()[-1]) / 1024


def test_peak_memory_does_not_grow_with_the_run(tmp_path, fmu_dir):
    short, long = _peak_rss_mb(tmp_path, fmu_dir, 0.1), _peak_rss_mb(tmp_path, fmu_dir, 1.0)  # 1e4 and 1e5 rows
    print(json.dumps({"peak_rss_mb_0.1s": round(short, 1), "peak_rss_mb_1s": round(long, 1)}))
    assert long - short < 10, (short, long)
