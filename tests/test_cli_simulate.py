"""``psmc build`` and ``psmc simulate`` from the command line."""
import csv
import os
import subprocess
import zipfile

import numpy as np
import pytest

from psmc_cosim.cli import main
from psmc_cosim.cosim.results import read_result


@pytest.fixture(autouse=True)
def _use_session_fmus(fmu_dir, monkeypatch):
    monkeypatch.setattr("psmc_cosim.building.build.DEFAULT_BUILD_DIR", fmu_dir)


def test_build_writes_every_fmu(tmp_path, capsys):
    assert main(["build", "--out", str(tmp_path), "--fmi", "3"]) == 0
    for name in ("Reference", "Plant", "PSMC"):
        assert zipfile.is_zipfile(tmp_path / "fmi3" / f"{name}.fmu")
    assert not (tmp_path / "fmi2").exists()


def test_simulate_writes_cross_check_csv(tmp_path):
    out = tmp_path / "sine.csv"
    assert main(["simulate", "sine", "--step", "1e-5", "--stop", "0.01", "--fmi", "2", "--out", str(out)]) == 0
    with open(out) as f:
        header = f.readline().strip()
    assert header.startswith('"time","reference.q_d"')
    assert next(csv.reader([header])) [0] == "time"
    df = read_result(out)
    assert len(df) == 1001 and df.index[-1] == pytest.approx(0.01)
    assert "controller.u" in df and "plant.q" in df


def test_set_changes_the_run(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    main(["simulate", "sine", "--step", "1e-5", "--stop", "0.01", "--out", str(a)])
    main(["simulate", "sine", "--step", "1e-5", "--stop", "0.01", "--set", "controller.k=1", "--out", str(b)])
    assert not np.allclose(read_result(a)["controller.p"], read_result(b)["controller.p"])


def test_literal_surface_exits_3_and_keeps_what_ran(tmp_path, capsys):
    out = tmp_path / "lit.csv"
    code = main(["simulate", "sine", "--step", "1e-5", "--stop", "2", "--set", "controller.surface=literal",
                 "--record-every", "100", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 3
    assert "diverged at t =" in err and err.count("\n") == 1
    df = read_result(out)
    assert 0.1 < df.index[-1] < 2.0


def test_console_script_runs(tmp_path, fmu_dir):
    out = tmp_path / "s.csv"
    proc = subprocess.run(["psmc", "simulate", "gap", "--step", "1e-4", "--stop", "0.01", "--out", str(out)],
                          capture_output=True, text=True, env=os.environ | {"PSMC_BUILD_DIR": str(fmu_dir)})
    assert proc.returncode == 0, proc.stderr
    assert read_result(out).shape[0] == 101


def test_container_engine_writes_the_same_rows(tmp_path):
    a, b = tmp_path / "master.csv", tmp_path / "container.csv"
    common = ["simulate", "sine", "--step", "1e-5", "--stop", "0.01", "--record-every", "10"]
    assert main(common + ["--out", str(a)]) == 0
    assert main(common + ["--engine", "container", "--out", str(b)]) == 0
    ma, mb = read_result(a), read_result(b)
    assert list(ma.columns) == list(mb.columns) and len(ma) == len(mb) == 101
    np.testing.assert_allclose(mb.to_numpy(), ma.to_numpy(), rtol=1e-12, atol=0)


def test_container_engine_refuses_a_partial_output_interval(tmp_path, capsys):
    from psmc_cosim.cosim import scenarios
    from psmc_cosim.cosim.container import simulate_container
    from psmc_cosim.errors import ParameterError
    with pytest.raises(ParameterError, match="output_interval must be a whole number"):
        simulate_container(scenarios.get("sine").system(), 0.01, 1e-5, output_interval=1.5e-5)


@pytest.mark.parametrize("stop, every, suffix, warned", [(4.0, 1, ".csv", True), (4.0, 100, ".csv", False),
                                                        (0.01, 1, ".csv", False), (4.0, 1, ".parquet", False)])
def test_simulate_warns_before_writing_hundreds_of_megabytes(tmp_path, capsys, monkeypatch, stop, every, suffix, warned):
    """The paper's 4 s sine at h = 1e-5 records 400 001 rows; at 24 bytes a CSV value (8 in Parquet)
    and the loop's columns that is past 100 MB, so a warning names --record-every before the run."""
    from psmc_cosim.cosim import scenarios

    columns = len(scenarios.get("sine").system().outputs()) + 1
    rows = int(round(stop / 1e-5)) // every + 1
    size = rows * columns * (8 if suffix == ".parquet" else 24)
    assert (size > 100e6) == warned        # the expectation, worked out here
    monkeypatch.setattr("psmc_cosim.cosim.master.simulate_to_file", lambda *a, **k: 0)
    out = tmp_path / f"sine{suffix}"
    assert main(["simulate", "sine", "--step", "1e-5", "--stop", str(stop), "--record-every", str(every),
                 "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert ("--record-every" in err and f"{size / 1e6:.0f} MB" in err) == warned
