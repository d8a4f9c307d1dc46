"""The measurement behind the robot import's default margins (`design.spec_writer.ROBOT_MARGINS`) and its
slices: PYTHONPATH=$PWD python benchmarks/bench_margins.py [--robots UR5,DP,TwoDofs] [--steps 1e-3,1e-4] [--quick]

Per robot and step: ``psmc plant import`` by default (the controller's model with every chain link's mass
1.2x, as bench_robots.py; ``--quick`` passes ``--sampled-k``), then its premise run (10 s, recorded at
every step, `verdicts.slice_premises.traced_run`): max |q − q_d|, |q̇ − q̇_d| and |u − u_ref| per joint
(u_ref the model's torque along the reference; "u late" from the second slice on, the first holding the
start), the u margin the box gives each side without its relative part, the samples outside their slice's
box, the premises of `verdicts.premises.verify`, and the same spec at σ = γ = 1, k = 1 (its max |q − q_d|
over the same 10 s, `bench_robots.full_bandwidth_k1`).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path[:0] = [str(Path(__file__).parent), str(Path(__file__).resolve().parents[1])]
import bench_robots as robots  # noqa: E402

from psmc_cosim.plants import slices as cut, tube  # noqa: E402
from psmc_cosim.plants.generate import from_file  # noqa: E402
from psmc_cosim.sweep import runner  # noqa: E402
from psmc_cosim.verdicts import premises, slice_premises  # noqa: E402

robots.ROBOTS["DP"] = "double pendulum (2)"


def deviations(path, step, horizon=10.0):
    """{"q", "qd", "u", "u late": max deviation per joint, "margin": the u box's per-side margin without its
    relative part, "outside": samples outside their slice, "k"} of the spec's premise run."""
    spec, names = from_file(path)
    system, _ = premises.loop_system(spec, names, {})
    loop = runner.make_loop(system, horizon, step, (), premises.NEEDED)
    row, samples, t = slice_premises.traced_run(loop)
    q_d, qd_d, qdd_d = tube.evaluate(tube.parameters(spec.reference, spec.n), t)
    u_ref = cut.model_inverse(spec)(q_d, qd_d, qdd_d)
    late = t >= 2.0 / cut.slices_of(spec).count
    held = np.hstack([u_ref, cut.start_points(spec)])
    stated = tube.stated_margins(path)      # None for the σ = 1, k = 1 copy (no header)
    box, relative = spec.ranges["u"], (stated.u if stated else 0.0) * np.abs(u_ref).max(axis=1)
    margin = np.minimum(held.min(axis=1) - box[:, 0], box[:, 1] - held.max(axis=1)) - relative
    found = slice_premises.exits(cut.slices_of(spec), samples, t, spec.n)
    return {"q": np.abs(samples["q"] - q_d).max(axis=1), "qd": np.abs(samples["qd"] - qd_d).max(axis=1),
            "u": np.abs(samples["u"] - u_ref).max(axis=1), "u late": np.abs(samples["u"] - u_ref)[:, late].max(axis=1),
            "margin": margin, "outside": [v.text(k, cut.slices_of(spec)) for k, v in found.items() if v is not None],
            "k": spec.gains["k"], "reason": row["reason"]}


def measure(folder, robot, step, quick):
    start = time.perf_counter()
    path = robots.import_spec(folder, robot, step, quick)
    seconds = time.perf_counter() - start
    found = deviations(path, step)
    spec, names = from_file(path)
    held = [(p.key, p.holds) for p in premises.verify(spec, names, {}, step, 10.0)]
    k1 = deviations(robots.full_bandwidth_k1(path), step)
    np.set_printoptions(precision=4, linewidth=160)
    print(f"== {robot}, h = {step:g} s (import {seconds:.0f} s): k = {np.round(found['k'], 1)}")
    print(f"   premises: {held}")
    for key, label in (("q", "|q - q_d|"), ("qd", "|qd - qd_d|"), ("u", "|u - u_ref|"), ("u late", "|u - u_ref| after slice 1")):
        print(f"   max {label}: {found[key]}")
    print(f"   u margin without its relative part: {found['margin']}")
    print(f"   outside their slice: {found['outside'] or 'none'}")
    print(f"   max |q - q_d|: {found['q'].max():.4g} default, {k1['q'].max():.4g} at sigma = 1, k = 1 "
          f"(ratio {found['q'].max() / k1['q'].max():.2f})", flush=True)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", default="UR5,DP,TwoDofs")
    parser.add_argument("--steps", default="1e-3,1e-4")
    parser.add_argument("--quick", action="store_true", help="--sampled-k imports")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        for robot in args.robots.split(","):
            for step in (float(s) for s in args.steps.split(",")):
                measure(Path(folder), robot, step, args.quick)


if __name__ == "__main__":
    main()
