"""``psmc build``: platforms, where FMUs go, and no half-written FMU."""
import zipfile

import pytest

from psmc_cosim.building import build
from psmc_cosim.cli import main
from psmc_cosim.errors import BuildError


def _hide_compiler(monkeypatch, hidden):
    real = build.shutil.which
    monkeypatch.setattr(build.shutil, "which", lambda name: None if name == hidden else real(name))


def test_unknown_platform_exits_2_naming_the_allowed_ones(tmp_path, capsys):
    assert main(["build", "--out", str(tmp_path), "--platforms", "x86_64-linux,sparc-solaris"]) == 2
    err = capsys.readouterr().err
    assert "sparc-solaris" in err and "x86_64-linux, x86_64-windows, aarch64-linux" in err
    assert err.count("\n") == 1
    assert not (tmp_path / "fmi2").exists() and not (tmp_path / "fmi3").exists()


def test_requested_platform_without_compiler_exits_2_naming_the_debian_package(tmp_path, monkeypatch, capsys):
    _hide_compiler(monkeypatch, "x86_64-w64-mingw32-gcc")
    assert main(["build", "--out", str(tmp_path), "--platforms", "x86_64-windows"]) == 2
    err = capsys.readouterr().err
    assert "x86_64-windows" in err and "gcc-mingw-w64-x86-64" in err
    assert not (tmp_path / "fmi3").exists()


def test_default_build_skips_a_platform_without_compiler_and_says_so(tmp_path, monkeypatch, capsys):
    _hide_compiler(monkeypatch, "aarch64-linux-gnu-gcc")
    assert main(["build", "--out", str(tmp_path), "--fmi", "3"]) == 0
    captured = capsys.readouterr()
    assert "skipped aarch64-linux" in captured.err and "gcc-aarch64-linux-gnu" in captured.err
    names = zipfile.ZipFile(tmp_path / "fmi3" / "PSMC.fmu").namelist()
    assert "binaries/x86_64-linux/PSMC.so" in names
    assert not any(n.startswith("binaries/aarch64-linux/") for n in names)


def test_fmi2_has_no_aarch64_folder(tmp_path):
    with pytest.raises(BuildError, match="FMI 2"):
        build.build_fmu("Plant", 2, tmp_path, platforms=["aarch64-linux"])


def test_failed_build_leaves_the_previous_fmu_untouched(tmp_path, monkeypatch):
    target = build.build_fmu("Reference", 3, tmp_path, platforms=["x86_64-linux"])
    before = target.read_bytes()

    def broken(name, version, platform_name, root, c_names):
        raise BuildError(f"compiling {name} failed")

    monkeypatch.setattr(build, "_compile", broken)
    with pytest.raises(BuildError):
        build.build_fmu("Reference", 3, tmp_path, platforms=["x86_64-linux"])
    assert target.read_bytes() == before
    assert sorted(p.name for p in target.parent.iterdir()) == ["Reference.fmu", "Reference.sha"]


def test_interrupted_archive_is_never_the_fmu(tmp_path, monkeypatch):
    target = build.build_fmu("Reference", 3, tmp_path, platforms=["x86_64-linux"])
    before = target.read_bytes()

    def failing_write(self, *args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(zipfile.ZipFile, "write", failing_write)
    with pytest.raises(OSError):
        build.build_fmu("Reference", 3, tmp_path, platforms=["x86_64-linux"])
    assert target.read_bytes() == before
    assert not list(tmp_path.rglob("*.part"))


def test_build_dir_env_variable_wins(monkeypatch, tmp_path):
    monkeypatch.setenv("PSMC_BUILD_DIR", str(tmp_path / "mine"))
    assert build.default_build_dir() == tmp_path / "mine"


def test_build_dir_is_beside_the_sources_when_writable(monkeypatch):
    monkeypatch.delenv("PSMC_BUILD_DIR", raising=False)
    monkeypatch.setattr(build.os, "access", lambda path, mode: True)
    assert build.default_build_dir() == build.FMUS_DIR.parent / "build" / "fmus"


def test_build_dir_falls_back_to_the_user_cache_when_read_only(monkeypatch, tmp_path):
    monkeypatch.delenv("PSMC_BUILD_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(build.os, "access", lambda path, mode: False)
    assert build.default_build_dir() == tmp_path / "cache" / "psmc-cosim" / build.__version__ / "fmus"

