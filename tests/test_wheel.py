"""The package as a user installs it: a wheel, a throwaway virtual environment, an empty folder.

The dependencies come from this environment's site-packages (a ``.pth`` file in the new
environment points at them), so the test needs no network; the package itself comes from
the wheel only: the checkout is not on the new environment's path. The commands run with a
PATH that holds no C compiler (the new environment's bin and a folder of a few basic tools)
and a read-only HOME (nothing but matplotlib's cache lands there): zig from the ziglang wheel is the only compiler. The builds share this
session's warm zig cache (ZIG_GLOBAL_CACHE_DIR, as CI would) but for the first simulate,
whose zig cache starts empty inside the package's build folder.
"""
import os
import shutil
import site
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest
from fmpy.validation import validate_fmu

from psmc_cosim.building.toolchain import PLATFORMS, zig_cache_dir
from psmc_cosim.building.components import COMPONENTS

ROOT = Path(__file__).resolve().parent.parent
BASIC_TOOLS = ("sh", "env", "cat", "ls", "rm", "mkdir", "uname")  # no cc, gcc, clang
COMPILERS = ("cc", "gcc", "clang", "c99", "x86_64-linux-gnu-gcc", "x86_64-w64-mingw32-gcc", "aarch64-linux-gnu-gcc")


def _run(cmd, cwd, env=None, timeout=600):
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"{cmd} exited {proc.returncode}:\n{proc.stdout}\n{proc.stderr}"
    return proc


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist")
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", out, ROOT], cwd=out)
    (path,) = out.glob("psmc_cosim-*.whl")
    return path


@pytest.fixture(scope="module")
def venv(tmp_path_factory, wheel):
    """A virtual environment with the wheel installed, and a user environment for its commands
    (HOME and the cache in temporary folders, no PSMC_BUILD_DIR, no PYTHONPATH)."""
    root = tmp_path_factory.mktemp("venv")
    _run([sys.executable, "-m", "venv", "--without-pip", root / "env"], cwd=root)
    python = root / "env" / "bin" / "python"
    purelib = Path(_run([python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"], cwd=root)
                   .stdout.strip())
    (purelib / "outer_dependencies.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    _run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "-q", wheel], cwd=root)
    tools = root / "tools"
    tools.mkdir()
    for name in BASIC_TOOLS:
        if shutil.which(name):
            (tools / name).symlink_to(shutil.which(name))
    home = root / "home"
    home.mkdir(mode=0o555)  # read-only (for anyone but root: the test checks it stays empty)
    env = {k: v for k, v in os.environ.items()
           if k not in ("PSMC_BUILD_DIR", "PYTHONPATH", "VIRTUAL_ENV", "CC", "ZIG_LOCAL_CACHE_DIR")}
    env.update(HOME=str(home), XDG_CACHE_HOME=str(home / ".cache"), ZIG_GLOBAL_CACHE_DIR=str(zig_cache_dir()),
               PATH=f"{python.parent}{os.pathsep}{tools}")
    assert [c for c in COMPILERS if shutil.which(c, path=env["PATH"])] == []
    yield python, env
    # nothing of zig or psmc-cosim in HOME (matplotlib keeps its font cache there when it may)
    assert [f for f in home.rglob("*") if f.is_file() and "matplotlib" not in f.parts] == []


def test_wheel_carries_every_fmu_source_and_template(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for name in COMPONENTS:
        assert f"psmc_cosim/fmus/{name}/component.toml" in names
        assert f"psmc_cosim/fmus/{name}/model.c" in names
    for f in ("fmi/instance.c", "fmi/variables.c", "fmi/fmu_state.c", "fmi/instance.h", "fmi/fmi2Functions.c",
              "fmi/fmi3Functions.c", "plant_models/plant_model.h"):
        assert f"psmc_cosim/fmus/{f}" in names
    assert {"psmc_cosim/templates/fmi2.xml.j2", "psmc_cosim/templates/fmi3.xml.j2"} <= names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)


def test_installed_package_is_the_wheel_not_the_checkout(venv, tmp_path):
    python, env = venv
    out = _run([python, "-c", "import psmc_cosim.building.components as c; print(c.__file__); print(c.FMUS_DIR)"],
               cwd=tmp_path, env=env).stdout.split()
    assert not Path(out[0]).is_relative_to(ROOT), out
    assert Path(out[1]) == Path(out[0]).parents[1] / "fmus"


def test_build_from_an_empty_folder_gives_valid_fmus_for_every_platform(venv, tmp_path):
    python, env = venv
    proc = _run(["psmc", "build", "--out", "fm"], cwd=tmp_path, env=env)
    expected = tuple(PLATFORMS)
    assert f"platforms: {', '.join(expected)}" in proc.stdout
    for version in (2, 3):
        for name in COMPONENTS:
            fmu = tmp_path / "fm" / f"fmi{version}" / f"{name}.fmu"
            names = zipfile.ZipFile(fmu).namelist()
            for p in expected:
                folder = PLATFORMS[p].binary_dir(version)
                if folder:
                    assert f"binaries/{folder}/{name}{PLATFORMS[p].suffix}" in names, (fmu, p)
            assert validate_fmu(str(fmu)) == [], fmu
            check = subprocess.run([Path(sys.executable).parent / "fmutool", "-input", str(fmu), "-check"], capture_output=True, text=True)
            assert check.returncode == 0 and "No semantic error" in check.stdout + check.stderr, check.stdout


def test_simulate_from_an_empty_folder_builds_the_host_platform_into_the_package(venv, tmp_path):
    python, env = venv
    env = {k: v for k, v in env.items() if k != "ZIG_GLOBAL_CACHE_DIR"}  # zig's cache starts empty
    proc = _run(["psmc", "simulate", "sine", "--step", "1e-5", "--stop", "0.01", "--out", "sine.csv"],
                cwd=tmp_path, env=env)
    assert "1001 rows" in proc.stdout
    lines = (tmp_path / "sine.csv").read_text().splitlines()
    assert lines[0].startswith('"time",') and len(lines) == 1002
    where = Path(_run([python, "-c", "from psmc_cosim.building.build import DEFAULT_BUILD_DIR as d; print(d)"],
                      cwd=tmp_path, env=env).stdout.strip())
    assert not where.is_relative_to(env["HOME"])
    binaries = [n for n in zipfile.ZipFile(where / "fmi3" / "PSMC.fmu").namelist() if n.startswith("binaries/")]
    assert binaries == ["binaries/x86_64-linux/PSMC.so"]  # the host's alone: no wait for the others
    assert (where / "zig-cache").is_dir()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sine.csv"]


def test_quick_report_from_an_empty_folder(venv, tmp_path):
    python, env = venv
    proc = _run(["psmc", "report", "--quick", "--no-progress", "--out", "page.html"], cwd=tmp_path, env=env)
    assert "report: " in proc.stdout and "page.html" in proc.stdout
    html = (tmp_path / "page.html").read_text()
    assert html.lstrip().lower().startswith("<!doctype html") and "</html>" in html


def test_export_from_an_empty_folder(venv, tmp_path):
    python, env = venv
    _run(["psmc", "export", "sine", "--out", "exp", "--crosscheck-stop", "0.001"], cwd=tmp_path, env=env)
    assert zipfile.is_zipfile(tmp_path / "exp" / "sine.ssp")
    assert zipfile.is_zipfile(tmp_path / "exp" / "sine_container.fmu")


def test_sweep_of_a_shipped_spec_from_an_empty_folder(venv, tmp_path):
    """The robustness specs travel in the wheel, and psmc sweep runs one on a local Dask cluster."""
    python, env = venv
    where = _run([python, "-c", "from psmc_cosim.report import robustness as r; print(r.spec_path('gains_tracking'))"],
                 cwd=tmp_path, env=env).stdout.strip()
    assert not Path(where).is_relative_to(ROOT) and Path(where).is_file()
    text = Path(where).read_text().replace("stop = 1.2", "stop = 0.05")
    (tmp_path / "small.toml").write_text(text)
    proc = _run(["psmc", "sweep", "small.toml", "--out", "rows.parquet", "--workers", "1", "--no-progress"],
                cwd=tmp_path, env=env)
    assert "sweep: 9 runs (0 diverged or failed)" in proc.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rows.parquet", "small.toml"]


def test_sdist_carries_the_sources_and_builds_the_same_wheel(tmp_path, wheel):
    _run([sys.executable, "-m", "hatchling", "build", "-t", "sdist", "-d", tmp_path], cwd=ROOT)
    (sdist,) = tmp_path.glob("psmc_cosim-*.tar.gz")
    with tarfile.open(sdist) as tf:
        names = {n.split("/", 1)[1] for n in tf.getnames() if "/" in n}
    assert {"LICENSE", "README.md", "pyproject.toml", "psmc_cosim/templates/fmi3.xml.j2"} <= names
    assert {f"fmus/{name}/component.toml" for name in COMPONENTS} <= names
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", tmp_path, sdist],
         cwd=tmp_path)
    (rebuilt,) = tmp_path.glob("psmc_cosim-*.whl")
    assert sorted(zipfile.ZipFile(rebuilt).namelist()) == sorted(zipfile.ZipFile(wheel).namelist())
