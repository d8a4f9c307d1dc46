"""``psmc build``: platforms, compilers, where FMUs go, reproducible bytes, and no half-written FMU."""
import json
import os
import subprocess
import sys
import time
import zipfile
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import pytest

from psmc_cosim.building import build, toolchain
from psmc_cosim.cli import main
from psmc_cosim.errors import BuildError

ALL = tuple(toolchain.PLATFORMS)


def _members(path):
    return {i.filename: i for i in zipfile.ZipFile(path).infolist()}


def test_unknown_platform_exits_2_naming_the_allowed_ones(tmp_path, capsys):
    assert main(["build", "--out", str(tmp_path), "--platforms", "x86_64-linux,sparc-solaris"]) == 2
    err = capsys.readouterr().err
    assert "sparc-solaris" in err and ", ".join(ALL) in err
    assert err.count("\n") == 1
    assert not (tmp_path / "fmi2").exists() and not (tmp_path / "fmi3").exists()


def test_the_five_platforms_and_their_folders():
    assert ALL == ("x86_64-linux", "aarch64-linux", "x86_64-windows", "x86_64-darwin", "aarch64-darwin")
    assert [toolchain.PLATFORMS[p].binary_dir(2) for p in ALL] == ["linux64", None, "win64", "darwin64", None]
    assert [toolchain.PLATFORMS[p].binary_dir(3) for p in ALL] == list(ALL)


def test_system_compiler_without_one_exits_2_naming_the_fix(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setattr(build.shutil, "which", lambda name: None)
    assert main(["build", "--out", str(tmp_path), "--compiler", "system"]) == 2
    err = capsys.readouterr().err
    assert "no C compiler found" in err and "--compiler zig" in err and err.count("\n") == 1
    assert not (tmp_path / "fmi3").exists()


def test_system_compiler_named_by_cc_must_exist(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    assert main(["build", "--out", str(tmp_path), "--compiler", "system"]) == 2
    err = capsys.readouterr().err
    assert "no-such-cc is not found" in err and err.count("\n") == 1


def test_system_compiler_builds_only_the_native_platform(tmp_path, capsys):
    assert main(["build", "--out", str(tmp_path), "--compiler", "system", "--platforms", "x86_64-windows"]) == 2
    err = capsys.readouterr().err
    assert "only this machine's platform" in err and "--compiler zig" in err


@pytest.fixture
def zig_module(monkeypatch):
    """Point the build at another ``python -m`` module standing for ziglang."""
    def use(module):
        monkeypatch.setattr(toolchain, "ZIG_MODULE", module)
        toolchain.zig_version.cache_clear()
    yield use
    toolchain.zig_version.cache_clear()


def test_missing_ziglang_exits_2_naming_the_fix(tmp_path, zig_module, capsys):
    zig_module("no_such_ziglang_module")
    assert main(["build", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "ziglang is missing or broken" in err and "pip install --force-reinstall ziglang" in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_broken_ziglang_exits_2_naming_the_fix(tmp_path, zig_module, monkeypatch, capsys):
    fake = tmp_path / "fake" / "broken_zig"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("")
    (fake / "__main__.py").write_text("import sys\nsys.exit('zig: cannot execute binary file')\n")
    monkeypatch.setenv("PYTHONPATH", str(fake.parent))
    zig_module("broken_zig")
    assert main(["build", "--out", str(tmp_path / "out"), "--fmi", "3"]) == 2
    err = capsys.readouterr().err
    assert "ziglang is missing or broken (zig: cannot execute binary file)" in err and err.count("\n") == 1


def test_compile_error_exits_2_naming_the_component_and_the_first_error(tmp_path, monkeypatch, capsys):
    header = tmp_path / "broken.h"
    header.write_text("#error psmc test: this model does not compile\n")
    monkeypatch.setattr(build, "CFLAGS", [*build.CFLAGS, "-include", str(header)])
    assert main(["build", "--out", str(tmp_path / "out"), "--fmi", "3", "--platforms", "x86_64-linux"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "compiling " in err and "(FMI 3, x86_64-linux) failed" in err
    assert "error: psmc test: this model does not compile" in err


def test_unwritable_zig_cache_exits_2_naming_the_variable(tmp_path, monkeypatch, capsys):
    (tmp_path / "a-file").write_text("")
    monkeypatch.setenv("ZIG_GLOBAL_CACHE_DIR", str(tmp_path / "a-file" / "cache"))
    assert main(["build", "--out", str(tmp_path / "out"), "--fmi", "3", "--platforms", "x86_64-linux"]) == 2
    err = capsys.readouterr().err
    assert "cannot write zig's cache" in err and "ZIG_GLOBAL_CACHE_DIR" in err and err.count("\n") == 1


def test_fmi2_has_no_aarch64_folder(tmp_path):
    with pytest.raises(BuildError, match="FMI 2"):
        build.build_fmu("Plant", 2, tmp_path, platforms=["aarch64-linux"])


def test_failed_build_leaves_the_previous_fmu_untouched(tmp_path, monkeypatch):
    target = build.build_fmu("Reference", 3, tmp_path, platforms=["x86_64-linux"])
    before = target.read_bytes()

    def broken(name, *args):
        raise BuildError(f"compiling {name} failed")

    monkeypatch.setattr(build, "_compile", broken)
    with pytest.raises(BuildError):
        build.build_fmu("Reference", 3, tmp_path, platforms=["x86_64-linux"])
    assert target.read_bytes() == before
    assert sorted(p.name for p in target.parent.iterdir()) == ["Reference.fmu", "Reference.lock", "Reference.sha"]


def test_interrupted_archive_is_never_the_fmu(tmp_path, monkeypatch):
    target = build.build_fmu("Reference", 3, tmp_path, platforms=["x86_64-linux"])
    before = target.read_bytes()

    def failing_write(self, *args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(zipfile.ZipFile, "writestr", failing_write)
    with pytest.raises(OSError):
        build.build_fmu("Reference", 3, tmp_path, platforms=["x86_64-linux"])
    assert target.read_bytes() == before
    assert not list(tmp_path.rglob("*.part"))


def test_an_archive_not_matching_its_stamp_is_rebuilt(tmp_path):
    """A build killed between writing the archive and its stamp (or a foreign file put in its
    place) leaves an archive whose SHA-256 is not the stamp's: it is never taken as done."""
    target = build.ensure_fmu("Reference", 3, tmp_path)
    good = target.read_bytes()
    target.write_bytes(good[: len(good) // 2])  # half an archive
    (target.parent / ".Reference.fmu.123.part").write_bytes(b"left by a killed build")
    assert build.read_stamp(target) is None
    assert build.ensure_fmu("Reference", 3, tmp_path).read_bytes() == good


def test_ensure_takes_an_fmu_built_for_more_platforms(tmp_path):
    """``psmc build`` then ``psmc simulate``: the second neither rebuilds nor drops platforms."""
    target = build.build_fmu("PID", 3, tmp_path)
    before, stamp_before = target.read_bytes(), (target.with_suffix(".sha")).read_text()
    assert build.ensure_fmu("PID", 3, tmp_path) == target
    assert target.read_bytes() == before and target.with_suffix(".sha").read_text() == stamp_before
    assert sorted(json.loads(stamp_before)["platforms"]) == sorted(ALL)


def test_ensure_for_a_missing_platform_keeps_the_ones_there(tmp_path):
    target = build.ensure_fmu("PID", 3, tmp_path)  # the host's alone
    assert [n for n in _members(target) if n.startswith("binaries/")] == ["binaries/x86_64-linux/PID.so"]
    build.ensure_fmu("PID", 3, tmp_path, platforms=["x86_64-windows"])
    assert [n for n in _members(target) if n.startswith("binaries/")] == [
        "binaries/x86_64-linux/PID.so", "binaries/x86_64-windows/PID.dll"]


def _build_plant(out):
    return [p.read_bytes() for p in build.build_all(out, names=("Plant",))]


def test_two_builds_in_different_folders_at_different_times_are_byte_identical(tmp_path, monkeypatch):
    (tmp_path / "a" / "deep" / "er").mkdir(parents=True)
    (tmp_path / "b").mkdir()
    monkeypatch.chdir(tmp_path / "a")
    first = _build_plant(tmp_path / "a" / "deep" / "er")
    time.sleep(2.1)  # past the zip format's 2 s resolution
    monkeypatch.chdir(tmp_path / "b")
    monkeypatch.setenv("TMPDIR", str(tmp_path / "b"))
    second = _build_plant(tmp_path / "b")
    assert first == second
    members = _members(tmp_path / "b" / "fmi3" / "Plant.fmu")
    assert list(members) == sorted(members)
    assert {f"binaries/{p}/Plant{toolchain.PLATFORMS[p].suffix}" for p in ALL} <= set(members)
    assert {i.date_time for i in members.values()} == {build.ZIP_DATE}
    assert {i.external_attr >> 16 for i in members.values()} == {0o100644}
    for blob in first:
        assert str(tmp_path).encode() not in blob


def test_a_plant_spec_builds_for_every_platform_the_same_way(tmp_path):
    from psmc_cosim.plants.generate import from_file

    _, names = from_file(Path(__file__).resolve().parent.parent / "examples" / "plants" / "maglev.toml")
    fmu = build.build_fmu(names["Plant"], 3, tmp_path)
    binaries = sorted(n for n in _members(fmu) if n.startswith("binaries/"))
    assert binaries == sorted(f"binaries/{p}/{names['Plant']}{toolchain.PLATFORMS[p].suffix}" for p in ALL)


def _simulate(build_dir, out, cache):
    env = {**os.environ, "PSMC_BUILD_DIR": str(build_dir), "ZIG_GLOBAL_CACHE_DIR": str(cache)}
    return subprocess.Popen([sys.executable, "-m", "psmc_cosim.cli", "simulate", "sine", "--step", "1e-4",
                             "--stop", "0.05", "--out", str(out)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def test_eight_simulations_at_once_on_an_empty_build_folder(tmp_path):
    build_dir = tmp_path / "shared"
    procs = [_simulate(build_dir, tmp_path / f"run{i}.csv", toolchain.zig_cache_dir()) for i in range(8)]
    outcomes = [(p.wait(timeout=600), p.stderr.read()) for p in procs]
    assert [rc for rc, _ in outcomes] == [0] * 8, outcomes
    results = {(tmp_path / f"run{i}.csv").read_bytes() for i in range(8)}
    assert len(results) == 1
    assert not [p for p in build_dir.rglob("*") if p.name.endswith((".part", ".partial.fmu"))]


def _container(build_dir):
    from psmc_cosim.cosim.container import cached_container
    from psmc_cosim.cosim.scenarios import get

    path = cached_container(get("sine").system(), 1e-4, fmi_version=2, fmu_dir=build_dir)
    return str(path), Path(path).read_bytes()


def test_four_processes_asking_for_one_container_get_one_whole_file(tmp_path, monkeypatch):
    monkeypatch.setenv("ZIG_GLOBAL_CACHE_DIR", str(toolchain.zig_cache_dir()))  # the warm cache, for the workers
    with ProcessPoolExecutor(4, mp_context=get_context("spawn")) as pool:
        got = list(pool.map(_container, [tmp_path] * 4))
    assert len(set(got)) == 1
    assert zipfile.ZipFile(got[0][0]).testzip() is None
    assert not [p for p in tmp_path.rglob("*") if p.name.endswith((".part", ".partial.fmu"))]


def test_zig_caches_are_set_for_the_compiler(monkeypatch, tmp_path):
    monkeypatch.delenv("ZIG_GLOBAL_CACHE_DIR", raising=False)
    monkeypatch.delenv("ZIG_LOCAL_CACHE_DIR", raising=False)
    monkeypatch.setenv("PSMC_BUILD_DIR", str(tmp_path / "b"))
    env = toolchain.zig_env()
    assert env["ZIG_GLOBAL_CACHE_DIR"] == env["ZIG_LOCAL_CACHE_DIR"] == str(tmp_path / "b" / "zig-cache")
    monkeypatch.setenv("ZIG_GLOBAL_CACHE_DIR", str(tmp_path / "mine"))
    assert toolchain.zig_env()["ZIG_GLOBAL_CACHE_DIR"] == str(tmp_path / "mine")


def test_build_dir_env_variable_wins(monkeypatch, tmp_path):
    monkeypatch.setenv("PSMC_BUILD_DIR", str(tmp_path / "mine"))
    assert toolchain.default_build_dir() == tmp_path / "mine"


def test_build_dir_is_beside_the_sources_when_writable(monkeypatch):
    monkeypatch.delenv("PSMC_BUILD_DIR", raising=False)
    monkeypatch.setattr(toolchain.os, "access", lambda path, mode: True)
    assert toolchain.default_build_dir() == toolchain.FMUS_DIR.parent / "build" / "fmus"


def test_build_dir_falls_back_to_the_user_cache_when_read_only(monkeypatch, tmp_path):
    monkeypatch.delenv("PSMC_BUILD_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(toolchain.os, "access", lambda path, mode: False)
    assert toolchain.default_build_dir() == tmp_path / "cache" / "psmc-cosim" / toolchain.__version__ / "fmus"
