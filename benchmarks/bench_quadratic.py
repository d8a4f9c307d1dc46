"""First- vs second-order forms on the UR5's tube (issue 29 "Speed"): PYTHONPATH=$PWD python benchmarks/bench_quadratic.py

Imports the UR5 as ``bench_ur5.py --parts proof --proof-import sampled`` does (1 ms, model masses 1.2x), builds
its robot enclosures over the tube (12 state axes + 6 scale factors split), and for boxes of a fraction
1/2, 1/4, 1/8, 1/16 of the range on every axis (``--boxes`` random ones inside the tube) prints the median
of (upper bound of max_i W_i/k_i over the box) / (its upper bound at the box's centre) with the affine
forms (`verdicts.affine`) and the quadratic ones (`verdicts.quadratic`, ``RobotEnclosures.order = 2``), and the CPU ms per box of each.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

sys.path[:0] = [str(Path(__file__).parent), str(Path(__file__).resolve().parents[1]),
                str(Path(__file__).resolve().parents[1] / "tests")]
from bench_codegen import CHAINS  # noqa: E402
from bench_ur5 import MASSES, timed  # noqa: E402

from psmc_cosim.plants.load import load  # noqa: E402
from psmc_cosim.verdicts import robot_enclosures  # noqa: E402


def spec_and_gains(folder):
    spec = Path(folder) / "ur5_proof.toml"
    sets = [x for link, m in MASSES.items() for x in ("--model-set", f"{link}.mass={1.2 * m!r}")]
    code, _, _ = timed(["plant", "import", CHAINS["UR5 (6)"], "--out", spec, *sets, "--step", "1e-3", "--sampled-k"])
    assert code == 0, f"psmc plant import exited {code}"
    ctrl = tomllib.loads(spec.read_text())["controller"]
    return load(spec), *(np.asarray(ctrl[g], float) for g in ("c2", "k", "D"))


def ratio(enc, c2, D, k, lo, hi, end="hi"):
    """The upper (``end`` "hi") or lower ("lo") bound of max_i W_i/k_i over each box (K,)."""
    w = enc.reaching_terms(c2, D)[3](lo, hi)
    return np.max(getattr(w, end) / k, axis=-1)


def sampled_floor(spec, c2, D, k, lo, hi, rng, points=8):
    """A lower bound of max_i W_i/k_i over each box: the largest lower end of its point enclosures at random points."""
    best = np.zeros(len(lo))
    for _ in range(points):
        x = lo + rng.uniform(size=lo.shape) * (hi - lo)
        best = np.maximum(best, ratio(robot_enclosures.build(spec)[0], c2, D, k, x, x, "lo"))
    return best


def boxes(box, fraction, count, rng):
    width = (box.hi - box.lo) * fraction
    lo = box.lo + rng.uniform(size=(count, len(box.lo))) * (box.hi - box.lo - width)
    return lo, lo + width


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--boxes", type=int, default=16)
    ap.add_argument("--fractions", default="2,4,8,16")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        spec, c2, k, D = spec_and_gains(tmp)
    rng = np.random.default_rng(1)
    print("| width | first-order ratio (median) | second-order ratio (median) | ms/box first | ms/box second "
          "| min second-order bound / sampled value |")
    print("|---|---|---|---|---|---|")
    for frac in (1.0 / float(x) for x in args.fractions.split(",")):
        enc, _ = robot_enclosures.build(spec)
        lo, hi = boxes(enc.box, frac, args.boxes, rng)
        mid = 0.5 * lo + 0.5 * hi
        at = ratio(enc, c2, D, k, mid, mid)
        floor = sampled_floor(spec, c2, D, k, lo, hi, rng)
        row = [f"1/{round(1 / frac)}"]
        times = []
        for order in ("affine", "quadratic"):
            enc, _ = robot_enclosures.build(spec)
            enc.order = 1 if order == "affine" else 2
            start = time.process_time()
            up = ratio(enc, c2, D, k, lo, hi)
            times.append(1e3 * (time.process_time() - start) / len(lo))
            row.append(f"{np.median(up / at):.3g}")
        print("| " + " | ".join(row + [f"{t:.1f}" for t in times] + [f"{np.min(up / floor):.3g}"]) + " |", flush=True)


if __name__ == "__main__":
    main()
