"""The proofs of `psmc check --plant` (verdicts.proved): wall and CPU time and verdict of each condition.

    python benchmarks/bench_proofs.py [--plants examples/plants/arm2.toml,examples/plants/arm3.toml] [--budget 20]
                                      [--refined [--refined-budget S ...] [--refined-qd QD ...] [--refined-tube]]
                                      [--out docs/measured/proofs.md]

For each spec, with its own [controller] gains (c2, k, D, P; h = its sample_time or 1e-5):
`verdicts.proved.prove_all` on its operating range, the wall and CPU time of the whole call (the
enclosures built from the sympy forms included) and each condition's status and rigorous bound.
With ``--refined``, the reaching condition of a manipulator spec once more, alone, with the whole
budget, its p and Q in the second-order Taylor form (`enclosures.reaching_terms(taylor=True)`,
`intervals.jets.taylor_centred`) and the per-box ``split="excess"`` rule (`enclosures.excess_ratio`:
each box cut along its largest share of the Taylor remainder; where that is unbounded, the
``"overshoot"`` weights on thin boxes of a quarter of the range, ``overshoot_width=0.25``);
with ``--refined-qd QD`` once more on q̇ ∈ [−QD, QD], with ``--refined-tube`` on q and q̇ of the
reference's tube (`plants.tube.operating_set`, the rule of the plant-spec guide; u the spec's range).
Then ``psmc check --plant examples/plants/underwater.toml --no-run``
and ``psmc check --c1 1e4 --c2 10`` (subprocesses: the interpreter's start and imports included),
their wall and CPU (user + system) seconds. The machine may be shared: the CPU time is the figure
that does not depend on the other processes; the budget is wall time.
"""
from __future__ import annotations

import argparse
import pathlib
import resource
import subprocess
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "benchmarks")]

from _markdown import Snippet  # noqa: E402

from psmc_cosim import intervals as iv  # noqa: E402
from psmc_cosim.plants import tube  # noqa: E402
from psmc_cosim.plants.load import load  # noqa: E402
from psmc_cosim.verdicts.enclosures import build, excess_ratio  # noqa: E402
from psmc_cosim.verdicts.plant_conditions import HORIZON  # noqa: E402
from psmc_cosim.verdicts.proved import DEFAULT_BUDGET, prove_all  # noqa: E402

DEFAULTS = {"c2": 10.0, "k": 1e5, "D": 1.0, "P": 1e4}
REFINED_WIDTH = 0.25   # the overshoot rule's thin boxes for the Taylor form (measured on arm3: 0.02 splits q̇ too early)
COMMANDS = (["check", "--plant", "examples/plants/underwater.toml", "--no-run"], ["check", "--c1", "1e4", "--c2", "10"])


def gains(spec):
    return {k: np.broadcast_to(np.asarray(spec.gains.get(k, v), float), (spec.n,)) for k, v in DEFAULTS.items()}


def timed(fn):
    """(fn(), wall seconds, CPU seconds of this process)."""
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


def one(path, budget, lines):
    spec = load(ROOT / path)
    found, wall, cpu = timed(lambda: prove_all(spec, **gains(spec), step=spec.sample_time or 1e-5, budget=budget))
    lines += [f"\n## {spec.name} ({path}), budget {budget:g} s: {wall:.1f} s wall, {cpu:.1f} s CPU\n",
              "| condition | status | bound |", "|---|---|---|"]
    for c in found:
        lines.append(f"| {c.name} | {c.status} | {'' if c.value is None else f'{c.value:.6g}'} |")
    return spec


def refined(spec, budget, lines, qd=None):
    """The reaching condition alone with the Taylor form and split="overshoot" (the module docstring)."""
    enc, _ = build(spec, HORIZON)
    if enc is None or enc.kind != "manipulator" or enc.box.u is None:
        return
    g = gains(spec)
    kind, p, q, shares = enc.reaching_terms(g["c2"], g["D"], taylor=True, shares=True)
    box = enc.box
    w = iv.AffineInU(p, q, box.u.mean(axis=1), 0.5 * (box.u[:, 1] - box.u[:, 0]))
    ratio = excess_ratio(w, shares, np.broadcast_to(np.asarray(g["k"], float), (enc.n,)))
    lo, hi = box.lo.copy(), box.hi.copy()
    if qd == "tube":              # q and q̇ the import rule's tube of the reference, default margins (u the spec's)
        rule = tube.operating_set(spec.reference, enc.n)
        lo, hi = np.concatenate([rule["q"][:, 0], rule["qd"][:, 0]]), np.concatenate([rule["q"][:, 1], rule["qd"][:, 1]])
    elif qd is not None:          # q̇ in [−qd, qd] instead of the spec's range (the spec is not changed)
        lo[enc.n:], hi[enc.n:] = np.maximum(lo[enc.n:], -qd), np.minimum(hi[enc.n:], qd)
    b, wall, cpu = timed(lambda: iv.maximize(ratio, lo, hi, budget=budget, rtol=1e-3, threshold=1.0,
                                             names=box.names, split="excess",
                                             overshoot_width=REFINED_WIDTH))
    where = ("" if qd is None else "q, q̇ on the reference's tube (`plants.tube.operating_set`, default margins; "
             "not the spec's range), " if qd == "tube" else f"q̇ in ±{qd:g} (not the spec's range), ")
    lines.append(f"\nreaching of {spec.name}, Taylor form, split=excess (unbounded boxes: overshoot, width {REFINED_WIDTH:g}), "
                 f"{where}budget {budget:g} s: {wall:.1f} s wall, "
                 f"{cpu:.1f} s CPU: {b.verdict(1.0, 'max_i W_i/k_i').text}")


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
    parser.add_argument("--out", help="also write the figures (markdown) to this file")
    args = parser.parse_args(argv)
    snippet = Snippet.start()
    shown = "".join(f" --refined-budget {x:g}" for x in args.refined_budget or ())
    shown += "".join(f" --refined-qd {x:g}" for x in args.refined_qd or ()) + (" --refined-tube" if args.refined_tube else "")
    lines = [f"# The proofs' speed: `python benchmarks/bench_proofs.py{' --refined' if args.refined else ''}{shown}`", "",
             "The budget is CPU time of the proving thread (`intervals.clock`): on a shared machine a proof takes "
             "longer in wall time, not fewer boxes."]
    for path in filter(None, args.plants.split(",")):
        spec = one(path, args.budget, lines)
        for seconds in (args.refined_budget or [args.budget]) if args.refined else ():
            refined(spec, seconds, lines)
            for qd in [*(args.refined_qd or ()), *(["tube"] if args.refined_tube else [])]:
                refined(spec, seconds, lines, qd)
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
