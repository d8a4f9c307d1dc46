"""``psmc check``: output, exit codes and input validation (in-process and as a console script)."""
import cmath
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from psmc_cosim.cli import main

M_HAT = math.sqrt(5.0)


def run(capsys, *argv):
    code = main(["check", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def run_exit(capsys, *argv):
    """Like run, but also for argparse's own errors, which leave through SystemExit."""
    try:
        code = main(["check", *argv])
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def test_paper_gains_human_output(capsys):
    code, out, err = run(capsys, "--c1", "10000", "--c2", "10")
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert lines[-1].startswith("OK: M is Hurwitz")                 # the verdict is the last line
    assert "zeta = 0.05" in lines[-1] and "wn = 100 rad/s" in lines[-1]
    text = out.lower()
    for label in ("eigenvalues", "damping ratio", "settling time", "overshoot", "lyapunov",
                  "residual", "||g||_1", "h-inf"):
        assert label in text, label
    assert "-5 +/- 99.8749j" in out        # -c2/2 ± j√(c1 - c2²/4)


def test_json_output_parses_and_matches_closed_forms(capsys):
    c1, c2 = 1e4, 200.0                     # critically damped: ‖g‖₁ = 1/c1
    code, out, err = run(capsys, "--c1", "10000", "--c2", "200", "--kappa", "1", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["hurwitz"] is True and data["ok"] is True
    assert data["omega_n"] == pytest.approx(100.0) and data["zeta"] == pytest.approx(1.0)
    assert data["l1_norm_e1"] == pytest.approx(1 / c1, rel=1e-6)
    assert data["bound_e1"] == pytest.approx(1 / c1, rel=1e-6)
    assert data["bound_e2"] == pytest.approx(2 / (math.e * math.sqrt(c1)), rel=1e-6)
    assert all(len(pair) == 2 for pair in data["eigenvalues"])
    p = data["lyapunov_P"]
    assert p[0][1] == pytest.approx(1 / (2 * c1), rel=1e-9)
    assert p[1][1] == pytest.approx((1 + c1) / (2 * c1 * c2), rel=1e-9)


@pytest.mark.parametrize("c1, c2", [("-1", "2"), ("0", "3"), ("4", "0"), ("4", "-1"),
                                    ("-1e4", "10"), ("10000", "-10")])
def test_not_hurwitz_exits_1_with_offending_eigenvalue(capsys, c1, c2):
    code, out, err = run(capsys, "--c1", c1, "--c2", c2)
    assert code == 1
    assert out.splitlines()[-1].startswith("NOT HURWITZ")
    a, b = float(c1), float(c2)
    root = (-b + cmath.sqrt(b * b - 4 * a)) / 2          # the root with the larger real part
    verdict = out.splitlines()[-1]
    assert f"{root.real:.6g}" in verdict
    if root.imag:
        assert f"+/- {abs(root.imag):.6g}j" in verdict
    assert "psmc check: warning: M is not Hurwitz" in err


def test_not_hurwitz_json_has_nulls_and_offending_pair(capsys):
    code, out, _ = run(capsys, "--c1=-1", "--c2", "2", "--kappa", "1", "--json")
    assert code == 1
    data = json.loads(out)
    assert data["hurwitz"] is False
    assert data["unstable_eigenvalues"] == [[pytest.approx(math.sqrt(2) - 1), 0.0]]
    assert data["l1_norm_e1"] is None and data["bound_e1"] is None and data["hinf_norm"] is None


def test_sampling_condition_fails_for_paper_step(capsys):
    code, out, err = run(capsys, "--c1", "1e4", "--c2", "10", "--P", "1e4", "--D", "1",
                         "--step", "1e-3")
    assert code == 1
    assert out.splitlines()[-1].startswith("FAIL") and "sampling" in out.splitlines()[-1]
    assert "FAILS" in out
    assert "psmc check: warning: sampling condition fails" in err


def test_reaching_condition_fails_for_small_k(capsys):
    code, out, err = run(capsys, "--c1", "1e4", "--c2", "10", "--k", "1", "--D", "1",
                         "--dmax", "10", "--lambda", "1", "--json")
    assert code == 1
    data = json.loads(out)
    factor = abs(10 - 1 / M_HAT)
    assert data["reaching"]["factor"] == pytest.approx(factor, rel=1e-12)
    assert data["reaching"]["holds"] is False
    assert data["reaching"]["s_bound"] == pytest.approx(10 * factor - 1, rel=1e-12)
    assert "reaching condition fails" in err


def test_conditions_hold_exit_0_and_m_hat_option(capsys):
    code, out, err = run(capsys, "--c1", "1e4", "--c2", "10", "--k", "1e5", "--D", "1",
                         "--dmax", "10", "--P", "1e4", "--step", "5e-5", "--m-hat", "3", "--json")
    assert code == 0 and err == ""
    data = json.loads(out)
    assert data["reaching"]["holds"] and data["sampling"]["holds"]
    assert data["reaching"]["m_hat"] == 3.0
    assert data["reaching"]["factor"] == pytest.approx(10 - 1 / 3, rel=1e-12)


@pytest.mark.parametrize("argv, option", [
    (["--c1", "abc", "--c2", "1"], "--c1"),
    (["--c1", "1", "--c2", "abc"], "--c2"),
    (["--c1", "nan", "--c2", "1"], "--c1"),
    (["--c1", "1", "--c2", "inf"], "--c2"),
    (["--c1", "1", "--c2", "-inf"], "--c2"),
    (["--c1", "1", "--c2", "1", "--kappa", "-1"], "--kappa"),
    (["--c1", "1", "--c2", "1", "--kappa", "nan"], "--kappa"),
    (["--c1", "1", "--c2", "1", "--k", "0"], "--k"),
    (["--c1", "1", "--c2", "1", "--k", "-5"], "--k"),
    (["--c1", "1", "--c2", "1", "--lambda", "-1"], "--lambda"),
    (["--c1", "1", "--c2", "1", "--P", "0"], "--P"),
    (["--c1", "1", "--c2", "1", "--D", "-1e-3"], "--D"),
    (["--c1", "1", "--c2", "1", "--step", "0"], "--step"),
    (["--c1", "1", "--c2", "1", "--step", "1e400"], "--step"),
    (["--c1", "1", "--c2", "1", "--dmax", "-1"], "--dmax"),
    (["--c1", "1", "--c2", "1", "--m-hat", "0"], "--m-hat"),
    (["--c1", "1e20", "--c2", "1"], "--c1"),
    (["--c2", "1"], "--c1"),                                  # missing (argparse)
])
def test_bad_input_exits_2_with_one_line(capsys, argv, option):
    code, out, err = run_exit(capsys, *argv)
    assert code == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("psmc check: error:")
    assert option in lines[0] and "Traceback" not in err


def test_bad_input_message_names_range(capsys):
    _, _, err = run_exit(capsys, "--c1", "1", "--c2", "1", "--k", "-5")
    assert err.strip() == "psmc check: error: --k must be a finite number > 0, got '-5'"
    _, _, err = run_exit(capsys, "--c1", "1", "--c2", "1", "--kappa", "-1")
    assert err.strip() == "psmc check: error: --kappa must be a finite number >= 0, got '-1'"


def test_unsupported_damping_ratio_exits_2(capsys):
    code, _, err = run_exit(capsys, "--c1", "1", "--c2", "1e-9")
    assert code == 2 and "zeta" in err and len(err.strip().splitlines()) == 1


def _console_script():
    found = shutil.which("psmc")
    if found:
        return found
    candidate = Path(sys.executable).parent / "psmc"
    assert candidate.exists(), "the psmc console script is not installed (pip install -e .)"
    return str(candidate)


def test_console_script(tmp_path):
    env = dict(os.environ, PYTHONWARNINGS="error::RuntimeWarning")
    done = subprocess.run([_console_script(), "check", "--c1", "10000", "--c2", "10", "--json"],
                          capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
    assert json.loads(done.stdout)["zeta"] == pytest.approx(0.05)
    bad = subprocess.run([_console_script(), "check", "--c1", "1", "--c2", "nan"],
                         capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr == "psmc check: error: --c2 must be a finite number with |c2| <= 1e+12, got 'nan'\n"
