"""Build every FMU (x86_64-linux binary only) and extract its ``sources/`` folder exactly
as shipped, for the fuzz targets (run.sh, coverage.sh).

    python3 tests/fuzz/sources.py OUT_DIR

Prints one line per target, ``NAME-fmiV SOURCE_DIR``. Unchanged files are not rewritten,
so that the callers can skip rebuilding a target whose sources did not change.
"""
from __future__ import annotations

import sys
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from psmc_cosim.building.build import ensure_fmu
from psmc_cosim.building.components import COMPONENTS

VERSIONS = (2, 3)


def _sync(fmu, dest):
    """Make ``dest`` hold exactly the files of the FMU's sources/ folder."""
    dest.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(fmu) as zf:
        shipped = {Path(n).name: zf.read(n) for n in zf.namelist() if n.startswith("sources/") and not n.endswith("/")}
    for stale in dest.iterdir():
        if stale.name not in shipped:
            stale.unlink()
    for name, data in shipped.items():
        path = dest / name
        if not path.is_file() or path.read_bytes() != data:
            path.write_bytes(data)


def extract(out_dir):
    """Build the FMUs into ``out_dir/fmus`` and sync their sources into ``out_dir/src``:
    return {target name: source folder}."""
    out_dir = Path(out_dir)
    jobs = [(name, v) for v in VERSIONS for name in COMPONENTS]

    def one(job):
        name, version = job
        fmu = ensure_fmu(name, version, out_dir / "fmus", platforms=["x86_64-linux"])
        dest = out_dir / "src" / f"{name}-fmi{version}"
        _sync(fmu, dest)
        return f"{name}-fmi{version}", dest

    with ThreadPoolExecutor(max_workers=4) as pool:
        return dict(pool.map(one, jobs))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python3 tests/fuzz/sources.py OUT_DIR")
    for target, folder in extract(sys.argv[1]).items():
        print(target, folder)
