"""The foreign binaries of the FMUs, run and inspected.

benchmarks/floor.c, the portable C master, is compiled for each platform and runs the
sine closed loop of the Reference, PSMC and Plant FMUs: the Windows x64 DLLs under wine,
the Linux aarch64 shared objects under qemu-aarch64. With k = 0 (no switching) the final
q, p and s equal the Linux x86-64 run's to 1e-12 relative; with the paper's k = 1e5 the
sign function amplifies any last-bit difference of the C libraries' sin, so only the max
tracking error and sup |s| (t >= 0.5 s) are compared, within 1 %.

The DLLs export exactly the functions of the FMI headers and import only Windows' own
DLLs; the aarch64 shared objects export exactly those functions too.

A missing tool (compiler, wine, qemu, objdump, nm) skips a test with the reason; in CI
(CI=true) it fails it instead.
"""
import os
import re
import shutil
import subprocess
import time
import zipfile
from pathlib import Path

import pytest

from psmc_cosim.building.build import FMI_HEADERS, PLATFORMS
from psmc_cosim.building.components import COMPONENTS

from fmi_headers import header_functions

FLOOR_C = Path(__file__).resolve().parent.parent / "benchmarks" / "floor.c"
MODELS = ("Reference", "PSMC", "Plant")
NATIVE = "x86_64-linux"
STEPS = 100_000  # 1 s of simulated time at h = 1e-5
RUN_TIMEOUT = 300
K0_RTOL = 1e-12
PAPER_K_RTOL = 0.01
QEMU_SYSROOT = Path("/usr/aarch64-linux-gnu")
MINGW_OBJDUMP = "x86_64-w64-mingw32-objdump"
AARCH64_NM = "aarch64-linux-gnu-nm"
WINDOWS_DLL = re.compile(r"(kernel32|msvcrt|api-ms-win-[\w-]+)\.dll", re.IGNORECASE)
# (platform, FMI version) run under emulation
FOREIGN = [("x86_64-windows", 2), ("x86_64-windows", 3), ("aarch64-linux", 3)]


def need(ok, reason):
    """Skip the test when `ok` is false, unless in CI (CI=true), where it fails instead."""
    if ok:
        return
    if os.environ.get("CI") == "true":
        pytest.fail(f"{reason} (CI=true: the tool must be installed)")
    pytest.skip(reason)


def need_tool(name, package):
    path = shutil.which(name)
    need(path, f"{name} not found (Debian package {package})")
    return path


def wine_loader():
    """wine on PATH, else wine64, else Debian's /usr/lib/wine/wine64."""
    found = shutil.which("wine") or shutil.which("wine64")
    fallback = Path("/usr/lib/wine/wine64")
    path = found or (str(fallback) if fallback.is_file() else None)
    need(path, "wine not found: neither wine nor wine64 on PATH nor /usr/lib/wine/wine64 (Debian package wine64)")
    return path


def rel_diff(a, b):
    return 0.0 if a == b else abs(a - b) / max(abs(a), abs(b))


@pytest.fixture(scope="session")
def extracted(fmu_dir, tmp_path_factory):
    """The Reference, PSMC and Plant FMUs of both versions, extracted into DIR/fmi{v}/NAME."""
    root = tmp_path_factory.mktemp("extracted")
    for v in (2, 3):
        for name in MODELS:
            with zipfile.ZipFile(fmu_dir / f"fmi{v}" / f"{name}.fmu") as zf:
                zf.extractall(root / f"fmi{v}" / name)
    return root


@pytest.fixture(scope="session")
def wine_env(tmp_path_factory):
    """The environment for wine with a fresh prefix, created once (its first start takes ~10 s)."""
    loader = wine_loader()
    env = {**os.environ, "WINEPREFIX": str(tmp_path_factory.mktemp("wineprefix")), "WINEDEBUG": "-all"}
    proc = subprocess.run([loader, "wineboot", "--init"], env=env, capture_output=True, text=True,
                          timeout=RUN_TIMEOUT)
    assert proc.returncode == 0, f"wineboot --init failed:\n{proc.stdout}{proc.stderr}"
    return env


def _compile_host(platform, out):
    target = PLATFORMS[platform]
    cc = target.compiler()
    need(cc, f"no compiler for {platform} ({' or '.join(target.compilers)}; Debian package {target.debian_package})")
    exe = out / ("floor.exe" if target.suffix == ".dll" else "floor")
    libs = ["-static-libgcc"] if target.suffix == ".dll" else ["-ldl"]
    cmd = [cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{FMI_HEADERS}", str(FLOOR_C), "-o", str(exe),
           *libs]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, f"compiling floor.c for {platform} failed:\n{proc.stderr}"
    return exe


def _runner(platform, request):
    """(command prefix, environment, how the host spells a path) to run a host of `platform`."""
    if platform == "x86_64-windows":
        return [wine_loader()], request.getfixturevalue("wine_env"), lambda p: f"Z:{p}"
    if platform == "aarch64-linux":
        qemu = need_tool("qemu-aarch64", "qemu-user")
        need(QEMU_SYSROOT.is_dir(), f"no aarch64 sysroot {QEMU_SYSROOT} (Debian package libc6-dev-arm64-cross)")
        return [qemu, "-L", str(QEMU_SYSROOT)], None, str
    return [], None, str


@pytest.fixture(scope="session")
def floor_run(request, extracted, tmp_path_factory):
    """run(platform, version, k) -> the host's output {name: float} and its wall time, cached."""
    hosts, results = {}, {}

    def run(platform, version, k):
        if (platform, version, k) in results:
            return results[platform, version, k]
        prefix, env, spell = _runner(platform, request)
        if platform not in hosts:
            hosts[platform] = _compile_host(platform, tmp_path_factory.mktemp(f"host-{platform}"))
        binaries = PLATFORMS[platform].binary_dir(version)
        cmd = [*prefix, str(hosts[platform]), "--binaries", binaries, "--k", repr(k), str(version),
               spell(extracted / f"fmi{version}"), str(STEPS)]
        start = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=RUN_TIMEOUT)
        wall = time.perf_counter() - start
        assert proc.returncode == 0, f"{' '.join(cmd)} failed:\n{proc.stdout}{proc.stderr}"
        out = {key: float(value) for key, value in (line.split() for line in proc.stdout.splitlines())}
        results[platform, version, k] = out, wall
        return out, wall

    return run


def _compare(floor_run, platform, version, k, keys, rtol):
    (foreign, wall), (native, _) = floor_run(platform, version, k), floor_run(NATIVE, version, k)
    diffs = {key: rel_diff(foreign[key], native[key]) for key in keys}
    text = ", ".join(f"{key} {foreign[key]:.17g} vs {native[key]:.17g} (rel. diff {diffs[key]:.3g})" for key in keys)
    print(f"\n{platform} FMI {version}, k = {k:g}, {STEPS} steps in {wall:.2f} s wall: {text}")
    assert all(d <= rtol for d in diffs.values()), f"{platform} FMI {version}, k = {k:g}, tolerance {rtol:g}: {text}"


@pytest.mark.parametrize("platform,version", FOREIGN)
def test_final_state_without_switching_matches_native(floor_run, platform, version):
    _compare(floor_run, platform, version, 0.0, ("q", "p", "s"), K0_RTOL)


@pytest.mark.parametrize("platform,version", FOREIGN)
def test_tracking_with_the_paper_gain_matches_native(floor_run, platform, version):
    _compare(floor_run, platform, version, 1e5, ("max_e1", "sup_s"), PAPER_K_RTOL)


def _binary(tmp_path, fmu_paths, name, version, platform):
    target = PLATFORMS[platform]
    need(target.compiler(), f"no compiler for {platform}: the FMUs have no {platform} binary "
                            f"(Debian package {target.debian_package})")
    member = f"binaries/{target.binary_dir(version)}/{name}{target.suffix}"
    with zipfile.ZipFile(fmu_paths[name, version]) as zf:
        zf.extract(member, tmp_path)
    return tmp_path / member


def _objdump(dll):
    tool = need_tool(MINGW_OBJDUMP, "binutils-mingw-w64-x86-64")
    return subprocess.run([tool, "-p", str(dll)], capture_output=True, text=True, check=True).stdout


def _export_names(objdump):
    """The names in the [Ordinal/Name Pointer] Table of `objdump -p`: the last word of each row."""
    table = re.search(r"^\[Ordinal/Name Pointer\] Table.*?\n(.*?)(?:\n\s*\n|\Z)", objdump, re.M | re.S)
    assert table, "no [Ordinal/Name Pointer] Table in the objdump output"
    return {row.split()[-1] for row in table.group(1).splitlines() if row.strip().startswith("[")}


@pytest.mark.parametrize("name,version", [(n, v) for n in COMPONENTS for v in (2, 3)])
def test_dll_exports_exactly_the_fmi_functions(tmp_path, fmu_paths, name, version):
    dll = _binary(tmp_path, fmu_paths, name, version, "x86_64-windows")
    assert _export_names(_objdump(dll)) == header_functions(version)


@pytest.mark.parametrize("name,version", [(n, v) for n in COMPONENTS for v in (2, 3)])
def test_dll_imports_only_windows_dlls(tmp_path, fmu_paths, name, version):
    dll = _binary(tmp_path, fmu_paths, name, version, "x86_64-windows")
    imports = re.findall(r"DLL Name: (\S+)", _objdump(dll))
    assert imports, "the DLL imports nothing: objdump output not understood"
    assert [d for d in imports if not WINDOWS_DLL.fullmatch(d)] == [], imports


@pytest.mark.parametrize("name", COMPONENTS)
def test_aarch64_exports_exactly_the_fmi_functions(tmp_path, fmu_paths, name):
    so = _binary(tmp_path, fmu_paths, name, 3, "aarch64-linux")
    nm = need_tool(AARCH64_NM, "binutils-aarch64-linux-gnu")
    out = subprocess.run([nm, "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True).stdout
    assert {line.split()[-1] for line in out.splitlines() if " T " in line} == header_functions(3)
