"""The foreign binaries of the FMUs (all built by zig), run and inspected.

benchmarks/floor.c, the portable C master, is compiled by zig for each platform and runs
the sine closed loop of the Reference, PSMC and Plant FMUs: the Windows x64 DLLs under
wine, the Linux aarch64 shared objects under qemu-aarch64 (with Debian's aarch64 glibc as
its sysroot: the FMUs and the host link glibc dynamically). With k = 0 (no switching) the
final q, p and s equal the Linux x86-64 run's to 1e-12 relative; with the paper's k = 1e5
the sign function amplifies any last-bit difference of the C libraries' sin, so only the
max tracking error and sup |s| (t >= 0.5 s) are compared, within 1 %. When gcc is on the
machine, the zig-built Linux x86-64 FMUs are compared with gcc-built ones: equal to the
last bit with k = 0 and k = 1e5.

The DLLs export exactly the functions of the FMI headers and import only KERNEL32 and the
Universal C runtime (api-ms-win-crt-*); the aarch64 shared objects export exactly those
functions too and need no glibc newer than 2.17. The macOS dylibs cannot run here: they
are inspected (architecture, exports, imports, undefined symbols, install name, minimum
macOS) with LLVM's llvm-objdump and llvm-nm.

A missing tool (wine, qemu, the aarch64 sysroot, llvm) skips a test with the reason; in CI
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

from psmc_cosim.building.build import build_fmu
from psmc_cosim.building.toolchain import PLATFORMS, compile_program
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
OBJDUMP, NM = "llvm-objdump", "llvm-nm"  # Debian package llvm
WINDOWS_DLL = re.compile(r"(kernel32|api-ms-win-crt-[\w-]+)\.dll", re.IGNORECASE)
GLIBC_MAX = (2, 17)  # the manylinux2014 level
DARWIN = ("x86_64-darwin", "aarch64-darwin")
MACHO_CPU = {"x86_64-darwin": "X86_64", "aarch64-darwin": "ARM64"}
LIBSYSTEM = "/usr/lib/libSystem.B.dylib"
# Symbols zig's Mach-O linker defines in every dylib beside the program's own exports.
MACHO_LINKER_SYMBOLS = {"__mh_dylib_header", "___dso_handle"}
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
    """floor.c built by zig for ``platform`` (the same toolchain as the FMUs)."""
    exe = out / ("floor.exe" if PLATFORMS[platform].suffix == ".dll" else "floor")
    return compile_program([FLOOR_C], exe, platform)


def _runner(platform, request):
    """(command prefix, environment, how the host spells a path) to run a host of `platform`."""
    if platform == "x86_64-windows":
        return [wine_loader()], request.getfixturevalue("wine_env"), lambda p: f"Z:{p}"
    if platform == "aarch64-linux":
        qemu = need_tool("qemu-aarch64", "qemu-user")
        need((QEMU_SYSROOT / "lib" / "ld-linux-aarch64.so.1").is_file(),
             f"no aarch64 glibc in {QEMU_SYSROOT} (Debian package libc6-arm64-cross)")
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
    member = f"binaries/{target.binary_dir(version)}/{name}{target.suffix}"
    with zipfile.ZipFile(fmu_paths[name, version]) as zf:
        zf.extract(member, tmp_path)
    return tmp_path / member


def _llvm(tool, *args):
    path = need_tool(tool, "llvm")
    return subprocess.run([path, *map(str, args)], capture_output=True, text=True, check=True).stdout


def _export_names(objdump):
    """The names of the Export Table of `llvm-objdump -p`: the last word of each row under its header."""
    table = re.search(r"^Export Table:.*?^ +Ordinal +RVA +Name\n(.*?)(?:\n\s*\n|\Z)", objdump, re.M | re.S)
    assert table, "no Export Table in the llvm-objdump output"
    return {row.split()[-1] for row in table.group(1).splitlines() if row.strip()}


@pytest.mark.parametrize("name,version", [(n, v) for n in COMPONENTS for v in (2, 3)])
def test_dll_exports_exactly_the_fmi_functions(tmp_path, fmu_paths, name, version):
    dll = _binary(tmp_path, fmu_paths, name, version, "x86_64-windows")
    assert _export_names(_llvm(OBJDUMP, "-p", dll)) == header_functions(version)


@pytest.mark.parametrize("name,version", [(n, v) for n in COMPONENTS for v in (2, 3)])
def test_dll_imports_only_kernel32_and_the_c_runtime(tmp_path, fmu_paths, name, version):
    dll = _binary(tmp_path, fmu_paths, name, version, "x86_64-windows")
    imports = re.findall(r"DLL Name: (\S+)", _llvm(OBJDUMP, "-p", dll))
    assert imports, "the DLL imports nothing: llvm-objdump output not understood"
    assert [d for d in imports if not WINDOWS_DLL.fullmatch(d)] == [], imports


@pytest.mark.parametrize("name", COMPONENTS)
def test_aarch64_exports_exactly_the_fmi_functions(tmp_path, fmu_paths, name):
    so = _binary(tmp_path, fmu_paths, name, 3, "aarch64-linux")
    out = _llvm(NM, "-D", "--defined-only", so)
    assert {line.split()[-1] for line in out.splitlines() if " T " in line} == header_functions(3)


@pytest.mark.parametrize("platform,version", [("x86_64-linux", 2), ("aarch64-linux", 3)])
@pytest.mark.parametrize("name", COMPONENTS)
def test_linux_binaries_need_no_glibc_newer_than_2_17(tmp_path, fmu_paths, name, platform, version):
    so = _binary(tmp_path, fmu_paths, name, version, platform)
    versions = {tuple(int(x) for x in v.split(".")) for v in re.findall(r"GLIBC_([\d.]+)", _llvm(OBJDUMP, "-T", so))}
    assert versions and max(versions) <= GLIBC_MAX, sorted(versions)


def _darwin_cases():
    return [(n, v, p) for n in COMPONENTS for v in (2, 3) for p in DARWIN if PLATFORMS[p].supports(v)]


@pytest.mark.parametrize("name,version,platform", _darwin_cases())
def test_dylib_is_a_macos_11_library_of_its_architecture_named_by_rpath(tmp_path, fmu_paths, name, version, platform):
    dylib = _binary(tmp_path, fmu_paths, name, version, platform)
    header = _llvm(OBJDUMP, "--macho", "--private-header", dylib).splitlines()
    assert header[-1].split()[1:5] == [MACHO_CPU[platform], "ALL", "0x00", "DYLIB"], header
    commands = _llvm(OBJDUMP, "--macho", "--private-headers", dylib)
    build_version = re.search(r"cmd LC_BUILD_VERSION\n.*?platform (\w+)\n.*?minos ([\d.]+)", commands, re.S)
    assert build_version and build_version.groups() == ("macos", "11.0"), commands
    assert _llvm(OBJDUMP, "--macho", "--dylib-id", dylib).split()[-1] == f"@rpath/{name}.dylib"
    if platform == "aarch64-darwin":  # Apple silicon loads only signed code: zig signs ad hoc
        assert "cmd LC_CODE_SIGNATURE" in commands


@pytest.mark.parametrize("name,version,platform", _darwin_cases())
def test_dylib_exports_exactly_the_fmi_functions(tmp_path, fmu_paths, name, version, platform):
    dylib = _binary(tmp_path, fmu_paths, name, version, platform)
    trie = _llvm(OBJDUMP, "--macho", "--exports-trie", dylib).split("Exports trie:")[1]
    exports = {line.split()[-1] for line in trie.splitlines() if line.strip()}
    assert exports - MACHO_LINKER_SYMBOLS == {f"_{f}" for f in header_functions(version)}


@pytest.mark.parametrize("name,version,platform", _darwin_cases())
def test_dylib_imports_libsystem_alone_and_every_undefined_symbol_from_it(tmp_path, fmu_paths, name, version,
                                                                         platform):
    dylib = _binary(tmp_path, fmu_paths, name, version, platform)
    used = _llvm(OBJDUMP, "--macho", "--dylibs-used", dylib).splitlines()[1:]
    assert [line.split()[0] for line in used] == [f"@rpath/{name}.dylib", LIBSYSTEM], used
    undefined = [line for line in _llvm(NM, "-m", "--undefined-only", dylib).splitlines() if line.strip()]
    assert undefined, "no undefined symbol: llvm-nm output not understood"
    assert [line for line in undefined if not line.endswith("(from libSystem)")] == []


# ---------------------------------------------------------------- zig against gcc
def _gcc_fmus(tmp_path):
    gcc = shutil.which("gcc")
    if not gcc:
        pytest.skip("gcc not found: the zig-against-gcc comparison runs only where gcc is installed")
    root = tmp_path / "gcc-fmi3"
    for name in MODELS:
        fmu = build_fmu(name, 3, tmp_path / "gcc", platforms=[NATIVE], compiler="system")
        with zipfile.ZipFile(fmu) as zf:
            zf.extractall(root / name)
    return root


@pytest.fixture(scope="module")
def gcc_extracted(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setenv("CC", "gcc")
    try:
        return _gcc_fmus(tmp_path_factory.mktemp("gcc"))
    finally:
        mp.undo()


@pytest.mark.parametrize("k", [0.0, 1e5])
def test_zig_and_gcc_builds_are_equal_to_the_last_bit(floor_run, gcc_extracted, tmp_path_factory, k):
    host = _compile_host(NATIVE, tmp_path_factory.mktemp("host-gcc-run"))
    cmd = [str(host), "--k", repr(k), "3", str(gcc_extracted), str(STEPS)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=RUN_TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    gcc = {key: float(value) for key, value in (line.split() for line in proc.stdout.splitlines())}
    zig, _ = floor_run(NATIVE, 3, k)
    keys = ("q", "p", "s", "max_e1", "sup_s")
    print(f"\nk = {k:g}: " + ", ".join(f"{key} zig {zig[key]!r} gcc {gcc[key]!r}" for key in keys))
    assert [gcc[key] for key in keys] == [zig[key] for key in keys]
