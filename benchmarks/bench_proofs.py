"""The proofs of `psmc check --plant` (verdicts.proved): wall time and verdict of each condition.

    python benchmarks/bench_proofs.py [--plants examples/plants/arm2.toml,examples/plants/arm3.toml] [--budget 20]

For each spec, with its own [controller] gains (c2, k, D, P; h = its sample_time or 1e-5):
`verdicts.proved.prove_all` on its operating range, the wall time of the whole call (the enclosures
built from the sympy forms included) and each condition's status and rigorous bound; then the wall
time of ``psmc check --plant examples/plants/underwater.toml --no-run`` (a subprocess: the
interpreter's start and imports included), the paper's scalar plant.
"""
from __future__ import annotations

import argparse
import pathlib
import subprocess
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from psmc_cosim.plants.load import load  # noqa: E402
from psmc_cosim.verdicts.proved import DEFAULT_BUDGET, prove_all  # noqa: E402

DEFAULTS = {"c2": 10.0, "k": 1e5, "D": 1.0, "P": 1e4}


def gains(spec):
    return {k: np.broadcast_to(np.asarray(spec.gains.get(k, v), float), (spec.n,)) for k, v in DEFAULTS.items()}


def one(path, budget):
    spec = load(ROOT / path)
    t0 = time.perf_counter()
    found = prove_all(spec, **gains(spec), step=spec.sample_time or 1e-5, budget=budget)
    wall = time.perf_counter() - t0
    print(f"\n## {spec.name} ({path}), budget {budget:g} s: {wall:.1f} s wall\n")
    print("| condition | status | bound |")
    print("|---|---|---|")
    for c in found:
        value = "" if c.value is None else f"{c.value:.6g}"
        print(f"| {c.name} | {c.status} | {value} |")
    return wall


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plants", default="examples/plants/arm2.toml,examples/plants/arm3.toml")
    parser.add_argument("--budget", type=float, default=DEFAULT_BUDGET)
    args = parser.parse_args(argv)
    for path in filter(None, args.plants.split(",")):
        one(path, args.budget)
    t0 = time.perf_counter()
    code = subprocess.run([sys.executable, "-m", "psmc_cosim.cli", "check", "--plant", "examples/plants/underwater.toml",
                           "--no-run"], cwd=ROOT, capture_output=True).returncode
    print(f"\npsmc check --plant examples/plants/underwater.toml --no-run: {time.perf_counter() - t0:.1f} s wall, exit {code}")


if __name__ == "__main__":
    main()
