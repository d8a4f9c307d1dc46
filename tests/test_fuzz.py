"""Fuzzing the FMUs with libFuzzer (tests/fuzz/): a short run of every target, the harnesses'
reach, and the fuzzer's findings replayed as plain FMI calls.

The short run builds all fourteen targets (seven FMUs, FMI 2 and 3) from the FMUs' shipped
sources/, replays tests/fuzz/regressions/ and runs each target a few thousand times on its
committed corpus. It is skipped when clang or its fuzzer runtime is missing, except on CI
(CI=true), where that fails.
"""
import math
import os
import re
import struct
import subprocess
from pathlib import Path

import pytest
from fmu_calls import fmi_calls

from fmi_headers import header_functions
from psmc_cosim.cosim.slave import FMUError, Slave

FUZZ = Path(__file__).parent / "fuzz"
RUNS = 2000
TARGETS = 14  # the seven FMUs of COMPONENTS, FMI 2 and 3
LAST_LINE = re.compile(r"fuzz: (\d+) targets, (\d+) executions, (\d+) crashes")


def _require_tools():
    proc = subprocess.run(["bash", str(FUZZ / "run.sh"), "--check"], capture_output=True, text=True)
    if proc.returncode == 0:
        return
    reason = proc.stderr.strip() or proc.stdout.strip()
    if os.environ.get("CI") == "true":
        pytest.fail(f"CI must fuzz: {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def fuzz_run(tmp_path_factory):
    _require_tools()
    build = tmp_path_factory.mktemp("fuzz")
    env = dict(os.environ, FUZZ_BUILD_DIR=str(build))
    env.pop("FUZZ_TARGETS", None)
    proc = subprocess.run(["bash", str(FUZZ / "run.sh"), str(RUNS)], capture_output=True, text=True, env=env,
                          cwd=tmp_path_factory.getbasetemp(), timeout=600)
    proc.build_dir = build  # the targets' binaries are in build/bin/<target>
    return proc


def test_every_target_runs_without_a_crash(fuzz_run):
    lines = fuzz_run.stdout.strip().splitlines()
    assert lines, fuzz_run.stderr
    match = LAST_LINE.fullmatch(lines[-1])
    assert match, lines[-1]
    targets, executions, crashes = map(int, match.groups())
    assert (targets, crashes) == (TARGETS, 0), fuzz_run.stderr[-4000:]
    assert executions >= TARGETS * RUNS
    assert fuzz_run.returncode == 0


def test_regression_inputs_are_replayed(fuzz_run):
    """Every committed crash input belongs to a target, and run.sh replayed them all."""
    names = {line.split(":")[1].strip() for line in fuzz_run.stdout.splitlines()[:-1]}
    folders = [p for p in (FUZZ / "regressions").iterdir() if p.is_dir()]
    assert folders and all(p.name in names and any(p.iterdir()) for p in folders)


def test_each_regression_input_runs_clean_on_its_target(fuzz_run):
    """Each committed crash input given to its target's binary (libFuzzer runs each file it is
    given once): every one is executed, and the target exits 0 without a sanitizer report, so
    each finding stays fixed."""
    for folder in (p for p in (FUZZ / "regressions").iterdir() if p.is_dir()):
        files = sorted(str(f) for f in folder.iterdir())
        proc = subprocess.run([str(fuzz_run.build_dir / "bin" / folder.name), *files], capture_output=True, text=True,
                              timeout=120)
        assert proc.returncode == 0 and "ERROR" not in proc.stderr, proc.stderr[-4000:]
        assert [f for f in files if f"Executed {f}" not in proc.stderr] == [], proc.stderr[-4000:]


@pytest.mark.parametrize("version", (2, 3))
def test_harness_calls_every_fmi_function(version):
    text = (FUZZ / f"fuzz_fmi{version}.c").read_text()
    missing = sorted(f for f in header_functions(version) if not re.search(rf"\b{f}\b", text))
    assert not missing


# ---- the fuzzer's findings as FMI calls ------------------------------------------------
# A serialized state that carries the right token but a corrupted value was accepted, and
# the FMU then converted a non-integral or huge double to int (undefined behaviour; with
# n_sub = 1e9 a doStep would also run a billion RK4 sub-steps).

@pytest.fixture
def plant_bytes(open_plant):
    """(slave, serialized bytes) of an instantiated Plant with n_sub = 777 and m0 = 3.25."""
    def make(version):
        f = fmi_calls(version)
        slave = open_plant(version, {"n_sub": 777, "m0": 3.25}, initialize=False)
        return slave, bytes(slave.call(f["ser"], slave.call(f["get"])))

    return make


def _replace_double(data, old, new):
    old_bytes = struct.pack("=d", old)
    assert data.count(old_bytes) == 1
    return data.replace(old_bytes, struct.pack("=d", new))


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("value", [math.nan, 1e300, -1e10, 777.5, math.inf])
def test_corrupted_integer_in_serialized_state_is_refused(plant_bytes, version, value):
    slave, data = plant_bytes(version)
    with pytest.raises(FMUError, match="'n_sub' = .* is not an int32|'n_sub' = .* is out of range"):
        slave.call(fmi_calls(version)["de"], _replace_double(data, 777.0, value))


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("value", [math.nan, -1.0, 0.0])
def test_corrupted_parameter_in_serialized_state_is_refused(plant_bytes, version, value):
    slave, data = plant_bytes(version)
    with pytest.raises(FMUError, match="'m0'"):
        slave.call(fmi_calls(version)["de"], _replace_double(data, 3.25, value))


@pytest.mark.parametrize("version", (2, 3))
def test_uncorrupted_state_still_deserializes(plant_bytes, version):
    slave, data = plant_bytes(version)
    slave.call(fmi_calls(version)["de"], data)


def test_fmi2_setup_experiment_refuses_a_non_finite_start(fmu_paths):
    """Refused at once: otherwise an FMU state taken in Instantiated would hold the NaN time."""
    slave = Slave(fmu_paths["Plant", 2], "plant", start=0.0)
    try:
        slave.call("reset")
        with pytest.raises(FMUError, match="startTime must be finite"):
            slave.call("setupExperiment", startTime=math.nan)
    finally:
        slave.free()


@pytest.mark.parametrize("version", (2, 3))
def test_a_step_past_the_largest_time_is_refused(fmu_paths, version):
    slave = Slave(fmu_paths["Reference", version], "ref", start=1e308)
    try:
        slave.initialize(start=1e308)
        slave.call("exitInitializationMode")
        with pytest.raises(FMUError, match="ends past the largest time"):
            slave.call("doStep", 1e308, 1e308)
    finally:
        slave.free()
