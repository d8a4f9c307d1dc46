"""The C toolchain of the build: the binary platforms of the FMUs, zig's C compiler (PyPI's
``ziglang``, run as ``python -m ziglang cc``) and its cache, the machine's own compiler, the
compiler command of each platform, and the default build folder (zig's cache lives there).
"""
from __future__ import annotations

import functools
import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import fmpy

from .. import __version__
from ..errors import BuildError
from .components import FMUS_DIR

FMI_HEADERS = Path(fmpy.__file__).parent / "c-code"
COMPILERS = ("zig", "system")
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



def _first_error(stderr):
    """The compiler's first error line (else its first line) of ``stderr``."""
    lines = [line.strip() for line in stderr.splitlines() if line.strip()]
    return next((line for line in lines if "error" in line.lower()), lines[0] if lines else "no message")


def run_compiler(cmd, compiler, cwd, what):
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
    run_compiler(cmd, compiler, None, f"compiling {', '.join(Path(s).name for s in sources)} for {platform_name}")
    return Path(out)


def stable_sources(root):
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
