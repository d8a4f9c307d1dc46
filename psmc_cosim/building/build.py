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

import hashlib
import json
import math
import os
import shutil
import tempfile
import zipfile
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import jinja2
from filelock import FileLock

from .. import __version__
from ..errors import BuildError
from . import reference, reference_loop
from .units import base_units
from .components import COMPONENTS, FMUS_DIR, Variable, format_number, load
from .toolchain import (FMI_HEADERS, PLATFORMS, compiler_command, default_build_dir, host_platforms, platform_names,
                        run_compiler, select_platforms, stable_sources)

FMI_LAYER = FMUS_DIR / "fmi"
# the shared layer every FMU compiles (and ships in sources/): state machine, variables, FMU state
FMI_LAYER_FILES = ("instance.c", "variables.c", "fmu_state.c")
# -ffp-contract=off: no fused multiply-adds (gcc fuses them on aarch64 by default), so that
# every platform's binary computes the same doubles. -g0: no debug information (it holds paths).
CFLAGS = ["-std=c99", "-O2", "-shared", "-g0", "-fvisibility=hidden", "-ffp-contract=off",
          "-Wall", "-Wextra", "-Werror"]
ZIP_DATE = (1980, 1, 1, 0, 0, 0)  # the earliest date a zip archive can hold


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
    """Every file of the FMU's sources/ folder: the C files' names, and {name in the FMU: its path
    on disk, or the SourceText of a generated file}."""
    exchange = [FMI_LAYER / "exchange.c"] if component.model_exchange else []
    layer = [FMI_LAYER / f for f in FMI_LAYER_FILES]
    c_files = [*layer, *exchange, FMI_LAYER / f"fmi{version}Functions.c", *component.sources]
    dirs = {FMI_LAYER, component.directory, *(p.parent for p in component.sources if isinstance(p, Path))}
    headers = sorted(h for d in dirs for h in d.glob("*.h"))
    files = {}
    for path in [*c_files, *headers]:
        if path.name in files and files[path.name] != path:
            raise BuildError(f"two source files named {path.name}: {files[path.name]} and {path}")
        files[path.name] = path
    return [p.name for p in c_files], files


@dataclass(frozen=True)
class Fmi3Variable:
    """One variable of an FMI 3 modelDescription.xml: a scalar, or an array (its elements are
    consecutive slots; value reference the first). FMI 3 gives an array one min and one max:
    the loosest of its elements' (each element's own range is checked in the C table)."""
    first: Variable
    dims: tuple
    start: str
    min: float
    max: float
    unit: str | None = None  # the elements' common unit; none when they differ (e.g. a revolute and a prismatic joint)
    note: str = ""           # for the description: the elements' units when they differ

    @property
    def causality(self):
        return self.first.causality


def fmi3_variables(component):
    """The FMI 3 variables of ``component``, in value-reference order."""
    out = []
    for v in component.variables:
        if v.index and any(i != 1 for i in v.index):
            continue
        elements = component.array(v.base) if v.index else [v]
        start = " ".join(format_number(e.start) for e in elements) if v.has_start else ""
        units = [e.unit for e in elements]
        mixed = len(set(units)) > 1
        note = f" (elements in {', '.join(u or '1' for u in units)}: an FMI 3 array has one unit, so none is declared)" \
            if mixed else ""
        out.append(Fmi3Variable(v, v.dims, start, min(e.min for e in elements), max(e.max for e in elements),
                                None if mixed else units[0], note))
    return out


def _lengths(component):
    """{slot name: the C table's length}: an array's first slot its element count, a scalar 1,
    every other element 0."""
    return {v.name: 1 if not v.index else math.prod(v.dims) if all(i == 1 for i in v.index) else 0
            for v in component.variables}


def _model_exchange(component, version, index):
    """What the templates need of Model Exchange: {derivative: {variable name: the index (FMI 2) or
    value reference (FMI 3) of its state}, derivatives: [Variable], indicators: [Variable]} (FMI 2
    every element, FMI 3 each array's first), or None for a co-simulation-only component."""
    if not component.model_exchange:
        return None
    pairs = component.state_pairs()
    if version == 3:
        pairs = [(s, d) for s, d in pairs if not d.index or all(i == 1 for i in d.index)]
    derivative = {d.name: index[s.name] if version == 2 else s.vr for s, d in pairs}
    indicators = [v for z in component.event_indicators for v in component.array(z)]
    if version == 3:
        indicators = [v for v in indicators if not v.index or all(i == 1 for i in v.index)]
    return dict(derivative=derivative, derivatives=[d for _, d in pairs], indicators=indicators)


def render(component, version):
    """The generated texts of one FMU: {path inside the FMU: text}, written as UTF-8."""
    c_names, _ = _source_files(component, version)
    index = {v.name: i for i, v in enumerate(component.variables, start=1)}
    # FMI 2 names dependencies by their index in ModelVariables (every element), FMI 3 by value
    # reference (an array by its first element's).
    key = (lambda d: index[d]) if version == 2 else (lambda d: component.array(component.variable(d).base)[0].vr)
    dependencies = {v.name: " ".join(map(str, dict.fromkeys(key(d) for d in v.depends))) for v in component.variables}
    arrays = fmi3_variables(component)
    ctx = dict(me=_model_exchange(component, version, index),
               c=component, version=__version__, fmi_version=version, c_sources=c_names, index=index,
               dependencies=dependencies, fmi3_variables=arrays, length=_lengths(component),
               outputs=component.of("output") if version == 2 else [a.first for a in arrays if a.causality == "output"],
               inf=math.inf, fmi3_type={"Real": "Float64", "Integer": "Int32"},
               unit_definitions=[(u, base_units(u)) for u in component.units])
    texts = {"sources/config.h": _ENV.get_template("config.h.j2").render(ctx),
             "modelDescription.xml": _ENV.get_template(f"fmi{version}.xml.j2").render(ctx)}
    if version == 3:
        texts["sources/buildDescription.xml"] = _ENV.get_template("buildDescription.xml.j2").render(ctx)
    page = _ENV.get_template("documentation.html.j2").render(ctx)
    doc = "documentation/index.html" if version == 3 else "documentation/_main.html"
    texts[doc] = page
    texts["documentation/licenses/license.txt"] = _license()
    return texts


def _license():
    """The project's licence (LICENSE beside fmus/ in a checkout, or inside fmus/ in a wheel): the
    text every FMU carries as documentation/licenses/license.txt, as the FMI standard asks."""
    for path in (FMUS_DIR.parent / "LICENSE", FMUS_DIR / "LICENSE"):
        if path.is_file():
            return path.read_text(encoding="utf-8")
    raise BuildError(f"the project's LICENSE is missing (looked beside and inside {FMUS_DIR})")


def fingerprint(name, version):
    """SHA-256 of everything an FMU is built from but the compiler, to know when a rebuild is due:
    its own `source_fingerprint` and those of its reference loop's FMUs (Reference, PSMC, Plant of
    its family), whose run gives the inputs of its reference results."""
    try:
        names, _ = reference_loop.family(name)
    except BuildError:       # no loop family: the reference results hold the inputs at their starts
        names = {}
    partners = sorted({names[r] for r in reference_loop.ROLES.values() if r in names} - {name})
    h = hashlib.sha256(source_fingerprint(name, version).encode())
    for other in partners:
        h.update(f"|{other}={source_fingerprint(other, version)}".encode())
    return h.hexdigest()


def source_fingerprint(name, version):
    """SHA-256 of what the FMU ``name`` itself is built from: the sources, the generated texts, the
    flags of every platform and the versions."""
    component = load(name)
    _, files = _source_files(component, version)
    flags = " ".join(CFLAGS + [f for p in PLATFORMS.values() for f in (p.name, p.zig_target, *p.flags, *p.system_flags)])
    ref = f"{reference.LS_VERSION}|{reference.FORMAT}"  # the reference results inside the FMU
    h = hashlib.sha256(f"{__version__}|{version}|{flags}|{ref}".encode())
    for fname in sorted(files):
        h.update(fname.encode() + files[fname].read_bytes())
    for key, text in sorted(render(component, version).items()):
        h.update(key.encode() + text.encode())
    return h.hexdigest()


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
        run_compiler(cmd, compiler, cwd or root, f"compiling {name} (FMI {version}, {platform_name})")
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


def _lock_path(target, bare=False):
    """The FMU's build lock: ``NAME.lock`` beside it in the build cache; for a bare FMU (an output
    folder that holds FMUs only) a file in the cache's ``locks/`` named after the target's path."""
    if not bare:
        return target.with_suffix(".lock")
    key = hashlib.sha256(str(Path(target).resolve()).encode()).hexdigest()[:32]
    return Path(DEFAULT_BUILD_DIR) / "locks" / f"{target.stem}-{key}.lock"


@contextmanager
def _locked(target, bare=False):
    """Hold the FMU's build lock (`_lock_path`): one process builds it at a time."""
    target.parent.mkdir(parents=True, exist_ok=True)
    lock = _lock_path(target, bare)
    lock.parent.mkdir(parents=True, exist_ok=True)
    with FileLock(lock):
        yield


def _unzipped(component, version, root, platforms, compiler):
    """The FMU unzipped into the empty folder ``root``: its sources, generated texts and binaries."""
    c_names, files = _source_files(component, version)
    (root / "sources").mkdir(parents=True)
    for fname, path in files.items():
        (root / "sources" / fname).write_bytes(path.read_bytes())
    for key, text in render(component, version).items():
        (root / key).parent.mkdir(parents=True, exist_ok=True)
        (root / key).write_text(text, encoding="utf-8")
    cwd = stable_sources(root) if compiler == "zig" else root
    for p in platforms:
        _compile(component.name, version, p, root, c_names, compiler, cwd)
    return root


def _build_unlocked(name, version, target, platforms, compiler, bare=False):
    component = load(name)
    labels = {p: compiler_command(p, compiler)[1] for p in platforms}
    with tempfile.TemporaryDirectory(prefix="psmc-fmu-") as tmp:
        root = _unzipped(component, version, Path(tmp), platforms, compiler)
        if set(host_platforms()) <= set(platforms):  # the reference run needs this machine's binary
            host = [p for p in platforms if p in host_platforms()]
            reference.write(root, component, version, reference.Partners(
                lambda n: source_fingerprint(n, version), lambda n, folder: _unzipped(load(n), version, folder / n, host, compiler),
                DEFAULT_BUILD_DIR))
        _zip(root, target)
    if bare:
        return target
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


def build_fmu(name, version, out_dir, platforms=None, compiler="zig", bare=False):
    """Build ``out_dir/fmi{version}/{name}.fmu`` with a binary for each of ``platforms``
    (names of PLATFORMS; None: all of them with zig, the native one with the system
    compiler) that the FMI version defines, and return its path. ``bare``: ``out_dir`` gets
    the FMU and nothing else (no stamp beside it, the lock in the build cache)."""
    if version not in (2, 3):
        raise BuildError(f"FMI version must be 2 or 3, got {version!r}")
    chosen = _version_platforms(version, select_platforms(platforms, compiler))
    target = Path(out_dir) / f"fmi{version}" / f"{name}.fmu"
    with _locked(target, bare):
        return _build_unlocked(name, version, target, chosen, compiler, bare)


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


def build_all(out_dir, versions=(2, 3), names=COMPONENTS, platforms=None, compiler="zig", bare=False):
    """Build every named FMU in every FMI version, one compiler process per core; return the paths.
    ``bare``: ``out_dir`` holds the FMUs and nothing else (build_fmu)."""
    platforms = select_platforms(platforms, compiler)
    jobs = [(n, v) for v in versions for n in names]
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        return list(pool.map(lambda job: build_fmu(*job, out_dir, platforms, compiler, bare), jobs))
