"""psmc tune: bad input (exit 2 before any trial), the best trial re-run by `psmc simulate` and
measured by metrics.py (and the oracle), analytic rejections and diverged trials as recorded
infeasible trials, a tune killed with SIGKILL and resumed, and a real Dask cluster."""
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import oracle
from psmc_cosim.analysis import metrics
from psmc_cosim.cli import main
from psmc_cosim.errors import ParameterError
from psmc_cosim.tune import execute, report, spec, study as studies
from test_sweep import cluster  # noqa: F401  (the fixture: a dask scheduler and two workers)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
# Short runs: the gap of eq. (18) moved to 0.5 <= t < 0.7 s (jumps of 4.4 mm), the sine for 0.3 s.
SPEC = """
step = 1e-5
trials = 6
seed = 3
sampler = "{sampler}"
[search]
"controller.c1" = {{low = 1e3, high = 1e6, log = true}}
"controller.c2" = {{low = 10.0, high = 1e4, log = true}}
[scenarios.gap]
stop = {gap_stop}
parameters = {{"reference.gap_start" = 0.5, "reference.gap_end" = 0.7}}
monitor = {{window = 0.2}}
[scenarios.sine]
stop = 0.3
monitor = {{t0 = 0.1}}
[[objectives]]
scenario = "gap"
metric = "overshoot"
{more}
[[constraints]]
scenario = "sine"
metric = "max_e1"
at_most = 1e-4
[[constraints]]
scenario = "gap"
metric = "peak_u"
at_most = 400.0
"""
SECOND = '[[objectives]]\nscenario = "sine"\nmetric = "chattering_u"\n'


def write_spec(folder, text=None, name="tune.toml", sampler="tpe", gap_stop=0.9, more=""):
    path = Path(folder) / name
    path.write_text(text if text is not None else SPEC.format(sampler=sampler, gap_stop=gap_stop, more=more),
                    encoding="utf-8")
    return path


# ---------------------------------------------------------------- bad input: exit 2, one line, nothing made
def _edit(old, new):
    return SPEC.format(sampler="tpe", gap_stop=0.9, more="").replace(old, new)


BAD_SPECS = [
    (_edit('"controller.c2" =', '"controller.nosuch" ='), "has no variable 'nosuch'"),
    (_edit('"controller.c2" =', '"nosuch.c2" ='), "unknown instance 'nosuch'"),
    (_edit('[scenarios.sine]', '[scenarios.sine]\nscenario = "nosuch"'), "unknown scenario 'nosuch'"),
    (_edit('metric = "overshoot"', 'metric = "nosuch"'), "objectives[0].metric: unknown metric 'nosuch'"),
    (_edit('scenario = "gap"\nmetric = "overshoot"', 'scenario = "nosuch"\nmetric = "overshoot"'),
     "objectives[0].scenario: unknown scenario 'nosuch'"),
    (_edit('metric = "max_e1"', 'metric = "max_e2"'), "constraints[0].metric: unknown metric 'max_e2'"),
    (_edit('"controller.c2" = {low = 10.0, high = 1e4, log = true}', '"controller.k" = {low = -10.0, high = 1e4}'),
     "search.controller.k: controller.k = -10.0 is out of range"),
    (_edit('"controller.c2" =', '"monitor.t0" ='), "search.monitor.t0: is a Monitor parameter"),
    (_edit('{low = 1e3, high = 1e6, log = true}', '{low = 1e6, high = 1e3}'), "needs low < high"),
    (_edit('{low = 1e3, high = 1e6, log = true}', '{low = 1e3, high = 1e3}'), "needs low < high"),
    (_edit('{low = 1e3, high = 1e6, log = true}', '{low = 0.0, high = 1e6, log = true}'), "log = true needs low > 0"),
    (_edit('[[objectives]]\nscenario = "gap"\nmetric = "overshoot"\n', ''), "no objective"),
    (_edit('at_most = 1e-4', 'below = 1e-4'), "constraints[0]: must be a table of"),
    (_edit('sampler = "tpe"', 'sampler = "grid"'), "sampler: must be one of tpe, cmaes, nsga2"),
    (_edit('trials = 6', 'trials = 0'), "trials: must be a whole number >= 1"),
    (_edit('step = 1e-5', 'step = 1.0'), "step: must be <= the stop time"),
    (_edit('step = 1e-5', 'step = 1e-5\nnosuch = 1'), "nosuch: unknown key"),
]


@pytest.mark.parametrize("text,message", BAD_SPECS)
def test_bad_spec_exits_2_with_one_line_before_any_trial(tmp_path, capsys, text, message):
    out = tmp_path / "trials.parquet"
    assert main(["tune", str(write_spec(tmp_path, text)), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert not out.exists() and not studies.study_path(out).exists()


BAD_OPTIONS = [
    (["--trials", "0"], "--trials must be a whole number >= 1"),
    (["--trials", "two"], "--trials must be a whole number >= 1"),
    (["--trials", "1.5"], "--trials must be a whole number >= 1"),
    (["--workers", "0"], "--workers must be a whole number >= 1"),
    (["--scheduler", "tcp://127.0.0.1:9"], "--scheduler: cannot reach a Dask scheduler"),
    (["--scheduler", "tcp://127.0.0.1:9", "--workers", "2"], "give --scheduler or --workers, not both"),
    (["--out", "/proc/version/t.parquet"], "--out"),
    (["--html", "/proc/version/t.html"], "--html"),
]


@pytest.mark.parametrize("args,message", BAD_OPTIONS)
def test_bad_options_exit_2_before_any_trial(tmp_path, capsys, args, message):
    out = tmp_path / "trials.parquet"
    argv = ["tune", str(write_spec(tmp_path)), "--out", str(out), "--no-progress", *args]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and not studies.study_path(out).exists()


@pytest.mark.parametrize("args,message", [
    (["--trials", str(10 ** 9)], "psmc tune: 1.2e+14 communication steps in all, more than the limit 1e+11; --max-steps"),
    (["--trials", "10", "--max-steps", "1e6"], "psmc tune: 1200000 communication steps in all, more than the limit 1000000"),
    (["--max-steps", "0"], "--max-steps must be a whole number >= 1"),
])
def test_sizes_are_checked_before_any_trial(tmp_path, capsys, args, message):
    out = tmp_path / "trials.parquet"
    assert main(["tune", str(write_spec(tmp_path)), "--out", str(out), *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and not studies.study_path(out).exists()


# ---------------------------------------------------------------- a small tune, its best trial re-run
@pytest.fixture(scope="module")
def small(tmp_path_factory, fmu_dir):
    folder = tmp_path_factory.mktemp("tune")
    tune = spec.load(write_spec(folder))
    rows, study = execute.run(tune, folder / "trials.parquet", inline=True, fmu_dir=fmu_dir)
    return tune, rows, study, folder


def _jumps(t, q_d, threshold=1e-3):
    """(t_j, jump) of each change of q_d larger than the Monitor's jump_threshold."""
    i = np.nonzero(np.abs(np.diff(q_d)) > threshold)[0]
    return [(t[k + 1], q_d[k + 1] - q_d[k]) for k in i]


def _measured(df, run):
    """metrics.py on a `psmc simulate` trajectory, with the Monitor parameters of the spec's run."""
    t, q, q_d = df["time"].to_numpy(), df["plant.q"].to_numpy(), df["reference.q_d"].to_numpy()
    window = 0.2 if run == "gap" else 2.0
    t0 = 0.1 if run == "sine" else 0.0
    jumps = _jumps(t, q_d)
    return {"max_e1": metrics.max_tracking_error(t, df["controller.e1"], 0 * t, t0),
            "peak_u": float(np.max(np.abs(df["controller.u"]))), "jumps": float(len(jumps)),
            "overshoot": max([metrics.overshoot(t, q, q_d, tj, dj, window) for tj, dj in jumps], default=0.0)}


def test_best_trial_rerun_by_psmc_simulate_equals_its_metrics(small, tmp_path, capsys):
    tune, rows, _, _ = small
    assert len(rows) == 6 and list(rows["run"]) == list(range(6)) and rows["feasible"].any()
    best = report.best(tune, rows)
    feasible = rows[rows["feasible"]]
    assert best["gap.overshoot"] == feasible["gap.overshoot"].min()
    params = report.params_of(tune, best)
    for run in tune.runs:
        words = report.command(tune, run, params).split()
        out = tmp_path / f"{run.name}.parquet"
        assert main(words[1:-1] + [str(out)]) == 0
        measured = _measured(pd.read_parquet(out), run.name)
        for name, value in measured.items():
            assert best[f"{run.name}.{name}"] == pytest.approx(value, rel=1e-9, abs=1e-15), (run.name, name)
    assert best["gap.jumps"] == 2 and best["sine.max_e1"] <= 1e-4 and best["gap.peak_u"] <= 400
    assert all(best[str(g)] <= 0 for g in tune.constraints)


def _gap_reference(start, end):
    def reference(t):
        return (0.0, 0.0, 0.0, 0.0) if start <= t < end else oracle.sine_reference(t)
    return reference


def test_oracle_agrees_with_the_best_trial_within_1_percent(small):
    tune, rows, _, _ = small
    best = report.best(tune, rows)
    c1, c2 = float(best["controller.c1"]), float(best["controller.c2"])
    sine = oracle.simulate(0.3, 1e-5, c1=c1, c2=c2)
    t = sine["time"]
    assert metrics.max_tracking_error(t, sine["q"], sine["q_d"], 0.1) == pytest.approx(best["sine.max_e1"], rel=0.01)
    gap = oracle.simulate(0.9, 1e-5, c1=c1, c2=c2, reference=_gap_reference(0.5, 0.7))
    assert float(np.max(np.abs(gap["u"]))) == pytest.approx(best["gap.peak_u"], rel=0.01)
    t, q, q_d = gap["time"], gap["q"], gap["q_d"]
    overshoot = max(metrics.overshoot(t, q, q_d, tj, dj, 0.2) for tj, dj in _jumps(t, q_d))
    assert overshoot == pytest.approx(best["gap.overshoot"], rel=0.01, abs=1e-3)


def test_rows_and_study_agree(small):
    tune, rows, study, folder = small
    stored = pd.read_parquet(folder / "trials.parquet").sort_values("run").reset_index(drop=True)
    pd.testing.assert_frame_equal(stored, rows)
    complete = [t for t in study.trials if t.state.name == "COMPLETE"]
    assert len(complete) == (rows["state"] == "COMPLETE").sum()
    for t in complete:
        row = rows[rows["run"] == t.number].iloc[0]
        assert t.values[0] == row["gap.overshoot"] and t.params["controller.c1"] == row["controller.c1"]
        assert row["feasible"] == (row["sine.max_e1"] <= 1e-4 and row["gap.peak_u"] <= 400 and not row["diverged"])


def test_cli_json_last_line(tmp_path, capsys, fmu_dir, monkeypatch):
    monkeypatch.setenv("PSMC_BUILD_DIR", str(fmu_dir))
    out = tmp_path / "trials.parquet"
    path = write_spec(tmp_path, gap_stop=0.8)
    assert main(["tune", str(path), "--out", str(out), "--trials", "3", "--workers", "1", "--json", "--no-progress",
                 "--html", str(tmp_path / "tune.html")]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    data = json.loads(lines[-1])
    assert data["trials"] == 3 and set(data["best"]["params"]) == {"controller.c1", "controller.c2"}
    rows = pd.read_parquet(out)
    best = rows[rows["run"] == data["best"]["trial"]].iloc[0]
    assert data["best"]["metrics"]["sine"]["max_e1"] == best["sine.max_e1"]
    assert data["best"]["metrics"]["gap"]["overshoot"] == best["gap.overshoot"]
    assert any(line.strip().startswith("psmc simulate gap --step 1e-05 --stop 0.8") for line in lines)
    assert any(line.startswith("check: OK: M is Hurwitz") for line in lines)
    page = (tmp_path / "tune.html").read_text()
    assert page.count("<svg") >= 1 + 2 * 2 and "Optimization history" in page
    assert page.count('class="psmc-plot"') == 2 * 2 and "uPlot" in page    # q and u of each scenario, offline


# ---------------------------------------------------------------- infeasible trials are recorded
def test_rejected_and_diverged_trials_are_rows_with_their_reason(tmp_path, fmu_dir):
    text = (SPEC.format(sampler="tpe", gap_stop=0.9, more="")
            .replace('"controller.c1" = {low = 1e3, high = 1e6, log = true}', '"controller.c1" = {low = -1e4, high = 1e5}')
            .replace('monitor = {t0 = 0.1}', 'monitor = {t0 = 0.1, q_limit = 0.001}'))
    rows, _ = execute.run(write_spec(tmp_path, text), tmp_path / "t.parquet", trials=8, inline=True, fmu_dir=fmu_dir)
    rejected = rows[rows["controller.c1"] <= 0]
    assert len(rejected) and (rejected["state"] == "PRUNED").all() and not rejected["feasible"].any()
    assert rejected["reason"].str.startswith("rejected: M is not Hurwitz").all() and (rejected["seconds"] == 0).all()
    ran = rows[rows["controller.c1"] > 0]
    assert ran["reason"].str.contains("sine: diverged: |plant.q| > 0.001 m at t = ", regex=False).all()
    assert ran["diverged"].all() and not ran["feasible"].any() and (ran["state"] == "COMPLETE").all()


def test_constraint_that_fails_is_an_infeasible_row_naming_it(tmp_path, fmu_dir):
    text = SPEC.format(sampler="tpe", gap_stop=0.9, more="").replace("at_most = 1e-4", "at_most = 1e-9")
    rows, _ = execute.run(write_spec(tmp_path, text), tmp_path / "t.parquet", trials=2, inline=True, fmu_dir=fmu_dir)
    assert not rows["feasible"].any() and rows["reason"].str.startswith("sine.max_e1 <= 1e-09 fails: ").all()
    assert (rows["sine.max_e1 <= 1e-09"] > 0).all() and report.best(spec.load(tmp_path / "tune.toml"), rows) is None


@pytest.mark.parametrize("sampler,more", [("cmaes", ""), ("nsga2", SECOND)])
def test_other_samplers(tmp_path, fmu_dir, sampler, more):
    tune = spec.load(write_spec(tmp_path, sampler=sampler, more=more))
    rows, study = execute.run(tune, tmp_path / "t.parquet", trials=5, inline=True, fmu_dir=fmu_dir)
    assert len(rows) == 5 and rows["feasible"].any()
    assert type(study.sampler).__name__ == {"cmaes": "CmaEsSampler", "nsga2": "NSGAIISampler"}[sampler]
    front = report.pareto(tune, rows)
    if more:  # no trial of the front is dominated by a feasible trial
        ok = report.feasible_rows(rows)
        for _, r in front.iterrows():
            assert not ((ok["gap.overshoot"] <= r["gap.overshoot"]) & (ok["sine.chattering_u"] <= r["sine.chattering_u"])
                        & ((ok["gap.overshoot"] < r["gap.overshoot"]) | (ok["sine.chattering_u"] < r["sine.chattering_u"]))).any()


# ---------------------------------------------------------------- a study that survives
def test_resume_refuses_another_specs_study_and_an_existing_one(tmp_path, fmu_dir, capsys):
    out = tmp_path / "t.parquet"
    execute.run(write_spec(tmp_path), out, trials=1, inline=True, fmu_dir=fmu_dir)
    other = write_spec(tmp_path, name="other.toml", gap_stop=0.8)
    assert main(["tune", str(other), "--out", str(out), "--resume", "--no-progress"]) == 2
    assert "is the study of another spec" in capsys.readouterr().err
    assert main(["tune", str(tmp_path / "tune.toml"), "--out", str(out), "--no-progress"]) == 2
    assert "already holds a tune's study; give --resume" in capsys.readouterr().err
    with pytest.raises(ParameterError, match="another spec"):
        execute.run(other, out, resume=True, inline=True, fmu_dir=fmu_dir)


def _finished(path):
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(path)))
    return optuna.load_study(study_name=studies.STUDY_NAME, storage=storage).trials


def test_tune_killed_outright_resumes_keeping_every_finished_trial(tmp_path, fmu_dir):
    path, out = write_spec(tmp_path, gap_stop=2.0), tmp_path / "t.parquet"
    study_file = studies.study_path(out)
    env = {**os.environ, "PSMC_BUILD_DIR": str(fmu_dir)}
    proc = subprocess.Popen([sys.executable, "-m", "psmc_cosim.cli", "tune", str(path), "--out", str(out),
                             "--trials", "12", "--workers", "1", "--no-progress"], env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if study_file.exists() and sum(t.state.name == "COMPLETE" for t in _finished(study_file)) >= 3:
            break
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {t.number: (t.params, t.values) for t in _finished(study_file) if t.state.is_finished()}
    assert 3 <= len(before) < 12 and not out.exists()
    rows, study = execute.run(path, out, trials=12, resume=True, inline=True, fmu_dir=fmu_dir)
    after = {t.number: (t.params, t.values) for t in study.trials if t.state.is_finished()}
    assert all(after[n] == v for n, v in before.items())           # every finished trial kept
    assert len(studies.finished(study)) == 12                       # and the rest run
    killed = rows[rows["reason"] == studies.KILLED]
    assert len(rows) == 12 + len(killed) and len(killed) <= 2       # in flight on the 1 worker and asked ahead
    for _, k in killed[killed["controller.c1"].notna()].iterrows():  # and ran again (if drawn before the kill)
        again = [t for t in study.trials if t.user_attrs.get("reasked_from") == k["run"]]
        assert len(again) == 1 and again[0].params["controller.c1"] == k["controller.c1"]
    assert sorted(pd.read_parquet(out)["run"]) == list(rows["run"])


# ---------------------------------------------------------------- a real Dask cluster
def test_dask_cluster_runs_a_small_tune(tmp_path, fmu_dir, cluster):  # noqa: F811
    address, _ = cluster
    tune = spec.load(write_spec(tmp_path))
    rows, _ = execute.run(tune, tmp_path / "t.parquet", trials=4, scheduler=address, fmu_dir=fmu_dir)
    assert len(rows) == 4 and (rows["state"] == "COMPLETE").all() and np.isfinite(rows["gap.overshoot"]).all()
    inline = execute.run_trial(("gap",), 0, report.params_of(tune, rows.iloc[0]), *execute.build_loops(tune, fmu_dir).values())
    assert inline["metrics"]["gap.overshoot"] == rows.iloc[0]["gap.overshoot"]
    assert math.isfinite(rows["seconds"].sum())


# ---------------------------------------------------------------- the analytic rejections, each both ways
def test_each_analytic_condition_rejects_and_passes(tmp_path):
    from psmc_cosim.tune import objective

    text = SPEC.format(sampler="tpe", gap_stop=0.9, more="").replace("seed = 3", "seed = 3\ndmax = 50.0")
    tune = spec.load(write_spec(tmp_path, text))
    assert objective.rejection(tune, {"controller.c1": 1e4, "controller.c2": 200.0}) == ""
    assert objective.rejection(tune, {"controller.c1": -1.0}).startswith("rejected: M is not Hurwitz")
    assert objective.rejection(tune, {"controller.c2": -1.0}).startswith("rejected: M is not Hurwitz")
    assert objective.rejection(tune, {"controller.D": 1e-3}).startswith("rejected: sampling condition fails: h = 1e-05")
    assert objective.rejection(tune, {"controller.D": 0.1}) == ""          # D/P = 1e-5 = h: holds
    # reaching: k > |c2 - D/m_hat| * dmax = (200 - 1/sqrt 5) * 50 = 9977.6
    assert objective.rejection(tune, {"controller.c2": 200.0, "controller.k": 9.9e3}).startswith(
        "rejected: reaching condition fails: k = 9900")
    assert objective.rejection(tune, {"controller.c2": 200.0, "controller.k": 1.0e4}) == ""


def test_plant_spec_tune_rejects_by_its_reaching_condition_and_verifies_the_premises_on_a_run(tmp_path):
    from psmc_cosim.tune import objective

    text = (f'plant = "{EXAMPLES / "plants" / "maglev.toml"}"\n[search]\n'
            '"controller.c2" = {low = 1.0, high = 1e4, log = true}\n[scenarios.sine]\nstop = 0.2\n'
            '[[objectives]]\nscenario = "sine"\nmetric = "max_error"\n')
    tune = spec.load(write_spec(tmp_path, text))
    assert objective.rejection(tune, {"controller.c2": 200.0}) == ""         # the defaults of `psmc check --plant`
    assert objective.rejection(tune, {"controller.c2": 1e3}).startswith("rejected: reaching: k > sup|g|·sup|d|")
    lines = report.verdict_lines(tune, {"controller.c2": 200.0})
    assert lines[0].startswith("check: OK: M is Hurwitz")
    run = lines[lines.index("check: premises (a run):") + 1:]
    assert [line.split()[0] for line in run] == ["holds"] * 5, run          # the maglev's 0.2 s run stays in its ranges
    assert any(line.strip().startswith("holds        reaching: k > sup|g|·sup|d|") for line in lines)
    words = report.command(tune, tune.runs[0], {"controller.c2": 200.0}).split()
    assert words[words.index("--plant") + 1] == str(EXAMPLES / "plants" / "maglev.toml")


def test_ndof_tune_rejects_by_the_coupled_reaching_condition(tmp_path):
    """arm2 (n = 2): a trial whose k[1] cannot dominate W_1 = sup|((C2 + J2)·d)_1| is rejected before
    it runs by the proof (fails at a point), naming the condition and the joint; the spec's own gains
    pass (psmc check proves them)."""
    from psmc_cosim.tune import objective

    text = (f'plant = "{EXAMPLES / "plants" / "arm2.toml"}"\n[search]\n'
            '"controller.k[1]" = {low = 1.0, high = 1e6, log = true}\n[scenarios.sine]\nstop = 0.2\n'
            '[[objectives]]\nscenario = "sine"\nmetric = "max_e1"\n')
    tune = spec.load(write_spec(tmp_path, text))
    assert objective.rejection(tune, {}) == ""
    reason = objective.rejection(tune, {"controller.k[1]": 1.0})
    assert reason.startswith("rejected: reaching: k_i > W_i = sup|((C2 + J2)·d)_i|: q[1] (shoulder)"), reason
    assert "vs k = 1 FAILS" in reason.split(";")[0], reason


def test_shipped_examples_load():
    paper = spec.load(EXAMPLES / "tune.toml")
    assert paper.keys == ("controller.c1", "controller.c2") and all(p.log for p in paper.search)
    assert [str(g) for g in paper.objectives] == ["minimize gap.overshoot"]
    assert "sine.max_e1 <= 0.0001" in [str(g) for g in paper.constraints]
    maglev = spec.load(EXAMPLES / "tune_maglev.toml")
    assert maglev.plant == (EXAMPLES / "plants" / "maglev.toml").resolve() and "controller.k" in maglev.keys
