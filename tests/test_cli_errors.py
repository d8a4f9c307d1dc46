"""Bad input to every subcommand: exit 2 and one line naming the problem, before any work,
never a traceback; anything unexpected is one line ``internal error`` and exit 1."""
import subprocess
import sys
from pathlib import Path

import pytest

from psmc_cosim.cli import main


@pytest.fixture(autouse=True)
def _use_session_fmus(fmu_dir, monkeypatch):
    monkeypatch.setattr("psmc_cosim.building.build.DEFAULT_BUILD_DIR", fmu_dir)


def _cli(argv):
    try:
        return main(argv)
    except SystemExit as exc:  # argparse's own usage errors
        return exc.code


@pytest.fixture
def paths(tmp_path):
    """{name: path} for the table: a plain file, a path under it, and /proc."""
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    bad_limit = tmp_path / "bad_limit.toml"
    pendulum = (Path(__file__).resolve().parent / "plants" / "pendulum.toml").read_text()
    bad_limit.write_text(pendulum.replace("u_min = -20.0", "u_min = 30.0"))
    return {"FILE": str(a_file), "UNDER_FILE": str(a_file / "sub" / "x.csv"), "DIR": str(tmp_path / "out"),
            "EXISTING_DIR": str(tmp_path), "PROC": "/proc/psmc/x.csv", "CSV": str(tmp_path / "out" / "x.csv"),
            "MISSING_SPEC": str(tmp_path / "missing.toml"), "BAD_LIMIT_SPEC": str(bad_limit)}


SIM = ["simulate", "sine", "--step", "1e-5", "--stop", "0.01"]
CASES = [
    # build
    (["build"], "--out"),
    (["build", "--out", "UNDER_FILE"], "is a file, not a folder"),
    (["build", "--out", "PROC"], "cannot write in /proc"),
    (["build", "--out", "DIR", "--fmi", "4"], "invalid choice"),
    (["build", "--out", "DIR", "--platforms", "vax-vms"], "allowed: x86_64-linux"),
    (["build", "--out", "DIR", "--plant", "MISSING_SPEC"], "missing.toml: no such file"),
    # simulate
    (["simulate", "nowhere", "--step", "1e-5", "--stop", "1", "--out", "CSV"], "invalid choice"),
    (["simulate", "sine", "--stop", "1", "--out", "CSV"], "--step"),
    ([*SIM[:3], "abc", *SIM[4:], "--out", "CSV"], "--step must be a finite number > 0, got 'abc'"),
    ([*SIM[:3], "0", *SIM[4:], "--out", "CSV"], "--step must be a finite number > 0"),
    ([*SIM[:3], "-1e-5", *SIM[4:], "--out", "CSV"], "--step must be a finite number > 0"),
    ([*SIM[:3], "nan", *SIM[4:], "--out", "CSV"], "--step must be a finite number > 0"),
    ([*SIM[:5], "inf", "--out", "CSV"], "--stop must be a finite number"),
    ([*SIM[:5], "1e9", "--out", "CSV"], "lower stop (--stop) or raise step (--step)"),
    ([*SIM[:5], "1e4", "--out", "CSV"], "--record-every"),
    ([*SIM[:5], "0.0100005", "--out", "CSV"], "whole number"),
    ([*SIM, "--record-every", "0", "--out", "CSV"], "--record-every must be an integer >= 1"),
    ([*SIM, "--record-every", "1.5", "--out", "CSV"], "--record-every must be an integer >= 1"),
    ([*SIM, "--fmi", "1", "--out", "CSV"], "invalid choice"),
    ([*SIM, "--master", "newton", "--out", "CSV"], "invalid choice"),
    ([*SIM, "--engine", "gpu", "--out", "CSV"], "invalid choice"),
    ([*SIM, "--controller", "LQR", "--out", "CSV"], "unknown component 'LQR'"),
    ([*SIM, "--set", "controller.k", "--out", "CSV"], "--set expects INSTANCE.PARAM=VALUE"),
    ([*SIM, "--set", "controller.k=fast", "--out", "CSV"], "k must be a number"),
    ([*SIM, "--set", "controller.k=-1", "--out", "CSV"], "out of range"),
    ([*SIM, "--set", "observer.k=1", "--out", "CSV"], "observer"),
    ([*SIM, "--set", "controller.kappa=1", "--out", "CSV"], "PSMC has no variable 'kappa'"),
    ([*SIM, "--set", "controller.D=0", "--out", "CSV"], "controller.D = 0 is out of range, allowed (0, inf)"),
    ([*SIM, "--set", "controller.m_hat=nan", "--out", "CSV"], "controller.m_hat must be a finite number"),
    ([*SIM, "--set", "controller.surface=exact", "--out", "CSV"], "must be one of reference_acceleration, literal"),
    ([*SIM, "--set", "k=1", "--out", "CSV"], "expected instance.variable"),
    ([*SIM, "--out", "EXISTING_DIR"], "is a folder, expected a file name"),
    ([*SIM, "--out", "UNDER_FILE"], "is a file, not a folder"),
    ([*SIM, "--out", "PROC"], "cannot write in /proc"),
    ([*SIM, "--engine", "container", "--out", "PROC"], "cannot write in /proc"),
    (SIM, "--out"),
    ([*SIM, "--plant", "MISSING_SPEC", "--out", "CSV"], "missing.toml: no such file"),
    ([*SIM, "--plant", "FILE", "--out", "CSV"], "a_file: TOML syntax error"),
    # check
    (["check", "--c1", "1e4"], "--c2"),
    (["check", "--c1", "abc", "--c2", "10"], "--c1 must be a finite number"),
    (["check", "--c1", "1e4", "--c2", "10", "--k", "-1"], "--k must be a finite number > 0"),
    (["check", "--c1", "1e4", "--c2", "10", "--step", "0"], "--step must be a finite number > 0"),
    (["check", "--c1", "1e4", "--c2", "10", "--plant", "MISSING_SPEC"], "missing.toml: no such file"),
    (["check", "--c1", "1e4", "--c2", "10", "--horizon", "0"], "--horizon must be a finite number > 0"),
    (["check", "--c1", "1e4", "--c2", "10", "--horizon", "1"], "--horizon and --no-run apply to --plant SPEC only"),
    (["check", "--c1", "1e4", "--c2", "10", "--horizon", "nan"], "--horizon must be a finite number > 0"),
    (["check", "--c1", "1e4", "--c2", "10", "--plant", "BAD_LIMIT_SPEC"], "actuator.u_min: 30 must be < actuator.u_max 20"),
    # report
    (["report", "--out", "PROC"], "cannot write in /proc"),
    (["report", "--out", "EXISTING_DIR"], "is a folder, expected a file name"),
    (["report", "--out", "UNDER_FILE"], "is a file, not a folder"),
    (["report", "--out", "CSV", "--plant", "MISSING_SPEC"], "missing.toml: no such file"),
    # export
    (["export", "nowhere", "--out", "DIR"], "invalid choice"),
    (["export", "sine"], "--out"),
    (["export", "sine", "--out", "PROC"], "cannot write in /proc"),
    (["export", "sine", "--out", "UNDER_FILE"], "is a file, not a folder"),
    (["export", "sine", "--out", "DIR", "--step", "0"], "--step must be a finite number > 0"),
    (["export", "sine", "--out", "DIR", "--stop", "x"], "--stop must be a finite number"),
    (["export", "sine", "--out", "DIR", "--fmi", "4"], "invalid choice"),
    (["export", "sine", "--out", "DIR", "--plant", "MISSING_SPEC"], "missing.toml: no such file"),
    (["export", "sine", "--out", "DIR", "--crosscheck-stop", "-1"], "--crosscheck-stop must be a finite number > 0"),
]


@pytest.mark.parametrize("argv,message", CASES, ids=[" ".join(c[0])[:60] for c in CASES])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(argv, message, paths, capsys):
    argv = [paths.get(a, a) for a in argv]
    assert _cli(argv) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert "Traceback" not in err and err.count("\n") == 1, err
    assert not any(Path(paths[k]).exists() for k in ("DIR", "CSV"))


def test_unexpected_error_is_one_line_internal_error(monkeypatch, tmp_path, capsys):
    def broken(*args, **kwargs):
        raise RuntimeError("something nobody expected")

    monkeypatch.setattr("psmc_cosim.cosim.master.simulate_to_file", broken)
    monkeypatch.delenv("PSMC_DEBUG", raising=False)
    assert main([*SIM, "--out", str(tmp_path / "x.csv")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("psmc: internal error: RuntimeError: something nobody expected") and "PSMC_DEBUG=1" in err
    assert err.count("\n") == 1
    monkeypatch.setenv("PSMC_DEBUG", "1")
    with pytest.raises(RuntimeError):
        main([*SIM, "--out", str(tmp_path / "x.csv")])


@pytest.mark.parametrize("argv", [
    ["simulate", "sine", "--step", "1e-5", "--stop", "1e9", "--out", "x.csv"],
    ["simulate", "sine", "--step", "1e-5", "--stop", "4", "--out", "/proc/psmc/x.csv"],
    ["export", "sine", "--out", "/proc/x"],
])
def test_the_issue_examples_from_a_shell(argv, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "psmc_cosim.cli", *argv], cwd=tmp_path, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert list(tmp_path.iterdir()) == []
