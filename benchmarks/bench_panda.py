"""The reaching proof on the Panda's tube: the bound/estimate of max_i W_i/k_i after a fixed CPU time, per method.

    PYTHONPATH=$PWD python benchmarks/bench_panda.py --spec SPEC [--slices 3,16,32,48] [--budget 20] [--whole 60]
        [--modes diag,chol,chol+expand] [--per-box N]

SPEC is an import of example-robot-data's Panda (``bench_robots.import_spec(folder, "Panda", h)``: every link's mass
1.2x in the model, ±10 % mass set, 64 time slices of the reference's tube); made in a temporary folder at h = 1e-4 s
(with ``--sampled-k``) unless ``--spec`` names one. For each mode and each slice j of ``--slices`` (alone), and with
``--whole S`` for the union of every slice (S CPU s), it runs the branch and bound of `verdicts.proved`'s reaching
condition, max_i W_i/k_i with the spec's k (without ``--threshold``, it tightens until the budget), and prints the proved
bound, the witnessed estimate, their ratio, the boxes and the stop. A mode is ``+``-joined words: ``diag`` / ``chol``
(`solves.BASIS`), ``expand`` (`robot_enclosures.SCALES = "expand"`), ``order1`` / ``order2``
(`robot_enclosures.ORDER`; the default's otherwise), ``smooth`` (u over the smooth box only, without a switching spec's
M̂(q)·Z, which the check adds), ``nominal`` (the nominal plant alone, the floor an enclosure of the set can reach),
``sens`` (the split rule "sensitivity" instead of the robot's "overshoot"), ``qwidth=F``, ``qdwidth=F`` (every slice's
q or q̇ box shrunk about its centre to F of its width: what smaller margins would give).

Measured (Dec 2026, this 2-core machine under load; CPU s; the bound and the estimate of max_i W_i/k_i over the union;
SPEC the h = 1e-4 import, "narrow128" the same spec edited by hand to margins q = 0.004, q̇ = 0.03 and slices = 128):

    --whole 120 --modes chol,chol+order2, h = 1e-4:  chol 124 s: 180 (est. 0.71); chol+order2 130 s: 7.53 (0.71)
    --whole 300 --modes chol+order2, h = 1e-4:       357 s: 7.57 (est. 0.81), 2980 boxes
    --whole 300 --modes chol+order2, narrow128:      395 s: 1.14 (est. 0.80), 3000 boxes
    --whole 120 --modes chol,chol+order2, h = 1e-3:  chol 122 s: 1655 (est. 0.71); chol+order2 196 s: 35.0 (0.71)
    before (`affine.solve` in the diagonal basis): unbounded (`psmc check --budget 150` on the 1 ms spec, 37 824 boxes)
    the UR5's 1 ms import, --whole 60 --threshold 1: diag proved in 24 s, chol 26 s, chol+order2 23 s (bound 0.63
    on the 64 start boxes)
    --per-box 128, h = 1e-4 (order 2, one batch of 128 boxes of half a slice's width, u over U + M̂(q)·Z; load 2.5-3.2):
    20.6-22.0 ms CPU per box with the batched products (`quadratic.matmul`), pruned corners (`corners.quadratic_corners`)
    and replays on supports (`supports.Sparse`), 73.1-79.5 ms before (three pairs of runs; the third 76.8)
    --whole 60 --modes chol+order2, h = 1e-4, the same change (load 2.5-3.4): 3008 boxes, bound 8.41 (est. 0.70),
    against 960 boxes, bound 9.60 (est. 0.70) before

``--per-box N`` prints that figure instead of the table.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path[:0] = [str(Path(__file__).parent), str(Path(__file__).resolve().parents[1])]

from psmc_cosim import intervals as iv  # noqa: E402
from psmc_cosim.plants.load import load  # noqa: E402
from psmc_cosim.plants.slices import slices_of  # noqa: E402
from psmc_cosim.verdicts import robot_enclosures, robot_sets, solves  # noqa: E402
from psmc_cosim.verdicts.proved import RTOL  # noqa: E402
from psmc_cosim.verdicts.robot_uncertainty import NOMINAL  # noqa: E402

DEFAULTS = {"basis": solves.BASIS, "scales": robot_enclosures.SCALES, "order": robot_enclosures.ORDER,
            "split": robot_enclosures.RobotEnclosures.split}


def configure(mode):
    """Set the modules' switches for ``mode`` (module docstring); returns the q and q̇ width factors."""
    words = mode.split("+")
    solves.BASIS = "diagonal" if "diag" in words else ("cholesky" if "chol" in words else DEFAULTS["basis"])
    robot_enclosures.SCALES = "expand" if "expand" in words else DEFAULTS["scales"]
    robot_enclosures.ORDER = 2 if "order2" in words else (1 if "order1" in words else DEFAULTS["order"])
    robot_enclosures.RobotEnclosures.split = "sensitivity" if "sens" in words else DEFAULTS["split"]
    widths = {key: float(w.split("=")[1]) for w in words for key in ("qwidth", "qdwidth") if w.startswith(key + "=")}
    return widths.get("qwidth", 1.0), widths.get("qdwidth", 1.0)


def ratio(w, k):
    """max_i W_i/k_i over boxes (rounded outward), as `proved.reaching` bounds it."""
    def enclose(lo, hi):
        v = w(lo, hi) / iv.Interval(k)
        return iv.Interval(v.lo.max(axis=-1), v.hi.max(axis=-1))
    return enclose


def narrowed(slices, factors):
    """The slices with every q (q̇) box shrunk about its centre to ``factors[0]`` (``[1]``) of its width."""
    out = {}
    for key, factor in zip(("q", "qd"), factors):
        x = np.asarray(getattr(slices, key), float)
        mid, rad = x.mean(axis=-1, keepdims=True), 0.5 * (x[..., 1:] - x[..., :1])
        out[key] = np.concatenate([mid - factor * rad, mid + factor * rad], axis=-1)
    return replace(slices, **out)


def run(spec, path, mode, rows, budget, threshold=None):
    """(bound, estimate, boxes, CPU s, stop) of max_i W_i/k_i over the slices ``rows`` (None: every one)."""
    factor = configure(mode)
    slices = narrowed(slices_of(spec), factor)
    if "nominal" in mode.split("+"):
        robot = spec.dynamics
        enc = robot_sets.from_models(robot.robot, robot.robot_model, spec.ranges["q"], spec.ranges["qd"], spec.ranges.get("u"),
                                     NOMINAL, spec, slices=slices)
    else:
        enc, _ = robot_sets.build(spec, slices=slices)
    gains = spec.gains
    c2, D, k = (np.broadcast_to(np.asarray(gains[key], float), (spec.n,)) for key in ("c2", "D", "k"))
    if spec.switching and "smooth" not in mode.split("+"):      # u over U + M̂(q)·Z, as psmc check takes it
        enc.switching = float(spec.sample_time) * k
    w = enc.reaching_terms(c2, D)[3]
    lo, hi = enc.box.start()
    if rows is not None:
        lo, hi = lo[rows], hi[rows]
    start = time.process_time()
    b = iv.maximize(ratio(w, k), lo, hi, budget=budget, rtol=RTOL, names=enc.box.names, split=enc.split, threshold=threshold)
    return b.bound, b.estimate, b.boxes, time.process_time() - start, b.reason


def per_box(spec, count, order=2, seed=0):
    """(CPU ms per box, boxes) of one call of the reaching objective at ``order`` on ``count`` boxes: each half the width
    of a random slice's start box on every axis, at a random place inside it (in CHUNK batches at order 2)."""
    robot_enclosures.ORDER = order
    try:
        enc, _ = robot_sets.build(spec, slices=slices_of(spec))
        c2, D, k = (np.broadcast_to(np.asarray(spec.gains[key], float), (spec.n,)) for key in ("c2", "D", "k"))
        if spec.switching:                                      # u over U + M̂(q)·Z, as `run` and psmc check take it
            enc.switching = float(spec.sample_time) * k
        w = enc.reaching_terms(c2, D)[3]
        lo, hi = enc.box.start()
        rng = np.random.default_rng(seed)
        rows = rng.integers(0, len(lo), count)
        span = hi[rows] - lo[rows]
        a = lo[rows] + rng.random(span.shape) * 0.5 * span
        b = a + 0.5 * span
        a[:, -1] = b[:, -1] = lo[rows, -1]                      # the slice coordinate
        w(a[:2], b[:2])                                         # the recordings' first use (not timed)
        start = time.process_time()
        w(a, b)
        return 1e3 * (time.process_time() - start) / count, count
    finally:
        robot_enclosures.ORDER = DEFAULTS["order"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", type=Path, help="the Panda's spec (default: imported at h = 1e-4 s, --sampled-k)")
    parser.add_argument("--slices", default="3,16,32,48", help="comma list of slice indices (each alone); '' for none")
    parser.add_argument("--budget", type=float, default=20.0, help="CPU s per slice")
    parser.add_argument("--whole", type=float, default=0.0, help="CPU s over the union of every slice (0: skip)")
    parser.add_argument("--threshold", type=float, default=None, help="stop once max_i W_i/k_i is decided against it "
                        "(1: the check's stop; default none, tighten until the budget)")
    parser.add_argument("--modes", default="diag,chol", help="comma list of modes (module docstring)")
    parser.add_argument("--per-box", type=int, default=0, help="instead: CPU ms per box of one batch of this many boxes "
                        "at order 2 (`per_box`)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        path = args.spec
        if path is None:
            import bench_robots
            path = bench_robots.import_spec(Path(tmp), "Panda", 1e-4, quick=True)
        spec = load(path)
        if args.per_box:
            ms, count = per_box(spec, args.per_box)
            print(f"order 2: {ms:.1f} ms CPU per box ({count} boxes of half a slice's width)")
            return 0
        print(f"spec {path}; k = ({', '.join(f'{x:.4g}' for x in np.ravel(spec.gains['k']))})")
        print("| slice | mode | CPU s | bound | estimate | bound/estimate | boxes | stop |")
        print("|---|---|---|---|---|---|---|---|")
        jobs = [(str(j), [int(j)], args.budget) for j in args.slices.split(",") if j.strip()]
        jobs += [("all", None, args.whole)] if args.whole > 0 else []
        for label, rows, budget in jobs:
            for mode in args.modes.split(","):
                bound, estimate, boxes, seconds, reason = run(spec, path, mode, rows, budget, args.threshold)
                print(f"| {label} | {mode} | {seconds:.0f} | {bound:.4g} | {estimate:.4g} | {bound / estimate:.3g} | "
                      f"{boxes} | {reason} |", flush=True)
        configure("")
    return 0


if __name__ == "__main__":
    sys.exit(main())
