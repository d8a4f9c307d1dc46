"""Wall and CPU time of building the FMUs with zig (PyPI's ziglang), cold and warm, beside the system
compiler, measured in one run:

* ``cold_all_s``: ``build_all`` of the 7 components x FMI 2 and 3 (14 FMUs) for all five
  platforms (FMI 2: 3 folders, FMI 3: 5) with an empty zig cache: zig then compiles the C
  runtimes it links (glibc stubs, the mingw-w64 CRT, which is most of the time) once.
* ``cold_host_s``: what a new user's first ``psmc simulate`` builds (the Reference, PSMC and
  Plant FMI 3 FMUs, this machine's platform alone) with an empty zig cache.
* ``fresh_all_s``: the 14 FMUs x all platforms into an empty folder with zig's C runtimes
  cached but every object compiled anew (an extra -D flag no cache entry has seen): what a
  build costs after the sources changed (median of R).
* ``warm_all_s``: the 14 FMUs x all platforms again into an empty folder, the zig cache
  warm: same sources, so zig finds every compilation in its cache (median of R).
* ``previous_s`` (with ``--previous CHECKOUT``): ``build_all`` of another checkout of this
  project (e.g. the previous round's gcc + mingw + aarch64-gcc build), run in a subprocess
  paired with a subprocess running this one's warm zig build (``paired_zig_s``), alternately,
  R times each, so that both see the same load.
* ``warm_host_s``: the 14 FMUs for this machine's platform alone, zig, warm (median of R).
* ``system_host_s``: the same with the system compiler (``--compiler system``), median of R;
  skipped when there is none.
* ``plant_host_s``: ``psmc build --plant examples/plants/arm2.toml`` (its 7 components x FMI 2
  and 3, 14 FMUs) for this machine's platform, in a subprocess with a fresh build cache
  (PSMC_BUILD_DIR) and the zig cache of the rows above (its C runtimes cached; the plant's objects
  compiled anew in the first run): the FMUs' reference results (building/reference.py) made from
  scratch, each family's loop recorded once per FMI version and every FMU replayed over its whole
  default experiment in the C driver (median of R).

Every row gives the wall time and the CPU time (this process's and its children's: the compilers,
the subprocesses).

The builds run as ``psmc build`` does (building.build.build_all: one compiler process per
core). Every zig cache is a fresh temporary folder (ZIG_GLOBAL_CACHE_DIR), so nothing of the
user's cache is used or changed.

    python benchmarks/bench_build.py [--repeat R] [--no-cold] [--previous CHECKOUT] [--json]
                                     [--markdown docs/measured/build.md]
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from psmc_cosim.building import build, toolchain
from psmc_cosim.building.build import build_all
from psmc_cosim.building.toolchain import native_platform, system_compiler

from _markdown import Snippet, add_option

HOST_MODELS = ("Reference", "PSMC", "Plant")


def cpu():
    """CPU seconds of this process and its finished children so far."""
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


def clocked(run, *args, **kwargs):
    """(wall s, CPU s) of ``run(*args, **kwargs)``."""
    t0, c0 = time.perf_counter(), cpu()
    run(*args, **kwargs)
    return time.perf_counter() - t0, cpu() - c0


def timed(out, **kwargs):
    return clocked(build_all, out, **kwargs)


def median(pairs):
    """The medians of (wall, CPU) pairs, each on its own."""
    pairs = list(pairs)
    return statistics.median(p[0] for p in pairs), statistics.median(p[1] for p in pairs)


PLANT = Path(__file__).resolve().parents[1] / "examples" / "plants" / "arm2.toml"


def plant_build(tmp, i):
    """`psmc build --plant PLANT` for this machine in a subprocess, with a fresh build cache."""
    env = dict(os.environ, PSMC_BUILD_DIR=str(tmp / f"plant-cache-{i}"))
    cmd = [sys.executable, "-m", "psmc_cosim.cli", "build", "--plant", str(PLANT), "--platforms", native_platform(),
           "--out", str(tmp / f"plant-{i}")]
    return clocked(subprocess.run, cmd, env=env, check=True, capture_output=True)


def fresh(out, i):
    """timed() with a flag no earlier compilation had: zig compiles every object again."""
    flags = build.CFLAGS
    build.CFLAGS = [*flags, f"-DPSMC_BENCH_BUILD_{os.getpid()}_{i}_{time.time_ns()}"]
    try:
        return timed(out)
    finally:
        build.CFLAGS = flags


BUILD_CODE = "import sys; from psmc_cosim.building.build import build_all; build_all(sys.argv[1])"
USER_ZIG_CACHE = toolchain.zig_cache_dir()  # before measure() points ZIG_GLOBAL_CACHE_DIR at its own


def paired(previous, repeat):
    """Wall times of ``build_all`` in a subprocess: the checkout ``previous``, and this one (zig, warm)."""
    times = {"previous_s": [], "paired_zig_s": []}
    base = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", ZIG_GLOBAL_CACHE_DIR=str(USER_ZIG_CACHE))
    with tempfile.TemporaryDirectory(prefix="bench_build_pair_") as tmp:
        subprocess.run([sys.executable, "-c", BUILD_CODE, str(Path(tmp) / "warm-up")], env=base, check=True, cwd=tmp)
        for i in range(repeat):
            for key in times:
                env = dict(base)
                if key == "previous_s":
                    env["PYTHONPATH"] = str(Path(previous).resolve())
                times[key].append(clocked(subprocess.run, [sys.executable, "-c", BUILD_CODE, str(Path(tmp) / f"{key}-{i}")],
                                          env=env, check=True, cwd=tmp))
    return {key: median(v) for key, v in times.items()}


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
        result["fresh_all_s"] = median(fresh(tmp / f"fresh-all-{i}", i) for i in range(repeat))
        result["warm_all_s"] = median(timed(tmp / f"warm-all-{i}") for i in range(repeat))
        result["warm_host_s"] = median(timed(tmp / f"warm-host-{i}", platforms=native) for i in range(repeat))
        if system_compiler():
            result["system_host_s"] = median(timed(tmp / f"system-{i}", platforms=native, compiler="system")
                                             for i in range(repeat))
        result["plant_host_s"] = median(plant_build(tmp, i) for i in range(repeat))
    return result


LABELS = {
    "cold_all_s": "14 FMUs x 5 platforms, zig, empty cache",
    "cold_host_s": "first psmc simulate: 3 FMUs, host platform, zig, empty cache",
    "fresh_all_s": "14 FMUs x 5 platforms, zig, runtimes cached, objects anew",
    "warm_all_s": "14 FMUs x 5 platforms, zig, warm cache",
    "warm_host_s": "14 FMUs, host platform, zig, warm cache",
    "system_host_s": "14 FMUs, host platform, system compiler",
    "plant_host_s": "psmc build --plant arm2.toml: 14 FMUs, host platform, zig, runtimes cached, reference results anew",
    "previous_s": "--previous checkout's build_all (subprocess)",
    "paired_zig_s": "this checkout's build_all, zig, warm (subprocess, paired)",
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="warm builds per row, the median is reported (default 3)")
    ap.add_argument("--no-cold", action="store_true", help="skip the empty-cache builds (about 2 min)")
    ap.add_argument("--previous", metavar="CHECKOUT", help="also time this other checkout's build_all, paired")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    add_option(ap)
    args = ap.parse_args(argv)
    snippet = Snippet.start()
    result = measure(max(args.repeat, 1), cold=not args.no_cold)
    if args.previous:
        result.update(paired(args.previous, max(args.repeat, 1)))
    if args.markdown:
        snippet.write(args.markdown, ["build", "s wall", "s CPU"],
                      [[LABELS[k], f"{result[k][0]:.1f}", f"{result[k][1]:.1f}"] for k in LABELS if k in result],
                      note=f"every zig cache a fresh temporary folder; median of {args.repeat} for the warm and plant rows; "
                           f"CPU: this process and its children (compilers, subprocesses)")
    if args.json:
        print(json.dumps({key: dict(wall_s=w, cpu_s=c) for key, (w, c) in result.items()}))
        return 0
    width = max(map(len, LABELS.values()))
    print(f"{'build':<{width}}  {'s wall':>7}  {'s CPU':>7}   ({os.cpu_count()} cores, median of {args.repeat} for warm rows)")
    for key, label in LABELS.items():
        if key in result:
            print(f"{label:<{width}}  {result[key][0]:7.1f}  {result[key][1]:7.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
