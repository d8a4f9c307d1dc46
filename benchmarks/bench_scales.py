"""The plants' scale factors split by the branch and bound vs expanded (`verdicts.robot_scales`), on the UR5's tube.

    PYTHONPATH=$PWD python benchmarks/bench_scales.py [--spec ur5_h0.001.toml] [--slices 16,40] [--budgets 10,30]
        [--whole 60] [--modes split,expand,nominal] [--switching]

The spec is the default import of example-robot-data's UR5 at h = 1 ms with the model's masses 1.2x (``bench_ur5.py``'s
import; made in a temporary folder unless ``--spec`` names one), its stated uncertainty ±10 % on every body. For each
time slice j of 64 of the reference (its states at 9 times, q ± 0.01 rad, q̇ ± 0.05 rad/s, u the model's torque ± the
spec's own u margin), and each budget (CPU s shared by the 6 joints, `robot_sets.reaching_bounds`), it prints the
proved bound and the witnessed estimate of W_i over k_i (the spec's k) for: ``split`` (α coordinates of the box,
`robot_enclosures.SCALES = "split"`), ``expand`` (`robot_scales`) and ``nominal`` (the nominal plant alone: the floor
either can reach). ``--whole S``: the same over the spec's whole operating range (`proved_reaching`'s box) with S s.
``--switching``: u over the u box + M̂(q)·Z, |z_j| <= h·k_j with the spec's h and k (`verdicts.switching_set`; its
figures on arm3 are in `verdicts.robot_scales`' docstring).

Measured (Dec 2026, this 2-core machine, `python benchmarks/bench_scales.py --spec /tmp/robodocs/ur5_h0.001.toml`):
| slice | budget s | mode | bound/k per joint | estimate/k per joint |
|---|---|---|---|---|
| 16/64 | 10 | split | 0.339 1.149 1.344 0.937 0.419 1.255 | 0.108 0.535 0.602 0.588 0.128 0.537 |
| 16/64 | 10 | expand | 0.244 0.728 0.767 0.702 0.282 0.658 | 0.155 0.551 0.564 0.556 0.116 0.480 |
| 16/64 | 10 | nominal | 0.125 0.376 0.388 0.373 0.106 0.331 | 0.121 0.367 0.377 0.368 0.094 0.326 |
| 16/64 | 30 | split | 0.328 1.093 1.282 0.911 0.389 1.213 | 0.171 0.538 0.602 0.588 0.128 0.537 |
| 16/64 | 30 | expand | 0.233 0.655 0.687 0.647 0.227 0.598 | 0.174 0.551 0.564 0.556 0.116 0.480 |
| 16/64 | 30 | nominal | 0.125 0.374 0.385 0.373 0.102 0.331 | 0.122 0.367 0.377 0.368 0.095 0.326 |
| 40/64 | 10 | split | 0.716 1.388 1.546 0.990 0.707 1.339 | 0.374 0.566 0.479 0.529 0.196 0.544 |
| 40/64 | 10 | expand | 0.568 0.801 0.690 0.666 0.448 0.704 | 0.375 0.586 0.472 0.507 0.177 0.495 |
| 40/64 | 10 | nominal | 0.269 0.404 0.333 0.343 0.159 0.339 | 0.258 0.393 0.316 0.337 0.138 0.331 |
| 40/64 | 30 | split | 0.659 1.240 1.353 0.924 0.630 1.266 | 0.379 0.573 0.481 0.529 0.202 0.544 |
| 40/64 | 30 | expand | 0.491 0.713 0.589 0.602 0.333 0.645 | 0.375 0.586 0.472 0.507 0.177 0.495 |
| 40/64 | 30 | nominal | 0.266 0.401 0.327 0.343 0.152 0.337 | 0.259 0.393 0.316 0.337 0.138 0.331 |
| whole | 60 | split | 239 213 276 110 364 132 | 0.658 0.673 0.755 0.756 0.610 0.757 |
| whole | 60 | expand | 176 146 180 81 283 226 | 0.693 0.704 0.722 0.729 0.681 0.715 |
| whole | 60 | nominal | 7.01 5.72 7.22 3.20 10.5 3.54 | 0.473 0.477 0.483 0.481 0.465 0.482 |
k = (211, 951, 2015, 4377, 259, 2812), the spec's. After 30 s the expansion's bound is 1.1-1.8x the best estimate
of either mode on the slices (split: 1.5-3.0x; joint 5 the widest in both) and 1.7-2.2x the nominal plant's bound
(split: 2.4-4.1x); after 10 s it is below split's after 30 s on every joint of both slices.
Its estimates are rigorous lower bounds of the sup over α (the affine part's worst δ minus the remainders), a little
below split's, which are exact at α's corners (slice 16, joint 3: 0.564 vs 0.602). "whole" is `proved_reaching`'s box
(the spec's whole operating range, the same `reaching_bounds`): both far above the nominal plant's bound there,
the expansion 1.3-1.5x below split on five joints, above it on joint 6 (226 vs 132; an earlier revision, without the
per-pair second order, measured 109 there: the shares of the one budget per joint vary run to run). CPU ms per box
(UR5 slice 16, 64 boxes of 1/16 of it per axis): expand 7.3, split 3.7 (which also splits the six α axes).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

sys.path[:0] = [str(Path(__file__).parent), str(Path(__file__).resolve().parents[1])]

from psmc_cosim.design import tube_bounds  # noqa: E402
from psmc_cosim.plants import tube  # noqa: E402
from psmc_cosim.plants.load import load  # noqa: E402
from psmc_cosim.verdicts import robot_enclosures as renc  # noqa: E402
from psmc_cosim.verdicts import robot_sets  # noqa: E402
from psmc_cosim.verdicts.robot_uncertainty import NOMINAL, stated_uncertainty  # noqa: E402

SLICES = 64
MARGINS = {"q": 0.01, "qd": 0.05}


def hull(x):
    return np.stack([x.min(axis=1), x.max(axis=1)], axis=1)


def slice_boxes(path, spec, j):
    """{"q", "qd", "u": (n, 2)} of time slice j of SLICES: the reference's hull over it ± the margins (u: the
    spec's own margin over the whole tube's torque hull), within the spec's range."""
    n, est = spec.n, spec.dynamics.robot_model
    par = tube.parameters(tomllib.loads(path.read_text(encoding="utf-8"))["reference"], n)
    window = tube.window(par)
    inverse = tube_bounds.inverse(est)
    q, qd, qdd = tube.evaluate(par, tube.times(par, window))
    box = {key: np.asarray(spec.ranges[key], float) for key in ("q", "qd", "u")}
    u_all = hull(np.asarray(inverse(q, qd, qdd)))
    margin = {"q": np.full((n, 2), MARGINS["q"]), "qd": np.full((n, 2), MARGINS["qd"]),
              "u": np.stack([u_all[:, 0] - box["u"][:, 0], box["u"][:, 1] - u_all[:, 1]], axis=1)}
    t = np.linspace(j * window / SLICES, (j + 1) * window / SLICES, 9)
    q, qd, qdd = tube.evaluate(par, t)
    out = {}
    for key, v in (("q", q), ("qd", qd), ("u", np.asarray(inverse(q, qd, qdd)))):
        h = hull(v)
        out[key] = np.stack([np.maximum(h[:, 0] - margin[key][:, 0], box[key][:, 0]),
                             np.minimum(h[:, 1] + margin[key][:, 1], box[key][:, 1])], axis=1)
    if j == 0:
        out["u"] = box["u"]          # the first slice holds the start's torques
    return out


def run(spec, boxes, mode, budget, switching=False):
    """(bound/k, estimate/k, CPU s) of W over the boxes with the scale factors' ``mode``; with ``switching`` u over the
    u box + M̂(q)·Z, |z_j| <= h·k_j (h the spec's sample time, k its gains: `verdicts.switching_set`)."""
    robot, gains = spec.dynamics, spec.gains
    c2, D, k = (np.asarray(gains[key], float) for key in ("c2", "D", "k"))
    renc.SCALES = "expand" if mode == "expand" else "split"
    unc = NOMINAL if mode == "nominal" else stated_uncertainty(spec)
    start = time.process_time()
    enc = robot_sets.from_models(robot.robot, robot.robot_model, boxes["q"], boxes["qd"], boxes["u"], unc, spec)
    if switching:
        enc.switching = float(spec.sample_time) * k
    bounds = robot_sets.reaching_bounds(enc, c2, D, budget)
    seconds = time.process_time() - start
    return np.array([b.bound for b in bounds]) / k, np.array([b.estimate for b in bounds]) / k, seconds


def row(label, budget, mode, result):
    bound, estimate, seconds = result
    return f"| {label} | {budget:g} | {mode} | {_fmt(bound)} | {_fmt(estimate)} | {seconds:.0f} |"


def _fmt(v):
    return " ".join(f"{x:.3f}" for x in v)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", type=Path, help="the UR5's spec (default: imported as bench_ur5.py does)")
    parser.add_argument("--slices", default="16,40")
    parser.add_argument("--budgets", default="10,30")
    parser.add_argument("--whole", type=float, default=60.0, help="budget of the whole range (0: skip)")
    parser.add_argument("--modes", default="split,expand,nominal")
    parser.add_argument("--switching", action="store_true", help="u over the u box + M̂(q)·Z (h·k of the spec)")
    args = parser.parse_args(argv)
    path = args.spec
    if path is None:
        import bench_ur5
        path = bench_ur5.import_ur5(Path(tempfile.mkdtemp()), 1e-3)[0]
    spec = load(path)
    modes = args.modes.split(",")
    print(f"k = {np.asarray(spec.gains['k'], float).round(0)}")
    print("| slice | budget s | mode | bound/k per joint | estimate/k per joint | CPU s |\n|---|---|---|---|---|---|")
    for j in (int(x) for x in args.slices.split(",") if x):
        boxes = slice_boxes(path, spec, j)
        for budget in (float(x) for x in args.budgets.split(",")):
            for mode in modes:
                print(row(f"{j}/{SLICES}", budget, mode, run(spec, boxes, mode, budget, args.switching)), flush=True)
    if args.whole > 0:
        boxes = {key: np.asarray(spec.ranges[key], float) for key in ("q", "qd", "u")}
        for mode in modes:
            print(row("whole", args.whole, mode, run(spec, boxes, mode, args.whole, args.switching)), flush=True)


if __name__ == "__main__":
    main()
