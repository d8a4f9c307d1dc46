"""Wall time of building the FMUs with zig (PyPI's ziglang), cold and warm, beside the system
compiler, measured in one run:

* ``cold_all_s``: ``build_all`` of the 6 components x FMI 2 and 3 (12 FMUs) for all five
  platforms (FMI 2: 3 folders, FMI 3: 5) with an empty zig cache: zig then compiles the C
  runtimes it links (glibc stubs, the mingw-w64 CRT, which is most of the time) once.
* ``cold_host_s``: what a new user's first ``psmc simulate`` builds (the Reference, PSMC and
  Plant FMI 3 FMUs, this machine's platform alone) with an empty zig cache.
* ``warm_all_s``: the 12 FMUs x all platforms again into an empty folder, the zig cache
  warm (median of R).
* ``warm_host_s``: the 12 FMUs for this machine's platform alone, zig, warm (median of R).
* ``system_host_s``: the same with the system compiler (``--compiler system``), median of R;
  skipped when there is none.

The builds run as ``psmc build`` does (building.build.build_all: one compiler process per
core). Every zig cache is a fresh temporary folder (ZIG_GLOBAL_CACHE_DIR), so nothing of the
user's cache is used or changed.

    python benchmarks/bench_build.py [--repeat R] [--no-cold] [--json]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

from psmc_cosim.building.build import build_all, native_platform, system_compiler

HOST_MODELS = ("Reference", "PSMC", "Plant")


def timed(out, **kwargs):
    t0 = time.perf_counter()
    build_all(out, **kwargs)
    return time.perf_counter() - t0


def measure(repeat, cold=True):
    native = (native_platform(),)
    result = {}
    with tempfile.TemporaryDirectory(prefix="bench_build_") as tmp:
        tmp = Path(tmp)
        os.environ["ZIG_GLOBAL_CACHE_DIR"] = str(tmp / "zig-cache-host")
        if cold:
            result["cold_host_s"] = timed(tmp / "cold-host", versions=(3,), names=HOST_MODELS, platforms=native)
        os.environ["ZIG_GLOBAL_CACHE_DIR"] = str(tmp / "zig-cache")
        first = timed(tmp / "cold-all")
        if cold:
            result["cold_all_s"] = first
        result["warm_all_s"] = statistics.median(timed(tmp / f"warm-all-{i}") for i in range(repeat))
        result["warm_host_s"] = statistics.median(timed(tmp / f"warm-host-{i}", platforms=native)
                                                  for i in range(repeat))
        if system_compiler():
            result["system_host_s"] = statistics.median(
                timed(tmp / f"system-{i}", platforms=native, compiler="system") for i in range(repeat))
    return result


LABELS = {
    "cold_all_s": "12 FMUs x 5 platforms, zig, empty cache",
    "cold_host_s": "first psmc simulate: 3 FMUs, host platform, zig, empty cache",
    "warm_all_s": "12 FMUs x 5 platforms, zig, warm cache",
    "warm_host_s": "12 FMUs, host platform, zig, warm cache",
    "system_host_s": "12 FMUs, host platform, system compiler",
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="warm builds per row, the median is reported (default 3)")
    ap.add_argument("--no-cold", action="store_true", help="skip the empty-cache builds (about 2 min)")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    args = ap.parse_args(argv)
    result = measure(max(args.repeat, 1), cold=not args.no_cold)
    if args.json:
        print(json.dumps(result))
        return 0
    width = max(map(len, LABELS.values()))
    print(f"{'build':<{width}}  {'s wall':>7}   ({os.cpu_count()} cores, median of {args.repeat} for warm rows)")
    for key, label in LABELS.items():
        if key in result:
            print(f"{label:<{width}}  {result[key]:7.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
