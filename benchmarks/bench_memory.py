"""Peak memory of `psmc simulate` against the run length: the rows stream to the file, so the
peak resident set (VmHWM) of a 20 s run recording every step stays that of a 2 s run.

    python benchmarks/bench_memory.py [--stops 2 20] [--suffix .csv|.parquet] [--json]

Each run is a fresh process (`psmc simulate sine --step 1e-5 --stop T --out FILE`) in a
temporary folder; the figure is its own VmHWM read at exit, in MB, and its wall time.
"""
import argparse
import json
import subprocess
import sys
import tempfile
import time

from _markdown import Snippet, add_option

CHILD = """
import sys
from psmc_cosim.cli import main
code = main(sys.argv[1:])
print(next(line.split()[1] for line in open("/proc/self/status") if line.startswith("VmHWM:")))
sys.exit(code)
"""


def peak_mb(stop, suffix, folder):
    started = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", CHILD, "simulate", "sine", "--step", "1e-5", "--stop", str(stop),
                           "--out", f"run{stop}{suffix}"], cwd=folder, capture_output=True, text=True, check=True)
    return int(proc.stdout.split()[-1]) / 1024, time.perf_counter() - started


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stops", type=float, nargs="+", default=[2.0, 20.0])
    parser.add_argument("--suffix", default=".csv", choices=(".csv", ".parquet"))
    parser.add_argument("--json", action="store_true")
    add_option(parser)
    args = parser.parse_args()
    snippet = Snippet.start()
    with tempfile.TemporaryDirectory() as folder:
        peak_mb(0.01, args.suffix, folder)  # FMUs built and cached before the measured runs
        figures = {f"{stop:g} s": peak_mb(stop, args.suffix, folder) for stop in args.stops}
    if args.markdown:
        snippet.write(args.markdown, ["run (psmc simulate sine --step 1e-5, every step recorded)", "peak RSS (VmHWM)",
                                      "wall"], [[f"--stop {k.removesuffix(' s')}", f"{mb:.1f} MB", f"{wall:.2f} s"]
                                                for k, (mb, wall) in figures.items()],
                      note=f"each run a fresh process writing {args.suffix}")
    if args.json:
        print(json.dumps({k: {"peak_mb": round(m, 1), "wall_s": round(w, 2)} for k, (m, w) in figures.items()}))
        return
    print(f"{'run':>8} {'peak RSS [MB]':>14} {'wall [s]':>9}")
    for key, (mb, wall) in figures.items():
        print(f"{key:>8} {mb:14.1f} {wall:9.2f}")


if __name__ == "__main__":
    main()
