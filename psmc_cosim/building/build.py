"""Build the FMUs: generate config.h and modelDescription.xml from each component's
declaration, compile the shared FMI layer and the model for every platform with zig's C
compiler (PyPI's ``ziglang``: one toolchain in a wheel cross-compiles Linux, Windows and
macOS binaries), or with the machine's own compiler for its native platform, and zip
binaries, sources and model description into FMI 2.0 and FMI 3.0 FMUs.

The binary inside each FMU is compiled from exactly the files shipped in its
``sources/`` folder. A build is byte-for-byte reproducible: no debug information, no
build id, stripped DLLs, an install name without a path for the dylibs, and an archive
whose members, order, timestamps and permissions depend on nothing but the sources.

Many commands share one build folder: one process builds a given FMU while the others
wait for it (a file lock beside it), the archive and its stamp are written under names
unique to the process and renamed into place whole, and the stamp holds the archive's
SHA-256, so that a build killed half-way is never taken for a finished one.
"""
from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import zipfile
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import fmpy
import jinja2
from filelock import FileLock

from .. import __version__
from .components import COMPONENTS, FMUS_DIR, format_number, load
from ..errors import BuildError

FMI_LAYER = FMUS_DIR / "fmi"
FMI_HEADERS = Path(fmpy.__file__).parent / "c-code"
# -ffp-contract=off: no fused multiply-adds (gcc fuses them on aarch64 by default), so that
# every platform's binary computes the same doubles. -g0: no debug information (it holds paths).
CFLAGS = ["-std=c99", "-O2", "-shared", "-g0", "-fvisibility=hidden", "-ffp-contract=off",
          "-Wall", "-Wextra", "-Werror"]
COMPILERS = ("zig", "system")
ZIP_DATE = (1980, 1, 1, 0, 0, 0)  # the earliest date a zip archive can hold
ZIG_MODULE = "ziglang"  # run as ``python -m ziglang cc``


@dataclass(frozen=True)
class Platform:
    """A binary platform of the FMUs: its FMI 3 name, FMI 2 folder (None: FMI 2 defines
    none), zig's target (with the oldest OS it supports: glibc 2.17, macOS 11.0), the
    shared-library suffix and the extra flags ({name}: the model identifier)."""
    name: str
    fmi2_dir: str | None
    zig_target: str
    suffix: str
    flags: tuple[str, ...]
    system_flags: tuple[str, ...] = ()

    def binary_dir(self, version):
        return self.name if version == 3 else self.fmi2_dir

    def supports(self, version):
        return self.binary_dir(version) is not None

    def link_flags(self, name, compiler):
        own = self.system_flags if compiler == "system" else ()
        return [f.format(name=name) for f in (*self.flags, *own)]


_LINUX = ("-fPIC", "-Wl,--build-id=none")
# An install name without the build path; the loader finds the dylib by @rpath.
_DARWIN = ("-Wl,-install_name,@rpath/{name}.dylib",)
PLATFORMS = {p.name: p for p in (
    Platform("x86_64-linux", "linux64", "x86_64-linux-gnu.2.17", ".so", _LINUX),
    Platform("aarch64-linux", None, "aarch64-linux-gnu.2.17", ".so", _LINUX),
    # -s: no symbol table (it would hold a time stamp and paths); imports KERNEL32 and the UCRT.
    Platform("x86_64-windows", "win64", "x86_64-windows-gnu", ".dll", ("-s",), ("-static-libgcc",)),
    Platform("x86_64-darwin", "darwin64", "x86_64-macos.11.0", ".dylib", _DARWIN,
             ("-mmacosx-version-min=11.0",)),
    Platform("aarch64-darwin", None, "aarch64-macos.11.0", ".dylib", _DARWIN, ("-mmacosx-version-min=11.0",)),
)}


def native_platform():
    """This machine's platform in FMI 3 notation, e.g. x86_64-linux."""
    machine = {"amd64": "x86_64", "arm64": "aarch64"}.get(platform.machine().lower(), platform.machine().lower())
    return f"{machine}-{'windows' if sys.platform == 'win32' else sys.platform}"


def host_platforms():
    """The platforms that commands which only run FMUs build: this machine's alone."""
    native = native_platform()
    if native not in PLATFORMS:
        raise BuildError(f"this machine ({native}) is none of the platforms {', '.join(PLATFORMS)}")
    return (native,)


def system_compiler():
    """The machine's own C compiler for its native platform: $CC if set (BuildError if it is
    not found), else the first of cc, gcc and clang on PATH; None if none."""
    if os.environ.get("CC"):
        found = shutil.which(os.environ["CC"])
        if not found:
            raise BuildError(f"CC={os.environ['CC']} is not found: set CC to an installed C compiler or unset it")
        return found
    return next((shutil.which(c) for c in ("cc", "gcc", "clang") if shutil.which(c)), None)


@functools.cache
def zig_version():
    """zig's version (``python -m ziglang version``); BuildError naming the fix if ziglang is
    missing or does not run."""
    fix = "reinstall it (pip install --force-reinstall ziglang) or use --compiler system"
    try:
        proc = subprocess.run([sys.executable, "-m", ZIG_MODULE, "version"], capture_output=True, text=True,
                              env=zig_env(), timeout=120)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise BuildError(f"ziglang does not run ({exc}): {fix}") from None
    if proc.returncode != 0 or not proc.stdout.strip():
        first = (proc.stderr.strip().splitlines() or ["no output"])[0]
        raise BuildError(f"ziglang is missing or broken ({first}): {fix}")
    return proc.stdout.strip()


def zig_cache_dir():
    """zig's cache: $ZIG_GLOBAL_CACHE_DIR if set, else ``zig-cache`` in the default build
    folder (default_build_dir: $PSMC_BUILD_DIR, the checkout's build/fmus, or the user cache)."""
    return Path(os.environ.get("ZIG_GLOBAL_CACHE_DIR") or default_build_dir() / "zig-cache")


def zig_env():
    """The environment of a zig process: both of zig's caches in zig_cache_dir(), so that
    nothing is written to the home folder (which may be read-only)."""
    cache = str(zig_cache_dir())
    return {**os.environ, "ZIG_GLOBAL_CACHE_DIR": cache,
            "ZIG_LOCAL_CACHE_DIR": os.environ.get("ZIG_LOCAL_CACHE_DIR") or cache}


def compiler_command(platform_name, compiler="zig"):
    """(command, label) of the C compiler for a platform: zig's cc with the platform's target,
    or the system compiler (native platform only); BuildError naming the fix otherwise. The
    label (zig's version, or the compiler's path) goes into the FMU's stamp."""
    if compiler not in COMPILERS:
        raise BuildError(f"unknown compiler {compiler!r}; allowed: {', '.join(COMPILERS)}")
    target = PLATFORMS[platform_name]
    if compiler == "zig":
        return [sys.executable, "-m", ZIG_MODULE, "cc", "-target", target.zig_target], f"zig {zig_version()}"
    if platform_name != native_platform():
        raise BuildError(f"--compiler system builds only this machine's platform {native_platform()}, "
                         f"not {platform_name}: choose --platforms {native_platform()} or --compiler zig")
    cc = system_compiler()
    if not cc:
        raise BuildError("--compiler system: no C compiler found (set CC or install gcc); "
                         "or use the default --compiler zig")
    return [cc], f"system {cc}"


def select_platforms(names=None, compiler="zig"):
    """Check a requested list of platform names and return it as a tuple in PLATFORMS
    order. None: every platform (zig), or the native one (system compiler). Unknown names
    raise BuildError naming the allowed ones."""
    if compiler not in COMPILERS:
        raise BuildError(f"unknown compiler {compiler!r}; allowed: {', '.join(COMPILERS)}")
    chosen = platform_names(tuple(PLATFORMS) if compiler == "zig" else host_platforms()) if names is None \
        else platform_names(names)
    for n in chosen:
        compiler_command(n, compiler)  # fails now, before any work, if the compiler cannot build it
    return chosen


def platform_names(names):
    """``names`` checked against PLATFORMS, as a tuple in PLATFORMS order; BuildError naming the allowed ones."""
    names = [n.strip() for n in names if n.strip()]
    unknown = [n for n in names if n not in PLATFORMS]
    if unknown or not names:
        raise BuildError(f"unknown platform {', '.join(unknown) or '(none given)'}; "
                         f"allowed: {', '.join(PLATFORMS)}")
    return tuple(n for n in PLATFORMS if n in names)


def _user_cache_dir():
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA", Path.home() / "AppData" / "Local"))
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "psmc-cosim" / __version__ / "fmus"


def default_build_dir():
    """Where FMUs are built when no folder is given: ``$PSMC_BUILD_DIR`` if set; else
    ``build/fmus`` beside ``fmus/`` (the checkout, or the installed package) when that
    folder is writable; else a per-user cache folder."""
    if os.environ.get("PSMC_BUILD_DIR"):
        return Path(os.environ["PSMC_BUILD_DIR"])
    root = FMUS_DIR.parent
    local = root / "build" / "fmus"
    writable = local if local.is_dir() else root
    return local if os.access(writable, os.W_OK | os.X_OK) else _user_cache_dir()


DEFAULT_BUILD_DIR = default_build_dir()

_ENV = jinja2.Environment(
    loader=jinja2.PackageLoader("psmc_cosim", "templates"),
    autoescape=lambda name: bool(name) and name.endswith((".xml.j2", ".html.j2")),
    keep_trailing_newline=True, undefined=jinja2.StrictUndefined,
)


def _c_double(x):
    if x is None:
        return "0.0"
    x = float(x)
    if math.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    return repr(x)


_ENV.filters.update(xml_number=format_number, c_double=_c_double)


def _source_files(component, version):
    """Every file of the FMU's sources/ folder: (name in the FMU, path on disk)."""
    c_files = [FMI_LAYER / "instance.c", FMI_LAYER / f"fmi{version}Functions.c", *component.sources]
    dirs = {FMI_LAYER, component.directory, *(p.parent for p in component.sources)}
    headers = sorted(h for d in dirs for h in d.glob("*.h"))
    files = {}
    for path in [*c_files, *headers]:
        if path.name in files and files[path.name] != path:
            raise BuildError(f"two source files named {path.name}: {files[path.name]} and {path}")
        files[path.name] = path
    return [p.name for p in c_files], files


def render(component, version):
    """The generated texts of one FMU: {path inside the FMU: text}, written as UTF-8."""
    c_names, _ = _source_files(component, version)
    index = {v.name: i for i, v in enumerate(component.variables, start=1)}
    # FMI 2 names dependencies by their index in ModelVariables, FMI 3 by value reference.
    key = (lambda d: index[d]) if version == 2 else (lambda d: component.variable(d).vr)
    dependencies = {v.name: " ".join(str(key(d)) for d in v.depends) for v in component.variables}
    ctx = dict(c=component, version=__version__, fmi_version=version, c_sources=c_names, index=index,
               dependencies=dependencies,
               outputs=component.of("output"), inf=math.inf,
               fmi3_type={"Real": "Float64", "Integer": "Int32"})
    texts = {"sources/config.h": _ENV.get_template("config.h.j2").render(ctx),
             "modelDescription.xml": _ENV.get_template(f"fmi{version}.xml.j2").render(ctx)}
    if version == 3:
        texts["sources/buildDescription.xml"] = _ENV.get_template("buildDescription.xml.j2").render(ctx)
    page = _ENV.get_template("documentation.html.j2").render(ctx)
    doc = "documentation/index.html" if version == 3 else "documentation/_main.html"
    texts[doc] = page
    return texts


def fingerprint(name, version):
    """SHA-256 of everything an FMU is built from but the compiler: the sources, the generated
    texts, the flags of every platform and the versions, to know when a rebuild is due."""
    component = load(name)
    _, files = _source_files(component, version)
    flags = " ".join(CFLAGS + [f for p in PLATFORMS.values() for f in (p.name, p.zig_target, *p.flags, *p.system_flags)])
    h = hashlib.sha256(f"{__version__}|{version}|{flags}".encode())
    for fname in sorted(files):
        h.update(fname.encode() + files[fname].read_bytes())
    for key, text in sorted(render(component, version).items()):
        h.update(key.encode() + text.encode())
    return h.hexdigest()


def _first_error(stderr):
    """The compiler's first error line (else its first line) of ``stderr``."""
    lines = [line.strip() for line in stderr.splitlines() if line.strip()]
    return next((line for line in lines if "error" in line.lower()), lines[0] if lines else "no message")


def _run_compiler(cmd, compiler, cwd, what):
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd,
                              env=zig_env() if compiler == "zig" else None)
    except OSError as exc:
        raise BuildError(f"{what}: cannot run {cmd[0]}: {exc}") from None
    if proc.returncode != 0:
        raise BuildError(f"{what} failed: {_first_error(proc.stderr)}")


def compile_program(sources, out, platform_name, compiler="zig", flags=()):
    """Compile C99 ``sources`` into the executable ``out`` for a platform (hosts such as the
    benchmarks' C floor, which loads FMUs: -ldl on Linux) and return its path."""
    target = PLATFORMS[platform_name]
    command, _ = compiler_command(platform_name, compiler)
    libs = ["-ldl"] if platform_name.endswith("-linux") else []
    if compiler == "zig" and target.suffix == ".dll":
        libs.append("-s")
    cmd = [*command, "-std=c99", "-O2", "-g0", "-Wall", "-Wextra", "-Werror", *flags, f"-I{FMI_HEADERS}",
           *map(str, sources), "-o", str(out), "-lm", *libs]
    _run_compiler(cmd, compiler, None, f"compiling {', '.join(Path(s).name for s in sources)} for {platform_name}")
    return Path(out)


def _stable_sources(root):
    """A copy of ``root``/sources in zig's cache, in a folder named by the SHA-256 of its files:
    zig's cache knows a compilation by its source paths, so compiling the same sources from the
    same folder again is a cache hit (about 0.05 s instead of 1 s). Made once, renamed into place
    whole; the binaries do not depend on the folder (the builds are reproducible)."""
    h = hashlib.sha256()
    for path in sorted((root / "sources").iterdir()):
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    folder = zig_cache_dir() / "psmc-sources" / h.hexdigest()[:32]
    if not folder.is_dir():
        try:
            folder.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BuildError(f"cannot write zig's cache {zig_cache_dir()}: {exc.strerror or exc}; "
                             f"set ZIG_GLOBAL_CACHE_DIR (or PSMC_BUILD_DIR) to a writable folder") from None
        partial = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", dir=folder.parent))
        try:
            shutil.copytree(root / "sources", partial / "sources")
            os.replace(partial, folder)
        except OSError:
            if not folder.is_dir():  # another process put it there first: fine; else a real failure
                raise
        finally:
            shutil.rmtree(partial, ignore_errors=True)
    return folder


def _compile(name, version, platform_name, root, c_names, compiler="zig", cwd=None):
    """Compile the FMU's sources/ into ``root``'s binaries/ folder for one platform. The
    compiler runs in ``cwd`` (default ``root``: a folder with the same sources/) on relative
    paths and writes into a scratch folder (zig puts an import library beside a DLL); only the
    binary is copied into the FMU."""
    target = PLATFORMS[platform_name]
    binary = root / "binaries" / target.binary_dir(version) / f"{name}{target.suffix}"
    binary.parent.mkdir(parents=True)
    command, _ = compiler_command(platform_name, compiler)
    with tempfile.TemporaryDirectory(prefix="psmc-cc-") as scratch:
        out = Path(scratch) / binary.name
        cmd = [*command, *CFLAGS, *target.link_flags(name, compiler), f"-I{FMI_HEADERS}", "-Isources",
               *(f"sources/{f}" for f in c_names), "-o", str(out), "-lm"]
        _run_compiler(cmd, compiler, cwd or root, f"compiling {name} (FMI {version}, {platform_name})")
        shutil.copyfile(out, binary)


def _write_whole(target, write):
    """Call ``write(path)`` on a file unique to this process beside ``target``, then rename it
    to ``target``: a reader sees the old file or the new one, whole, never a part."""
    fd, partial = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
    os.close(fd)
    try:
        write(Path(partial))
        os.chmod(partial, 0o644)  # mkstemp's 600 would hide the FMU from other users
        os.replace(partial, target)
    finally:
        Path(partial).unlink(missing_ok=True)


def _zip(root, target):
    """Zip ``root`` into ``target`` reproducibly (members sorted by name, each dated 1980-01-01
    with mode 644 and deflated), replacing it only once the new archive is complete."""
    def write(path):
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
            for member in sorted(p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()):
                info = zipfile.ZipInfo(member, date_time=ZIP_DATE)
                info.compress_type, info.create_system = zipfile.ZIP_DEFLATED, 3
                info.external_attr = 0o100644 << 16
                zf.writestr(info, (root / member).read_bytes(), compresslevel=6)
    _write_whole(target, write)


def _sha256(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _stamp_path(target):
    return target.with_suffix(".sha")


def read_stamp(target):
    """The stamp of an FMU ({sources, fmu, platforms: {name: compiler}}), or None when it is
    missing, unreadable or not about the archive that is there now."""
    try:
        stamp = json.loads(_stamp_path(target).read_text())
        return stamp if stamp["fmu"] == _sha256(target) else None
    except (OSError, ValueError, KeyError, TypeError):
        return None


@contextmanager
def _locked(target):
    """Hold the FMU's build lock (``NAME.lock`` beside it): one process builds it at a time."""
    target.parent.mkdir(parents=True, exist_ok=True)
    with FileLock(target.with_suffix(".lock")):
        yield


def _build_unlocked(name, version, target, platforms, compiler):
    component = load(name)
    c_names, files = _source_files(component, version)
    labels = {p: compiler_command(p, compiler)[1] for p in platforms}
    with tempfile.TemporaryDirectory(prefix="psmc-fmu-") as tmp:
        root = Path(tmp)
        (root / "sources").mkdir()
        for fname, path in files.items():
            shutil.copyfile(path, root / "sources" / fname)
        for key, text in render(component, version).items():
            (root / key).parent.mkdir(parents=True, exist_ok=True)
            (root / key).write_text(text, encoding="utf-8")
        cwd = _stable_sources(root) if compiler == "zig" else root
        for p in platforms:
            _compile(name, version, p, root, c_names, compiler, cwd)
        _zip(root, target)
    stamp = dict(sources=fingerprint(name, version), fmu=_sha256(target), platforms=labels)
    _write_whole(_stamp_path(target), lambda path: path.write_text(json.dumps(stamp, indent=1, sort_keys=True)))
    return target


def _version_platforms(version, platforms):
    if version not in (2, 3):
        raise BuildError(f"FMI version must be 2 or 3, got {version!r}")
    chosen = [p for p in platforms if PLATFORMS[p].supports(version)]
    if not chosen:
        raise BuildError(f"FMI {version} defines no binary folder for {', '.join(platforms)}; "
                         f"choose FMI 3 (--fmi 3) or another platform")
    return chosen


def build_fmu(name, version, out_dir, platforms=None, compiler="zig"):
    """Build ``out_dir/fmi{version}/{name}.fmu`` with a binary for each of ``platforms``
    (names of PLATFORMS; None: all of them with zig, the native one with the system
    compiler) that the FMI version defines, and return its path."""
    if version not in (2, 3):
        raise BuildError(f"FMI version must be 2 or 3, got {version!r}")
    chosen = _version_platforms(version, select_platforms(platforms, compiler))
    target = Path(out_dir) / f"fmi{version}" / f"{name}.fmu"
    with _locked(target):
        return _build_unlocked(name, version, target, chosen, compiler)


def ensure_fmu(name, version, out_dir=None, platforms=None, compiler="zig"):
    """Path of an up-to-date FMU with binaries for at least ``platforms`` (None: this
    machine's alone, host_platforms), building it only when its sources changed or a
    platform is missing. An FMU built for more platforms from the same sources is taken as
    it is; a rebuild for a missing platform keeps the platforms the FMU had."""
    if version not in (2, 3):
        raise BuildError(f"FMI version must be 2 or 3, got {version!r}")
    needed = _version_platforms(version, host_platforms() if platforms is None else platform_names(platforms))
    target = Path(out_dir or DEFAULT_BUILD_DIR) / f"fmi{version}" / f"{name}.fmu"
    if _covers(target, name, version, needed) is not None:
        return target  # a whole archive (renamed into place) that matches its stamp: no lock needed
    with _locked(target):
        if _covers(target, name, version, needed) is not None:
            return target  # another process built it while this one waited
        keep = _platforms_of(target, name, version) if compiler == "zig" else set()
        return _build_unlocked(name, version, target, [p for p in PLATFORMS if p in keep | set(needed)], compiler)


def _platforms_of(target, name, version):
    """The platforms of the FMU at ``target`` if it is whole and built from today's sources, else none."""
    stamp = read_stamp(target)
    if stamp is None or stamp.get("sources") != fingerprint(name, version):
        return set()
    return set(stamp["platforms"]) & set(PLATFORMS)


def _covers(target, name, version, needed):
    """The FMU's platforms when they include ``needed`` (it is up to date), else None."""
    had = _platforms_of(target, name, version)
    return had if had and set(needed) <= had else None


def build_all(out_dir, versions=(2, 3), names=COMPONENTS, platforms=None, compiler="zig"):
    """Build every named FMU in every FMI version, one compiler process per core; return the paths."""
    platforms = select_platforms(platforms, compiler)
    jobs = [(n, v) for v in versions for n in names]
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        return list(pool.map(lambda job: build_fmu(*job, out_dir, platforms, compiler), jobs))
