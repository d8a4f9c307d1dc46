"""Cost of one communication step of an n-DOF loop through the sweep path (issue 21), printed:

* ``paper 1-DOF`` and ``arm2``: the paper's sine (the built-in underwater vehicle, PSMC) and the
  2-link arm of examples/plants/arm2.toml (its sine, its PSMC), each with its Monitor (the tracking
  group: e1, s, u, p, q, q_d) in one FMI 2 container FMU, run by psmc_cosim.sweep.runner.run
  exactly as a sweep runs it; the figure is the row's ``step_us`` (stepping and reading the
  metrics, not extracting and instantiating the container). The issue asks arm2 / paper <= 2.5.
* ``chain n`` (n = 1, 2, 3, 6): a generated spec in general form, a chain of n unit masses joined
  by springs (each mass to its neighbours, the first also to a wall) with damping:

      q̈_i = (−k (2 q_i − q_{i−1} − q_{i+1}) − c q̇_i + u_i) / m + d,   q_0 = 0, q_{n+1} = q_n
                                            (the last mass has one neighbour: −k (q_n − q_{n−1}))

  the controller's model the same chain with m 10 % high (k, c exact); each coordinate tracks its own sine.
  The growth exponent is the least-squares slope of log(cost) on log(n) over n = 1, 2, 3, 6 (the
  issue asks no faster than n², a slope <= 2).

Every figure is the median (and the least) of R runs interleaved (paper, arm, chain 1, 2, 3, 6, then
again), so that a slow spell of a shared machine hits every loop alike; the arm's ratio is also the
median of the R ratios of a round's arm run to the paper run just before it (pairing keeps the
ratio meaningful while the machine's speed drifts).

    PYTHONPATH=$PWD python benchmarks/bench_ndof.py [--stop S] [--repeat R] [--json]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import tempfile
from pathlib import Path

import numpy as np

from psmc_cosim.cosim import scenarios
from psmc_cosim.cosim.system import with_monitor
from psmc_cosim.plants.generate import from_file
from psmc_cosim.sweep import runner

from _markdown import Snippet, add_option

ROOT = Path(__file__).resolve().parents[1]
STEP = 1e-5
CHAIN_SIZES = (1, 2, 3, 6)


def chain_spec(n):
    """The TOML text of the n-mass chain (module docstring)."""
    names = [f"m{i}" for i in range(1, n + 1)]

    def spring(i, mass, k="k", c="c"):
        left = f"{names[i - 1]}" if i > 0 else "0"
        q = names[i]
        if i == n - 1 and n > 1:
            force = f"-{k}*({q} - {left})"
        else:
            right = names[i + 1] if i + 1 < n else "0"
            force = f"-{k}*(2*{q} - {left} - {right})"
        return f'"({force} - {c}*qd_{q})/{mass}"'

    def vec(mass, k="k", c="c"):
        return "[" + ", ".join(spring(i, mass, k, c) for i in range(n)) + "]"

    def diag(mass):
        rows = [", ".join(f'"1/{mass}"' if i == j else '"0"' for j in range(n)) for i in range(n)]
        return "[" + ", ".join(f"[{r}]" for r in rows) + "]"

    return f"""name = "Chain{n}"
description = "A chain of {n} masses and springs (benchmarks/bench_ndof.py)"
q = [{", ".join(f'"{q}"' for q in names)}]
units = {{ q = "m", qd = "m/s", u = "N" }}

[parameters]
m = {{ value = 1.0, unit = "kg", min = 0, min_exclusive = true, description = "Each mass" }}
k = {{ value = 50.0, unit = "N/m", min = 0, description = "Each spring" }}
c = {{ value = 0.5, unit = "N.s/m", min = 0, description = "Damping of each mass" }}

[plant]
f = {vec("m")}
B = {diag("m")}
d = [{", ".join(['"0.1"'] * n)}]

[model]
f = {vec("m_hat", "k_hat", "c_hat")}
B = {diag("m_hat")}

[model.parameters]
m_hat = {{ value = 1.1, unit = "kg", min = 0, min_exclusive = true, description = "Estimated mass" }}
k_hat = {{ value = 50.0, unit = "N/m", min = 0, description = "Each spring as the controller knows it" }}
c_hat = {{ value = 0.5, unit = "N.s/m", min = 0, description = "Damping as the controller knows it" }}

[operating_range]
q = [-1.0, 1.0]
qd = [-5.0, 5.0]
u = [-200.0, 200.0]

[reference]
shape = "sine"
amplitude = 0.1
period = 2.0
offset = 0.0

[initial]
q0 = -0.1
"""


def loop_of(system, stop):
    """The sweep's Loop of ``system`` with its Monitor (tracking group only)."""
    return runner.make_loop(with_monitor(system, groups=()), stop, STEP, keys=(), metrics=("max_e1",))


def loops(stop, folder):
    out = {"paper 1-DOF": loop_of(scenarios.get("sine").system(), stop)}
    spec, names = from_file(ROOT / "examples" / "plants" / "arm2.toml")
    out["arm2"] = loop_of(scenarios.for_plant("sine", spec, names, "PSMC").system(), stop)
    for n in CHAIN_SIZES:
        path = Path(folder) / f"chain{n}.toml"
        path.write_text(chain_spec(n), encoding="utf-8")
        spec, names = from_file(path)
        out[f"chain {n}"] = loop_of(scenarios.for_plant("sine", spec, names, "PSMC").system(), stop)
    return out


def measure(stop, repeat):
    with tempfile.TemporaryDirectory(prefix="bench-ndof-") as folder:
        built = loops(stop, folder)
        for loop in built.values():          # instantiate each once before the clock
            runner.run(loop, 0, {})
        times = {key: [] for key in built}
        for _ in range(repeat):
            for key, loop in built.items():
                row = runner.run(loop, 0, {})
                if row["diverged"]:
                    raise SystemExit(f"{key}: {row['reason']}")
                times[key].append(row["step_us"])
    figures = {key: {"median_us": statistics.median(v), "min_us": min(v)} for key, v in times.items()}
    paired = [a / p for a, p in zip(times["arm2"], times["paper 1-DOF"])]
    return figures, statistics.median(paired)


def exponent(figures, which="median_us"):
    """Least-squares slope of log(cost) on log(n) over the chain sizes."""
    n = np.log(np.array(CHAIN_SIZES, dtype=float))
    y = np.log(np.array([figures[f"chain {k}"][which] for k in CHAIN_SIZES]))
    return float(np.polyfit(n, y, 1)[0])


def write_markdown(snippet, args, figures, ratios, slopes):
    """The table of the printed figures and the two ratios, as the guide includes it."""
    rows = [[key, f"{f['median_us']:.2f}", f"{f['min_us']:.2f}"] for key, f in figures.items()]
    extra = (f"arm2 / paper 1-DOF: **{ratios[0]:.2f}** (median of the {args.repeat} paired ratios), "
             f"{ratios[1]:.2f} (ratio of the medians), {ratios[2]:.2f} (of the least); the issue's bound 2.5. "
             f"Chain growth exponent (slope of log cost on log n, n = {', '.join(map(str, CHAIN_SIZES))}): "
             f"**{slopes[0]:.2f}** (medians), {slopes[1]:.2f} (least); the issue's bound 2.")
    note = f"h = {STEP:g} s, {math.floor(args.stop / STEP + 1e-9)} steps a run, R = {args.repeat} runs interleaved"
    snippet.write(args.markdown, ["loop", "median µs/step", "least µs/step"], rows, note=note, extra=extra)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--stop", type=float, default=0.5, help="seconds of each run (default 0.5: 5e4 steps)")
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--json", action="store_true")
    add_option(p)
    args = p.parse_args(argv)
    snippet = Snippet.start()
    figures, paired = measure(args.stop, args.repeat)
    ratio = figures["arm2"]["median_us"] / figures["paper 1-DOF"]["median_us"]
    ratio_min = figures["arm2"]["min_us"] / figures["paper 1-DOF"]["min_us"]
    slope, slope_min = exponent(figures), exponent(figures, "min_us")
    load = os.getloadavg()
    if args.markdown:
        write_markdown(snippet, args, figures, (paired, ratio, ratio_min), (slope, slope_min))
    if args.json:
        print(json.dumps({"figures": figures, "arm_ratio": ratio, "arm_ratio_min": ratio_min, "arm_ratio_paired": paired, "exponent": slope,
                          "exponent_min": slope_min, "loadavg": load, "stop": args.stop, "repeat": args.repeat}))
        return 0
    print(f"cost per communication step through the sweep path (runner.run, h = {STEP:g} s, "
          f"{math.floor(args.stop / STEP + 1e-9)} steps a run, median and least of {args.repeat}; "
          f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} cores)")
    print(f"{'loop':<14}{'median us':>12}{'least us':>12}")
    for key, f in figures.items():
        print(f"{key:<14}{f['median_us']:>12.3f}{f['min_us']:>12.3f}")
    print(f"arm2 / paper 1-DOF: {paired:.2f} (median of the {args.repeat} paired ratios, arm run right after the "
          f"paper loop), {ratio:.2f} (ratio of the medians), {ratio_min:.2f} (of the least); the issue's bound 2.5")
    print(f"chain growth exponent (slope of log cost on log n, n = {', '.join(map(str, CHAIN_SIZES))}): "
          f"{slope:.2f} (median), {slope_min:.2f} (least); the issue's bound 2")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
