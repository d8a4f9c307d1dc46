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
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import fmpy
import jinja2

from . import __version__
from .components import COMPONENTS, FMUS_DIR, format_number, load
from .errors import BuildError

FMI_LAYER = FMUS_DIR / "fmi"
FMI_HEADERS = Path(fmpy.__file__).parent / "c-code"
PLATFORM_DIR = {2: "linux64", 3: "x86_64-linux"}
CFLAGS = ["-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra", "-Werror"]
DEFAULT_BUILD_DIR = Path(os.environ.get("PSMC_BUILD_DIR", FMUS_DIR.parent / "build" / "fmus"))

_ENV = jinja2.Environment(
    loader=jinja2.PackageLoader("psmc_cosim", "templates"),
    autoescape=lambda name: bool(name) and name.endswith(".xml.j2"),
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
    """The generated texts of one FMU: {name in sources/ or the FMU root: text}."""
    c_names, _ = _source_files(component, version)
    index = {v.name: i for i, v in enumerate(component.variables, start=1)}
    env = _ENV.overlay()
    env.filters["index_of"] = lambda name: index[name]
    env.filters["vr_of"] = lambda name: component.variable(name).vr
    ctx = dict(c=component, version=__version__, c_sources=c_names, index=index,
               outputs=component.of("output"), inf=math.inf,
               fmi3_type={"Real": "Float64", "Integer": "Int32"})
    texts = {"sources/config.h": env.get_template("config.h.j2").render(ctx),
             "modelDescription.xml": env.get_template(f"fmi{version}.xml.j2").render(ctx)}
    if version == 3:
        texts["sources/buildDescription.xml"] = env.get_template("buildDescription.xml.j2").render(ctx)
    return texts


def fingerprint(name, version):
    """SHA-256 of everything an FMU is built from, to know when a rebuild is due."""
    component = load(name)
    _, files = _source_files(component, version)
    h = hashlib.sha256(f"{__version__}|{version}|{' '.join(CFLAGS)}".encode())
    for fname in sorted(files):
        h.update(fname.encode() + files[fname].read_bytes())
    for key, text in sorted(render(component, version).items()):
        h.update(key.encode() + text.encode())
    return h.hexdigest()


def compiler():
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise BuildError("no C compiler found: install gcc (Debian package build-essential) or set CC")
    return cc


def build_fmu(name, version, out_dir):
    """Build ``out_dir/fmi{version}/{name}.fmu`` and return its path."""
    if version not in (2, 3):
        raise BuildError(f"FMI version must be 2 or 3, got {version!r}")
    if sys.platform != "linux":
        raise BuildError("building FMUs is implemented for Linux x86_64 only")
    component = load(name)
    c_names, files = _source_files(component, version)
    texts = render(component, version)
    target = Path(out_dir) / f"fmi{version}" / f"{name}.fmu"
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "sources").mkdir()
        for fname, path in files.items():
            shutil.copyfile(path, root / "sources" / fname)
        for key, text in texts.items():
            (root / key).write_text(text)
        binary = root / "binaries" / PLATFORM_DIR[version] / f"{name}.so"
        binary.parent.mkdir(parents=True)
        cmd = [compiler(), *CFLAGS, f"-I{FMI_HEADERS}", f"-I{root / 'sources'}",
               *(str(root / "sources" / f) for f in c_names), "-o", str(binary), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise BuildError(f"compiling {name} (FMI {version}) failed:\n{proc.stderr.strip()}")
        partial = target.with_suffix(".fmu.part")
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            for path in sorted(root.rglob("*")):
                if path.is_file():
                    zf.write(path, path.relative_to(root).as_posix())
        partial.replace(target)
        target.with_suffix(".sha").write_text(fingerprint(name, version))
    return target


def ensure_fmu(name, version, out_dir=None):
    """Path of an up-to-date FMU, building it only when its sources changed."""
    out_dir = Path(out_dir or DEFAULT_BUILD_DIR)
    target = out_dir / f"fmi{version}" / f"{name}.fmu"
    stamp = target.with_suffix(".sha")
    if target.is_file() and stamp.is_file() and stamp.read_text() == fingerprint(name, version):
        return target
    return build_fmu(name, version, out_dir)


def build_all(out_dir, versions=(2, 3), names=COMPONENTS):
    return [build_fmu(n, v, out_dir) for v in versions for n in names]
