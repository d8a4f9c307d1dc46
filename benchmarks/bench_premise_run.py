"""The import's own premise run, its cost and what it widened: PYTHONPATH=$PWD python benchmarks/bench_premise_run.py

Per robot (bench_robots' UR5, Panda and TwoDofs by default, every chain link's mass 1.2x in the model) and step
(1 ms by default): ``psmc plant import`` with ``--no-premise-run`` (the spec as before), then its premise run's
FMUs built once (a premise run of 10 steps: a user's later ``psmc check --plant`` builds them anyway), then the
default import, which runs the premise run and widens the margins where the loop leaves the tube's slices
(`design.premise_margins`). Prints the seconds of both imports and of the build, the widenings and the premise's
state, read from the spec's header. ``--sampled-k`` passes that flag on (quick imports, no proved pass);
``--keep DIR`` keeps the specs.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path[:0] = [str(Path(__file__).parent), str(Path(__file__).resolve().parents[1])]
from _markdown import table  # noqa: E402
from bench_robots import import_spec  # noqa: E402

from psmc_cosim.design import premise_margins  # noqa: E402

HEADER = ["robot, h [s]", "import --no-premise-run [s]", "FMU build [s]", "import [s]", "widenings", "premise", "k (min..max), off -> on"]


def seconds(call):
    start = time.perf_counter()
    out = call()
    return out, time.perf_counter() - start


def k_range(spec):
    import tomllib

    k = tomllib.loads(spec.read_text(encoding="utf-8"))["controller"]["k"]
    return f"{min(k):.3g}..{max(k):.3g}"


def row(folder, robot, step, quick):
    off, t_off = seconds(lambda: import_spec(folder / "off", robot, step, quick, ["--no-premise-run"]))
    _, t_build = seconds(lambda: premise_margins.premise_run(off, horizon=10 * step))
    on, t_on = seconds(lambda: import_spec(folder / "on", robot, step, quick))
    lines = [x[2:] for x in on.read_text(encoding="utf-8").splitlines() if x.startswith("#   ")]
    rounds = [x for x in lines if x.strip().startswith("round ")]
    for x in rounds:
        print("   ", x.strip(), flush=True)
    last = next(x for x in lines if x.strip().startswith("premise "))
    state = "verified" if "premise verified" in last else "NOT verified"
    count = last.split(" after ")[1].split(" ")[0]
    return [f"{robot}, {step:g}", f"{t_off:.1f}", f"{t_build:.1f}", f"{t_on:.1f}", f"{count} ({len(rounds)} sides)", state,
            f"{k_range(off)} -> {k_range(on)}"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", default="UR5,Panda,TwoDofs", help="comma list of bench_robots' robots")
    parser.add_argument("--steps", default="1e-3", help="comma list of h [s]")
    parser.add_argument("--sampled-k", dest="sampled_k", action="store_true", help="import with --sampled-k")
    parser.add_argument("--keep", type=Path, help="keep the specs in this folder")
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or Path(tmp)
        for robot in args.robots.split(","):
            for step in (float(s) for s in args.steps.split(",")):
                rows.append(row(folder, robot, step, args.sampled_k))
                print(" | ".join(rows[-1]), flush=True)
    print(table(HEADER, rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
