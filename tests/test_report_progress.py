"""The report's progress: the FMU build is a phase of its own, done before the first run is
submitted, with its own bar; the run bar follows. The builds and the runs are faked (files
written into a temporary build folder), so the test takes seconds."""
import concurrent.futures
import os
from types import SimpleNamespace

import pytest

from psmc_cosim.report import build_phase, measure, render

# Every FMU the quick report needs: each built-in component in FMI 2 (inside the containers)
# and in FMI 3 (listed with its checksum in the report).
COMPONENTS = ("Reference", "Plant", "PSMC", "PID", "SMC", "Monitor", "Envelope")
STEPS = 1000   # each faked run's steps


@pytest.fixture
def faked(tmp_path, monkeypatch):
    """(events, fmu_dir): every build and run recorded in ``events`` in the order they happen."""
    events = []

    def ensure_fmu(name, version, fmu_dir):
        path = fmu_dir / f"fmi{version}" / f"{name}.fmu"
        if not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(b"fmu")
        events.append(("fmu", (name, version)))
        return path

    def group_jobs(key, members, quick, fmu_dir):
        container = fmu_dir / "containers" / f"{abs(hash(key))}.fmu"
        if not container.exists():
            container.parent.mkdir(parents=True, exist_ok=True)
            container.write_bytes(b"container")
        events.append(("container", key))
        return [SimpleNamespace(run=run, loop=SimpleNamespace(n_steps=STEPS)) for run, _ in members]

    def run_one(job):
        events.append(("run", job.run.key))
        return f"outcome of {job.run.key}"

    class Pool(concurrent.futures.ThreadPoolExecutor):   # the workers, as threads: they see the fakes
        def submit(self, fn, *args):
            events.append(("submit", args[0].run.key))
            return super().submit(fn, *args)

    monkeypatch.setattr(build_phase, "ensure_fmu", ensure_fmu)
    monkeypatch.setattr(measure, "group_jobs", group_jobs)
    monkeypatch.setattr(measure, "run_one", run_one)
    monkeypatch.setattr(concurrent.futures, "ProcessPoolExecutor", Pool)
    return events, tmp_path


def _measure(fmu_dir, progress):
    return measure.measure(quick=True, fmu_dir=fmu_dir, progress=progress, jobs=2,
                           fmus=render.listed_fmus(COMPONENTS))


def _age(folder):
    """Date every file under ``folder`` an hour back: built before the next report started."""
    for path in folder.rglob("*.fmu"):
        os.utime(path, (path.stat().st_atime - 3600, path.stat().st_mtime - 3600))


def test_the_build_phase_ends_before_the_first_run_is_submitted(faked, capsys):
    events, fmu_dir = faked
    keys = [r.key for r in measure.all_runs(True)]
    out = _measure(fmu_dir, progress=True)
    assert list(out) == keys and out[keys[0]] == f"outcome of {keys[0]}"
    kinds = [kind for kind, _ in events]
    first_submit = kinds.index("submit")
    last_build = max(i for i, kind in enumerate(kinds) if kind in ("fmu", "container"))
    assert last_build < first_submit
    assert {what for kind, what in events if kind == "fmu"} == {(n, v) for n in COMPONENTS for v in (2, 3)}
    assert sorted(what for kind, what in events if kind == "run") == sorted(keys)
    containers = kinds.count("container")
    assert 1 < containers < len(keys)   # the runs share containers

    err = capsys.readouterr().err
    assert "psmc report: building FMUs" in err
    assert f"built 14 FMUs and {containers} containers" in err
    assert err.index("building FMUs") < err.index("psmc report: runs")
    assert f"{len(keys)}/{len(keys)} runs" in err
    assert "psmc report: runs: 100%" in err


def test_a_cached_build_is_one_line_and_no_progress_prints_nothing(faked, capsys):
    events, fmu_dir = faked
    _measure(fmu_dir, progress=False)
    assert capsys.readouterr().err == ""
    containers = [kind for kind, _ in events].count("container")
    _age(fmu_dir)

    _measure(fmu_dir, progress=True)
    err = capsys.readouterr().err
    assert f"psmc report: 14 FMUs and {containers} containers cached\n" in err
    assert "building FMUs" not in err and "built" not in err
    assert "psmc report: runs: 100%" in err
