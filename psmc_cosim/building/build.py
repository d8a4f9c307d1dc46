"""Build the FMUs: generate config.h and modelDescription.xml from each component's
declaration, compile the shared FMI layer and the model with the machine's C compiler,
and zip binaries, sources and model description into FMI 2.0 and FMI 3.0 FMUs.

The binary inside each FMU is compiled from exactly the files shipped in its
``sources/`` folder.
"""
from __future__ import annotations

import hashlib
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import fmpy
import jinja2

from .. import __version__
from .components import COMPONENTS, FMUS_DIR, format_number, load
from ..errors import BuildError

FMI_LAYER = FMUS_DIR / "fmi"
FMI_HEADERS = Path(fmpy.__file__).parent / "c-code"
# -ffp-contract=off: no fused multiply-adds (gcc fuses them on aarch64 by default), so that
# every platform's binary computes the same doubles.
CFLAGS = ["-std=c99", "-O2", "-shared", "-fvisibility=hidden", "-ffp-contract=off",
          "-Wall", "-Wextra", "-Werror"]


@dataclass(frozen=True)
class Platform:
    """A binary platform of the FMUs: its FMI 3 name, FMI 2 folder (None: FMI 2 defines
    none), the compilers that target it, the shared-library suffix and the extra flags."""
    name: str
    fmi2_dir: str | None
    compilers: tuple[str, ...]
    suffix: str
    flags: tuple[str, ...]
    debian_package: str

    def binary_dir(self, version):
        return self.name if version == 3 else self.fmi2_dir

    def supports(self, version):
        return self.binary_dir(version) is not None

    def compiler(self):
        """The compiler's path, or None when none of this platform's compilers is installed."""
        native = native_platform() == self.name
        candidates = ([os.environ["CC"]] if native and os.environ.get("CC") else []) + list(self.compilers)
        if native:
            candidates += ["cc", "gcc"]
        return next((shutil.which(c) for c in candidates if shutil.which(c)), None)


PLATFORMS = {p.name: p for p in (
    Platform("x86_64-linux", "linux64", ("x86_64-linux-gnu-gcc",), ".so", ("-fPIC",), "build-essential"),
    # static libgcc: the DLL needs only Windows' own DLLs (KERNEL32, msvcrt).
    Platform("x86_64-windows", "win64", ("x86_64-w64-mingw32-gcc",), ".dll", ("-static-libgcc",),
             "gcc-mingw-w64-x86-64"),
    Platform("aarch64-linux", None, ("aarch64-linux-gnu-gcc",), ".so", ("-fPIC",), "gcc-aarch64-linux-gnu"),
)}


def native_platform():
    """This machine's platform in FMI 3 notation, e.g. x86_64-linux."""
    machine = {"amd64": "x86_64", "arm64": "aarch64"}.get(platform.machine().lower(), platform.machine().lower())
    return f"{machine}-{'windows' if sys.platform == 'win32' else sys.platform}"


def available_platforms():
    """The platforms whose compiler is on this machine, in PLATFORMS order."""
    return tuple(name for name, p in PLATFORMS.items() if p.compiler())


def select_platforms(names=None):
    """Check a requested list of platform names (None: every available one) and return it
    as a tuple in PLATFORMS order. Unknown names, or a requested platform whose compiler
    is missing, raise BuildError naming the allowed names or the Debian package."""
    if names is None:
        chosen = available_platforms()
        if not chosen:
            raise BuildError("no C compiler found: install gcc (Debian package build-essential) or set CC")
        return chosen
    names = [n.strip() for n in names if n.strip()]
    unknown = [n for n in names if n not in PLATFORMS]
    if unknown or not names:
        raise BuildError(f"unknown platform {', '.join(unknown) or '(none given)'}; "
                         f"allowed: {', '.join(PLATFORMS)}")
    for n in names:
        if not PLATFORMS[n].compiler():
            raise BuildError(f"platform {n}: no compiler ({' or '.join(PLATFORMS[n].compilers)}) found; "
                             f"install the Debian package {PLATFORMS[n].debian_package}")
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


def fingerprint(name, version, platforms):
    """SHA-256 of everything an FMU is built from, to know when a rebuild is due."""
    component = load(name)
    _, files = _source_files(component, version)
    flags = " ".join(CFLAGS + [f for p in platforms for f in (p, *PLATFORMS[p].flags)])
    h = hashlib.sha256(f"{__version__}|{version}|{flags}".encode())
    for fname in sorted(files):
        h.update(fname.encode() + files[fname].read_bytes())
    for key, text in sorted(render(component, version).items()):
        h.update(key.encode() + text.encode())
    return h.hexdigest()


def compiler():
    """The native C compiler (for hosts such as the benchmark's C floor)."""
    cc = PLATFORMS[native_platform()].compiler() if native_platform() in PLATFORMS else None
    if not cc:
        raise BuildError("no C compiler found: install gcc (Debian package build-essential) or set CC")
    return cc


def _compile(name, version, platform_name, root, c_names):
    """Compile the FMU's sources/ in ``root`` into its binaries/ folder for one platform."""
    target = PLATFORMS[platform_name]
    binary = root / "binaries" / target.binary_dir(version) / f"{name}{target.suffix}"
    binary.parent.mkdir(parents=True)
    cmd = [target.compiler(), *CFLAGS, *target.flags, f"-I{FMI_HEADERS}", f"-I{root / 'sources'}",
           *(str(root / "sources" / f) for f in c_names), "-o", str(binary), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"compiling {name} (FMI {version}, {platform_name}) failed:\n{proc.stderr.strip()}")


def _zip(root, target):
    """Zip ``root`` into ``target``, replacing it only once the new archive is complete."""
    partial = target.with_suffix(".fmu.part")
    try:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            for path in sorted(root.rglob("*")):
                if path.is_file():
                    zf.write(path, path.relative_to(root).as_posix())
        partial.replace(target)
    finally:
        partial.unlink(missing_ok=True)


def build_fmu(name, version, out_dir, platforms=None):
    """Build ``out_dir/fmi{version}/{name}.fmu`` with a binary for each of ``platforms``
    (names of PLATFORMS; None: every platform whose compiler is installed) that the FMI
    version defines, and return its path."""
    if version not in (2, 3):
        raise BuildError(f"FMI version must be 2 or 3, got {version!r}")
    if sys.platform != "linux":
        raise BuildError("building FMUs is implemented on Linux hosts only")
    chosen = select_platforms(platforms)
    platforms = [p for p in chosen if PLATFORMS[p].supports(version)]
    if not platforms:
        raise BuildError(f"FMI {version} defines no binary folder for {', '.join(chosen)}; "
                         f"choose FMI 3 (--fmi 3) or another platform")
    component = load(name)
    c_names, files = _source_files(component, version)
    target = Path(out_dir) / f"fmi{version}" / f"{name}.fmu"
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "sources").mkdir()
        for fname, path in files.items():
            shutil.copyfile(path, root / "sources" / fname)
        for key, text in render(component, version).items():
            (root / key).parent.mkdir(parents=True, exist_ok=True)
            (root / key).write_text(text, encoding="utf-8")
        for p in platforms:
            _compile(name, version, p, root, c_names)
        _zip(root, target)
        target.with_suffix(".sha").write_text(fingerprint(name, version, platforms))
    return target


def ensure_fmu(name, version, out_dir=None, platforms=None):
    """Path of an up-to-date FMU, building it only when its sources changed."""
    out_dir = Path(out_dir or DEFAULT_BUILD_DIR)
    chosen = [p for p in select_platforms(platforms) if PLATFORMS[p].supports(version)]
    target = out_dir / f"fmi{version}" / f"{name}.fmu"
    stamp = target.with_suffix(".sha")
    if target.is_file() and stamp.is_file() and stamp.read_text() == fingerprint(name, version, chosen):
        return target
    return build_fmu(name, version, out_dir, platforms)


def build_all(out_dir, versions=(2, 3), names=COMPONENTS, platforms=None):
    """Build every named FMU in every FMI version, one compiler process per core; return the paths."""
    platforms = select_platforms(platforms)
    jobs = [(n, v) for v in versions for n in names]
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        return list(pool.map(lambda job: build_fmu(*job, out_dir, platforms), jobs))
