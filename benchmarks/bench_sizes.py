"""Sizes of psmc sweep (psmc_cosim/sweep/sizes.py), measured:

* refusals: the wall time and peak memory (max RSS) of ``psmc sweep`` on a spec of 6
  parameters x 20 values (64 million runs), on ``stop = 1e12`` and on 1e8 Monte Carlo draws:
  each must exit 2 at once, naming the count, the limit and the option;
* a sweep of 10**6 runs of 10 steps (stop 1e-4 s at h = 1e-5 s) on a local cluster of W
  worker processes: the time to the first row, this process's RSS after R1 and R2 rows, and
  the runs per second between them; interrupted after R2 rows. ``1 / runs per second`` on one
  worker, less the steps' share, is sizes.S_PER_RUN (the fixed cost of a run).

    python benchmarks/bench_sizes.py [--workers W] [--rows R1,R2] [--json]
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _markdown import Snippet, add_option

KEYS = ("controller.c1", "controller.c2", "controller.k", "controller.lambda", "controller.P", "controller.D")
SPECS = {
    "grid_6x20": 'scenario = "sine"\nstop = 0.1\n[grid]\n' + "\n".join(
        f'"{k}" = [{", ".join(str(100.0 + i) for i in range(20))}]' for k in KEYS) + "\n",
    "stop_1e12": 'scenario = "sine"\nstop = 1e12\n[grid]\n"controller.k" = [1.0]\n',
    "draws_1e8": ('scenario = "sine"\nstop = 0.1\n[monte_carlo]\ndraws = 100000000\n'
                  '"plant.d_amp" = {uniform = [0.0, 1.0]}\n'),
}
TINY = ('scenario = "sine"\nstop = 1e-4\nmetrics = ["max_e1"]\n[monte_carlo]\ndraws = 1000000\nseed = 1\n'
        '"plant.d_amp" = {uniform = [0.0, 1.0]}\n')


def refusal(tmp, name, text):
    path = Path(tmp) / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    cmd = ["/usr/bin/time", "-f", "%M", sys.executable, "-m", "psmc_cosim.cli", "sweep", str(path), "--out",
           str(Path(tmp) / "r.parquet"), "--no-progress"]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    lines = proc.stderr.strip().splitlines()
    return {"seconds": time.perf_counter() - t0, "exit": proc.returncode, "max_rss_mb": int(lines[-1]) / 1e3,
            "message": lines[0]}


def rss_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


def tiny_sweep(tmp, workers, marks):
    """Run the 10**6-run sweep until max(marks) rows; {first_s, rss_mb at each mark, runs_per_s}."""
    from psmc_cosim.errors import RunInterrupted
    from psmc_cosim.sweep import execute, spec

    path = Path(tmp) / "tiny.toml"
    path.write_text(TINY, encoding="utf-8")
    t0 = time.perf_counter()
    sweep = spec.load(path)
    loaded = time.perf_counter() - t0
    seen, out = [0], {}

    def on_row(row):
        seen[0] += 1
        n = seen[0]
        if n == 1:
            out["first_row_s"] = time.perf_counter() - t0
        if n in marks:
            out[f"rss_mb_{n}"], out[f"t_{n}"] = rss_mb(), time.perf_counter() - t0
        if n >= max(marks):
            raise KeyboardInterrupt

    try:
        execute.run(sweep, out=Path(tmp) / "tiny.parquet", workers=workers, on_row=on_row)
    except RunInterrupted:
        pass
    a, b = sorted(marks)
    out["load_s"] = loaded
    out["runs_per_s"] = (b - a) / (out[f"t_{b}"] - out[f"t_{a}"])
    return out


CASES = {"grid_6x20": "6 parameters × 20 values (64 million runs)", "stop_1e12": "`stop = 1e12`",
         "draws_1e8": "1e8 Monte Carlo draws"}


def write_markdown(snippet, path, result, workers, marks):
    """The printed figures as a table of cases (each refusal, then the 10**6-run sweep)."""
    rows = [[CASES[name], f"exit {r['exit']} in {r['seconds']:.2f} s, max RSS {r['max_rss_mb']:.0f} MB: "
                          f"`{re.sub(r'[^ ]*/(?=[^/ ]+[.]toml)', '', r['message'])}`"] for name, r in result.items() if name in CASES]
    t = result["tiny"]
    rows.append([f"10⁶ runs of 10 steps, {workers} worker(s)",
                 f"spec loaded in {t['load_s']:.2f} s, first row {t['first_row_s']:.2f} s after the start (the cluster's "
                 f"start included); RSS of the sweep's process {t[f'rss_mb_{marks[0]}']:.0f} MB after {marks[0]} rows, "
                 f"{t[f'rss_mb_{marks[1]}']:.0f} MB after {marks[1]}; {t['runs_per_s']:.0f} runs/s "
                 f"({1e3 / t['runs_per_s']:.2f} ms a run)"])
    snippet.write(path, ["case", "measured"], rows)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--rows", default="2000,20000")
    parser.add_argument("--json", action="store_true")
    add_option(parser)
    args = parser.parse_args(argv)
    snippet = Snippet.start()
    marks = tuple(int(x) for x in args.rows.split(","))
    with tempfile.TemporaryDirectory(prefix="bench_sizes_") as tmp:
        result = {name: refusal(tmp, name, text) for name, text in SPECS.items()}
        result["tiny"] = tiny_sweep(tmp, args.workers, marks)
    if args.markdown:
        write_markdown(snippet, args.markdown, result, args.workers, marks)
    if args.json:
        print(json.dumps(result))
        return 0
    for name in SPECS:
        r = result[name]
        print(f"{name}: exit {r['exit']} in {r['seconds']:.2f} s, max RSS {r['max_rss_mb']:.0f} MB: {r['message']}")
    t = result["tiny"]
    print(f"10**6 runs of 10 steps, {args.workers} worker(s): spec loaded in {t['load_s']:.2f} s, first row after "
          f"{t['first_row_s']:.2f} s; RSS {t[f'rss_mb_{marks[0]}']:.0f} MB after {marks[0]} rows, "
          f"{t[f'rss_mb_{marks[1]}']:.0f} MB after {marks[1]}; {t['runs_per_s']:.0f} runs/s "
          f"({1e3 / t['runs_per_s']:.2f} ms a run)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
