"""The proofs of `psmc check --plant` (verdicts.proved): wall and CPU time and verdict of each condition.

    python benchmarks/bench_proofs.py [--plants examples/plants/arm2.toml,examples/plants/arm3.toml] [--budget 20]
                                      [--refined [--refined-budget S ...] [--refined-qd QD ...] [--refined-tube]]
                                      [--old-ranges] [--out docs/measured/proofs.md]
    python benchmarks/bench_proofs.py --tube-of SPEC [--margin q=0.05,qd=0.2,u=0.3]

For each spec, with its own [controller] gains (c2, k, D, P; h = its sample_time or 1e-5):
`verdicts.proved.prove_all` on its operating range, the wall and CPU time of the whole call (the
enclosures built from the sympy forms included) and each condition's status and rigorous bound.
With ``--refined``, the reaching condition of a manipulator spec once more, alone (`proved.reaching`:
the Taylor form and ``split="excess"`` where `enclosures.Enclosures.taylor`), with the whole budget;
with ``--refined-qd QD`` once more on q̇ ∈ [−QD, QD], with ``--refined-tube`` on q and q̇ of the
reference's tube (`spec_tube`, the plant-spec guide's rule for a hand-written spec; u the spec's range).
``--old-ranges``: each spec of OLD_RANGES once more with the range it had before the tube.
``--tube-of SPEC [--margin q=…,qd=…,u=…]``: only print the rule's [operating_range] of SPEC.
Then ``psmc check --plant examples/plants/underwater.toml --no-run``
and ``psmc check --c1 1e4 --c2 10`` (subprocesses: the interpreter's start and imports included),
their wall and CPU (user + system) seconds. The machine may be shared: the CPU time is the figure
that does not depend on the other processes, and the budget is CPU time (`intervals.clock`).
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import re
import tempfile
import pathlib
import resource
import subprocess
import sys
import time

import numpy as np
import sympy

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "benchmarks")]

from _markdown import Snippet  # noqa: E402

from psmc_cosim.plants import tube  # noqa: E402
from psmc_cosim.plants.load import load  # noqa: E402
from psmc_cosim.plants.spec import T  # noqa: E402
from psmc_cosim.plants.symbols import state_symbols  # noqa: E402
from psmc_cosim.verdicts.enclosures import build  # noqa: E402
from psmc_cosim.verdicts.plant_conditions import HORIZON  # noqa: E402
from psmc_cosim.verdicts.proved import DEFAULT_BUDGET, Budget, prove_all, reaching  # noqa: E402

DEFAULTS = {"c2": 10.0, "k": 1e5, "D": 1.0, "P": 1e4}
OLD_RANGES = {"examples/plants/arm3.toml": "q = [[-0.5, 1.1], [-0.5, 0.9], [-0.5, 0.8]]\nqd = [-2.0, 2.0]\nu = [-60.0, 60.0]\n"}
"""``--old-ranges``: the [operating_range] a spec had before it took the reference's tube (the span ± 0.5 rad)."""
COMMANDS = (["check", "--plant", "examples/plants/underwater.toml", "--no-run"], ["check", "--c1", "1e4", "--c2", "10"])


def gains(spec):
    return {k: np.broadcast_to(np.asarray(spec.gains.get(k, v), float), (spec.n,)) for k, v in DEFAULTS.items()}


def timed(fn):
    """(fn(), wall seconds, CPU seconds of this process)."""
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


def one(path, budget, lines, ranges=None):
    """prove_all on the spec at ``path``, or with its [operating_range] replaced by the TOML text ``ranges``."""
    spec, where = load(ROOT / path), ""
    if ranges is not None:
        text = re.sub(r"^\[operating_range\]\n(?:[^\[\n].*\n)*", "[operating_range]\n" + ranges, (ROOT / path).read_text(),
                      flags=re.M)
        with tempfile.TemporaryDirectory() as tmp:
            (pathlib.Path(tmp) / pathlib.Path(path).name).write_text(text)
            spec = load(pathlib.Path(tmp) / pathlib.Path(path).name)
        where = ", the range before the tube (" + "; ".join(ranges.strip().splitlines()) + ")"
    found, wall, cpu = timed(lambda: prove_all(spec, **gains(spec), step=spec.sample_time or 1e-5, budget=budget))
    lines += [f"\n## {spec.name} ({path}{where}), budget {budget:g} s: {wall:.1f} s wall, {cpu:.1f} s CPU\n",
              "| condition | status | bound |", "|---|---|---|"]
    for c in found:
        lines.append(f"| {c.name} | {c.status} | {'' if c.value is None else f'{c.value:.6g}'} |")
    return spec


def torque(spec, which):
    """u(q, q̇, q̈) on (n, m) arrays -> (n, m) of the spec's plant or model form (``which``):
    u = B⁻¹(A·q̈ − f − d), the torque the form needs along a trajectory."""
    form = spec.forms[which]
    n = spec.n
    qs, qds = state_symbols(n)
    qdds = sympy.symbols(f"qdd_1:{n + 1}", real=True)
    d = form.d if form.d is not None else sympy.zeros(n, 1)
    expr = (form.B.inv() * (form.A * sympy.Matrix(qdds) - form.f - d)).subs(spec.values(which))
    if expr.has(T):
        raise SystemExit(f"{spec.name}: the {which} depends on t; the tube's u is taken over q, q̇, q̈ only")
    fns = [sympy.lambdify([qs, qds, qdds], e, "numpy") for e in expr]

    def tau(q, qd, qdd):
        return np.stack([np.broadcast_to(np.asarray(fn(q, qd, qdd), float), np.shape(q)[1:]) for fn in fns])
    return tau


def spec_tube(spec, margins=None):
    """The plant-spec guide's rule for a hand-written spec's [operating_range] (`plants.tube.operating_set`):
    q and q̇ the reference's span ± margins.q, margins.qd; u the model's torque along the reference ± margins.u of
    its largest |value|, widened by the model's error in torque (max over the reference of |plant's − model's|),
    holding the first step's u = P·(p0 − q0) = 0 (the run starts the proxy at the plant) and both forms' torque
    that holds q0 at rest; cut to the actuator limits."""
    margins = margins or tube.Margins()
    model, plant = torque(spec, "model"), torque(spec, "plant")
    _, q, qd, qdd = tube.reference_hull(spec.reference, spec.n)
    need = np.max(np.abs(plant(q, qd, qdd) - model(q, qd, qdd)), axis=1)
    q0, zero = np.asarray(spec.initial["q0"], float).reshape(-1, 1), np.zeros((spec.n, 1))
    start = np.hstack([zero, model(q0, zero, zero), plant(q0, zero, zero)])      # u(0) = P·(p0 − q0) = 0: p0 = q0
    return tube.operating_set(spec.reference, spec.n, model, margins, limits={"u": spec.actuator_limits}, need=need,
                              points=start)


def tube_text(path, margins):
    """The rule's [operating_range] of a spec as TOML lines (``--tube-of``)."""
    box = spec_tube(load(ROOT / path), margins)

    def rows(b):            # rounded outward to 1e-3: the written box holds the rule's
        return "[" + ", ".join(f"[{math.floor(lo * 1e3) / 1e3:g}, {math.ceil(hi * 1e3) / 1e3:g}]" for lo, hi in b) + "]"
    return "\n".join([f"# {path}: the reference's tube, margins {margins.text()} (benchmarks/bench_proofs.py --tube-of)",
                      "[operating_range]"] + [f"{k} = {rows(np.asarray(box[k]))}" for k in ("q", "qd", "u")])


def refined(spec, budget, lines, where=None):
    """The reaching condition alone (`proved.reaching`, the Taylor form and split="excess" where it applies) with
    the whole budget, on the spec's box or ``where``: "tube" (q, q̇ of `spec_tube`, u the spec's) or QD (q̇ in ±QD)."""
    enc, _ = build(spec, HORIZON)
    if enc is None or enc.kind != "manipulator" or enc.box.u is None:
        return
    g = gains(spec)
    box, n = enc.box, enc.n
    lo, hi = box.lo.copy(), box.hi.copy()
    if where == "tube":
        rule = spec_tube(spec)
        lo, hi = np.concatenate([rule["q"][:, 0], rule["qd"][:, 0]]), np.concatenate([rule["q"][:, 1], rule["qd"][:, 1]])
    elif where is not None:
        lo[n:], hi[n:] = np.maximum(lo[n:], -where), np.minimum(hi[n:], where)
    enc = dataclasses.replace(enc, box=dataclasses.replace(box, lo=lo, hi=hi))
    c, wall, cpu = timed(lambda: reaching(enc, Budget(budget, 1), g["c2"], g["k"], g["D"]))
    text = ("" if where is None else "q, q̇ on the reference's tube (`bench_proofs.spec_tube`, default margins; "
            "not the spec's range), " if where == "tube" else f"q̇ in ±{where:g} (not the spec's range), ")
    lines.append(f"\nreaching of {spec.name} alone, split={enc.split}, {text}budget {budget:g} s: {wall:.1f} s wall, "
                 f"{cpu:.1f} s CPU: {c.detail.split('; so W')[0]}")


def command(argv):
    """(exit code, wall s, CPU s) of ``psmc ARGV`` in a subprocess."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    code = subprocess.run([sys.executable, "-m", "psmc_cosim.cli", *argv], cwd=ROOT, capture_output=True).returncode
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return code, wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plants", default="examples/plants/arm2.toml,examples/plants/arm3.toml")
    parser.add_argument("--budget", type=float, default=DEFAULT_BUDGET)
    parser.add_argument("--refined", action="store_true", help="also the reaching condition in the Taylor form")
    parser.add_argument("--refined-budget", type=float, action="append",
                        help="the refined run's CPU budget (repeatable; default: --budget)")
    parser.add_argument("--refined-qd", type=float, action="append",
                        help="also the refined run with q̇ in [-QD, QD] (repeatable; the spec is not changed)")
    parser.add_argument("--refined-tube", action="store_true",
                        help="also the refined run with q, q̇ on the reference's tube (the import's rule; u the spec's)")
    parser.add_argument("--old-ranges", action="store_true",
                        help="also each spec of OLD_RANGES with the range it had before the tube (prove_all, refined)")
    parser.add_argument("--out", help="also write the figures (markdown) to this file")
    parser.add_argument("--tube-of", metavar="SPEC", help="only print the rule's [operating_range] of SPEC (`spec_tube`)")
    parser.add_argument("--margin", default="", help=f"with --tube-of: {tube.MARGIN_FORM}")
    args = parser.parse_args(argv)
    if args.tube_of:
        print(tube_text(args.tube_of, tube.parse_margins(args.margin) if args.margin else tube.Margins()))
        return
    snippet = Snippet.start()
    shown = "".join(f" --refined-budget {x:g}" for x in args.refined_budget or ())
    shown += "".join(f" --refined-qd {x:g}" for x in args.refined_qd or ()) + (" --refined-tube" if args.refined_tube else "")
    shown += " --old-ranges" if args.old_ranges else ""
    lines = [f"# The proofs' speed: `python benchmarks/bench_proofs.py{' --refined' if args.refined else ''}{shown}`", "",
             "The budget is CPU time of the proving thread (`intervals.clock`): on a shared machine a proof takes "
             "longer in wall time, not fewer boxes."]
    for path in filter(None, args.plants.split(",")):
        spec = one(path, args.budget, lines)
        for seconds in (args.refined_budget or [args.budget]) if args.refined else ():
            refined(spec, seconds, lines)
            for qd in [*(args.refined_qd or ()), *(["tube"] if args.refined_tube else [])]:
                refined(spec, seconds, lines, qd)
        if args.old_ranges and path in OLD_RANGES:
            wide = one(path, args.budget, lines, OLD_RANGES[path])
            for seconds in (args.refined_budget or [args.budget]) if args.refined else ():
                refined(wide, seconds, lines)
    lines.append("")
    for cmd in COMMANDS:
        code, wall, cpu = command(cmd)
        lines.append(f"- `psmc {' '.join(cmd)}`: {wall:.1f} s wall, {cpu:.1f} s CPU, exit {code}")
    lines += ["", snippet.line()]
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if args.out:
        pathlib.Path(args.out).write_text(text)


if __name__ == "__main__":
    main()
