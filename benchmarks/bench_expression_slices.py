"""A sympy spec's proofs over the slices of its tube against its box (issue 29):

    PYTHONPATH=$PWD python benchmarks/bench_expression_slices.py examples/plants/arm3.toml [--slices 16,64] [--budget 20]

For the spec as written (its box) and for a copy with ``[operating_range] slices = N`` for each N: the CPU seconds
of `verdicts.proved.prove_all` with the spec's gains (its verdicts), then each supremum alone, to a relative gap
of 1e-3 or ``--budget`` CPU seconds, without a threshold: inf λ_min(M), inf λ_min(M̂), sup cond₂(M̂) and
sup max_i W_i/k_i (as `proved.reaching` takes it: the Taylor form, ``split="excess"``), each as
[estimate, bound] and its seconds. A manipulator-form spec with an operating_range.u.
"""
from __future__ import annotations

import argparse
import pathlib
import sys
import tempfile

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT)]

from psmc_cosim import intervals as iv  # noqa: E402
from psmc_cosim.plants.load import load  # noqa: E402
from psmc_cosim.plants.slices import slices_of  # noqa: E402
from psmc_cosim.verdicts.enclosures import build  # noqa: E402
from psmc_cosim.verdicts.plant_conditions import HORIZON  # noqa: E402
from psmc_cosim.verdicts.proved import prove_all  # noqa: E402

DEFAULTS = {"c2": 10.0, "k": 1e5, "D": 1.0, "P": 1e4}


def gains(spec):
    return {key: np.broadcast_to(np.asarray(spec.gains.get(key, v), float), (spec.n,)) for key, v in DEFAULTS.items()}


def reaching_ratio(w, k):
    """max_i W_i/k_i over boxes, with the worst i's shares of the Taylor excess (``split="excess"``)."""
    def ratio(a, z):
        v = w(a, z) / iv.Interval(k)
        per = w.shares(a, z) / k[:, None]
        return iv.Interval(v.lo.max(axis=-1), v.hi.max(axis=-1)), per[np.arange(len(a)), np.argmax(v.hi, axis=-1)]
    return ratio


def sups(spec, slices, budget):
    """The texts of the four suprema over the spec's box (``slices`` None) or its slices."""
    enc, reason = build(spec, HORIZON, slices=slices)
    if enc is None or enc.kind != "manipulator" or enc.box.u is None:
        raise SystemExit(f"{spec.path}: not a manipulator-form spec with an operating_range.u ({reason})")
    out = []
    for key, label in (("M", "λ_min(M)"), ("Mh", "λ_min(M̂)")):
        b = iv.minimize(iv.least_eigenvalue(enc.fn[key]), *enc.slice_for(key), budget=budget, rtol=1e-3)
        out.append(f"{label} in [{b.bound:.6g}, {b.estimate:.6g}] {b.seconds:.1f} s")
    b = iv.maximize(iv.condition(enc.fn["Mh"]), *enc.slice_for("Mh"), budget=budget, rtol=1e-3)
    out.append(f"cond₂(M̂) in [{b.estimate:.6g}, {b.bound:.6g}] {b.seconds:.1f} s")
    g = gains(spec)
    terms = enc.reaching_terms(g["c2"], g["D"])
    if len(terms) > 3:
        b = iv.maximize(reaching_ratio(terms[3], np.asarray(g["k"], float)), *enc.box.start(), budget=budget, rtol=1e-3,
                        split="excess", overshoot_width=enc.overshoot_width)
        out.append(f"max W_i/k_i in [{b.estimate:.6g}, {b.bound:.6g}] {b.seconds:.1f} s ({b.reason})")
    return out


def one(spec, slices, budget):
    g = gains(spec)
    t0 = iv.clock()
    found = prove_all(spec, **g, step=spec.sample_time or 1e-5, slices=slices)
    seconds = iv.clock() - t0
    where = "box" if slices is None else f"{slices.count} slices"
    print(f"{where}: prove_all {seconds:.2f} s CPU, {', '.join(c.status for c in found)}")
    print("   " + "; ".join(sups(spec, slices, budget)))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec")
    parser.add_argument("--slices", default="16,64")
    parser.add_argument("--budget", type=float, default=20.0)
    args = parser.parse_args(argv)
    text = pathlib.Path(args.spec).read_text(encoding="utf-8")
    if "\nslices" in text:
        raise SystemExit(f"{args.spec}: give the spec without [operating_range] slices")
    one(load(args.spec), None, args.budget)
    with tempfile.TemporaryDirectory() as tmp:
        for count in (int(x) for x in args.slices.split(",")):
            path = pathlib.Path(tmp) / pathlib.Path(args.spec).name
            path.write_text(text.replace("[operating_range]\n", f"[operating_range]\nslices = {count}\n", 1), encoding="utf-8")
            spec = load(path)
            one(spec, slices_of(spec), args.budget)


if __name__ == "__main__":
    main()
