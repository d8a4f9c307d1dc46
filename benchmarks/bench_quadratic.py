"""First- vs second-order forms on the UR5's tube (issue 29 "Speed"): PYTHONPATH=$PWD python benchmarks/bench_quadratic.py

Imports the UR5 as ``bench_ur5.py --parts proof --proof-import sampled`` does (1 ms, model masses 1.2x), builds
its robot enclosures over the tube (12 state axes + 6 scale factors split), and for boxes of a fraction
1/2, 1/4, 1/8, 1/16 of the range on every axis (``--boxes`` random ones inside the tube) prints the median
of (upper bound of max_i W_i/k_i over the box) / (its upper bound at the box's centre) with the affine
forms (`verdicts.affine`) and the quadratic ones (`verdicts.quadratic`, ``RobotEnclosures.order = 2``), and the CPU ms per box of each.
``--robots``: instead, ``psmc check --plant --no-run`` of the default import of arm3 (tests/robots/arm3.urdf, link3's
mass 1.08 kg in the model) and of the double pendulum (model masses 1.2x) at ORDER 1 and 2: the reaching line and CPU s.

Measured (Dec 2026, ``--boxes 32``, the machine's 2 cores under load 2.6-3; ratio: median (max); CPU ms per box;
"before": the same run just after on the code before `quadratic.matmul`'s batched products, `corners.quadratic_corners`'
pruned corners and the replays on `supports.Sparse` forms, whose ratios were the same to the digits printed):

| width | first order | second order | ms first | ms second | ms first, before | ms second, before |
|---|---|---|---|---|---|---|
| 1/2 | 52.6 (84.1) | 12.7 (19.6) | 4.3 | 17.4 | 4.6 | 22.0 |
| 1/4 | 5.25 (7.52) | 2.17 (2.51) | 4.2 | 11.3 | 4.2 | 19.9 |
| 1/8 | 1.79 (2.51) | 1.33 (1.47) | 4.2 | 11.5 | 4.3 | 19.6 |
| 1/16 | 1.23 (1.36) | 1.13 (1.19) | 4.0 | 11.3 | 4.0 | 18.9 |

The branch and bound (``bench_ur5.py --parts proof --proof-import sampled --proof-budgets B --proof-order 1|2``),
max_i W_i/k_i's bound (boxes): after 60 s CPU 281 (26623) at order 1, 446 (2047) at order 2 (570 with the split
rule's one-axis probes at order 2 too; order 1 after 2047 boxes: 426); after 300 s 204 (163839) at order 1,
79.2 (12287) at order 2 (364 with the probes at order 2). Order 2 only on batches narrower than 1/4 (1/8) of the
range on every axis, order 1 elsewhere: 325 (387) after 60 s. ``--robots``: arm3 proved at
both orders, bound 0.983 in 9.2 s CPU at order 1, 0.895 in 8.0 s at order 2; the double pendulum (model masses 1.2x)
failed at a point at both orders (max_i W_i/k_i ≥ 3.6), 1.6 s and 1.8 s, with the k of the import before it skipped
a bandwidth pair whose u box never settles (`design.proved_gains.proof_box`); its import now writes a k the check proves.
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
from psmc_cosim.verdicts import robot_sets  # noqa: E402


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
        best = np.maximum(best, ratio(robot_sets.build(spec)[0], c2, D, k, x, x, "lo"))
    return best


def boxes(box, fraction, count, rng):
    width = (box.hi - box.lo) * fraction
    lo = box.lo + rng.uniform(size=(count, len(box.lo))) * (box.hi - box.lo - width)
    return lo, lo + width


def robot_rows(folder):
    """[robot, order, the reaching line's verdict and bound, CPU s of psmc check] for arm3 and the double pendulum."""
    import re

    from bench_codegen import CHAINS as chains

    arm3 = Path(__file__).resolve().parents[1] / "tests" / "robots" / "arm3.urdf"
    pendulum = Path(chains["UR5 (6)"]).parents[2] / "double_pendulum_description" / "urdf" / "double_pendulum.urdf"
    rows = []
    for name, path, sets in (("arm3", arm3, ["--model-set", "link3.mass=1.08"]), ("double pendulum", pendulum, [])):
        spec = Path(folder) / f"{name.replace(' ', '_')}.toml"
        if name == "double pendulum":
            import xml.etree.ElementTree as ET
            root = ET.parse(path).getroot()
            moving = {j.find("child").get("link") for j in root.iter("joint")}
            masses = {link.get("name"): float(link.find("inertial/mass").get("value")) for link in root.iter("link")
                      if link.get("name") in moving and link.find("inertial/mass") is not None}
            sets = [x for link, m in masses.items() for x in ("--model-set", f"{link}.mass={1.2 * m!r}")]
        code, _, _ = timed(["plant", "import", path, "--out", spec, *sets, "--step", "1e-3"])
        assert code == 0, f"psmc plant import {name} exited {code}"
        for order in (1, 2):
            robot_enclosures.ORDER = order
            start = time.process_time()
            _, text, _ = timed(["check", "--plant", spec, "--no-run"])
            cpu = time.process_time() - start
            lines = text.strip().splitlines() or ["(no output)"]
            line = next((x for x in lines if "reaching" in x and "proved" in x.lower()), lines[-1])
            bound = re.search(r"(≤ [-\d.e+]+ < 1|between [-\d.e+]+ and [-\d.e+]+)", line)
            row = [name, str(order), line.strip()[:60] + (f" ({bound.group(1)})" if bound else ""), f"{cpu:.1f}"]
            print("| " + " | ".join(row) + " |", flush=True)
            rows.append(row)
        robot_enclosures.ORDER = 1
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--boxes", type=int, default=16)
    ap.add_argument("--fractions", default="2,4,8,16")
    ap.add_argument("--robots", action="store_true")
    args = ap.parse_args(argv)
    if args.robots:
        with tempfile.TemporaryDirectory() as tmp:
            print("| robot | order | reaching | CPU s |\n|---|---|---|---|")
            robot_rows(tmp)
        return
    with tempfile.TemporaryDirectory() as tmp:       # the spec's file stays: its header states the uncertainty
        spec, c2, k, D = spec_and_gains(tmp)
        table(spec, c2, k, D, args)


def table(spec, c2, k, D, args):
    """The ratios' table (module docstring)."""
    rng = np.random.default_rng(1)
    print("| width | first-order ratio: median (max) | second-order ratio: median (max) | ms/box first | ms/box second "
          "| min second-order bound / sampled value |")
    print("|---|---|---|---|---|---|")
    for frac in (1.0 / float(x) for x in args.fractions.split(",")):
        enc, _ = robot_sets.build(spec)
        assert enc.box.scales, "the spec states no uncertainty"
        lo, hi = boxes(enc.box, frac, args.boxes, rng)
        mid = 0.5 * lo + 0.5 * hi
        at = ratio(enc, c2, D, k, mid, mid)
        floor = sampled_floor(spec, c2, D, k, lo, hi, rng)
        row = [f"1/{round(1 / frac)}"]
        times = []
        for order in ("affine", "quadratic"):
            enc, _ = robot_sets.build(spec)
            enc.order = 1 if order == "affine" else 2
            start = time.process_time()
            up = ratio(enc, c2, D, k, lo, hi)
            times.append(1e3 * (time.process_time() - start) / len(lo))
            row.append(f"{np.median(up / at):.3g} (max {np.max(up / at):.3g})")
        print("| " + " | ".join(row + [f"{t:.1f}" for t in times] + [f"{np.min(up / floor):.3g}"]) + " |", flush=True)


if __name__ == "__main__":
    main()
