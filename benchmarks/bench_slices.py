"""The robot proofs over the slices of the reference's tube (issue 29): PYTHONPATH=$PWD python benchmarks/bench_slices.py SPEC

For a URDF spec (``psmc plant import``'s, with a [reference]), the 2 s window (`plants.tube.window`) cut into
m = 16, 32, 64 slices of time; slice j's box is the reference's hull over its times widened by the margins
q = ``--q`` rad, q̇ = ``--qd`` rad/s, and u the model's torque along the reference over the slice widened by the
spec's own per-side u margin (its operating_range.u's distance from the torque's hull), each intersected
with the spec's operating range; slice 0 takes the spec's whole u range (the start's transient). For the
nominal plant and for the spec's stated uncertainty, `verdicts.proved` proves M ≻ 0 and M̂ ≻ 0 (λ_min),
cond₂(M̂) <= COND_LIMIT and max_i W_i/k_i < 1 with the spec's gains over the union of the slices, each
condition with its own ``--budget`` CPU seconds; the table gives each one's status, bound and CPU seconds.
``--hull`` adds the row of the spec's whole operating range (one box) for comparison; ``--no-reaching`` leaves
the reaching condition out.

Measured (2 cores shared with other jobs; CPU seconds of the proving thread; each condition its own budget):
``python benchmarks/bench_slices.py /tmp/robodocs/ur5_h0.001.toml --budget 300`` on the UR5 at h = 1 ms (the
import's spec, model masses 20 % high, its k), the bound of max_i W_i/k_i:

| plant | slices | M, M̂ ≻ 0 (λ_min ≥) | CPU s | cond₂(M̂) ≤ | CPU s | max W_i/k_i | CPU s |
|---|---|---|---|---|---|---|---|
| nominal | 16 | proved (0.00792) | 3 | proved (617) | 2 | not proved (1.99) | 306 |
| nominal | 32 | proved (0.00792) | 1 | proved (601) | 1 | proved (0.496) | 13 |
| nominal | 64 | proved (0.00791) | 1 | proved (594) | 1 | proved (0.482) | 16 |
| ±10 % | 16 | proved (0.00713) | 2 | proved (617) | 2 | not proved (3.09) | 301 |
| ±10 % | 32 | proved (0.00712) | 2 | proved (601) | 2 | not proved (1.51) | 303 |
| ±10 % | 64 | proved (0.00712) | 2 | proved (594) | 1 | proved (0.998) | 196 |

``--budget 120 --no-reaching --counts 16,64 --hull`` on the Panda (tip panda_link7, fingers locked, model
masses 20 % high, ``psmc plant import --sampled-k``): over 16 slices M, M̂ ≻ 0 proved (λ_min ≥ 0.00298
nominal, 0.00268 ±10 %) in 37 s and cond₂(M̂) ≤ 1473 in 9 s; over 64 in 6 s and 2 s; over the whole range
(one box) neither in 120 s each (λ_min ≥ −5.53, cond unbounded).
"""
from __future__ import annotations

import argparse
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

sys.path[:0] = [str(Path(__file__).resolve().parents[1])]
from psmc_cosim.design import tube_bounds  # noqa: E402
from psmc_cosim.plants import tube  # noqa: E402
from psmc_cosim.plants.load import load  # noqa: E402
from psmc_cosim.plants.slices import Slices  # noqa: E402
from psmc_cosim.verdicts import proved  # noqa: E402
from psmc_cosim.verdicts import robot_sets  # noqa: E402
from psmc_cosim.verdicts.robot_uncertainty import NOMINAL, stated_uncertainty  # noqa: E402

POINTS = 9   # reference times per slice


def _hull(x):
    return np.stack([x.min(axis=1), x.max(axis=1)], axis=1)


def tube_slices(path, count, margin_q, margin_qd):
    """(spec, `Slices`) of the spec at ``path`` cut into ``count`` slices (the module docstring)."""
    spec = load(path)
    n = spec.n
    with open(path, "rb") as f:
        par = tube.parameters(tomllib.load(f)["reference"], n)
    span = tube.window(par)
    inverse = tube_bounds.inverse(spec.dynamics.robot_model)
    box = {key: np.asarray(spec.ranges[key], float) for key in ("q", "qd", "u")}
    q, qd, qdd = tube.evaluate(par, tube.times(par, span))
    around = _hull(np.asarray(inverse(q, qd, qdd)))
    margins = {"q": (np.full(n, margin_q),) * 2, "qd": (np.full(n, margin_qd),) * 2,
               "u": (around[:, 0] - box["u"][:, 0], box["u"][:, 1] - around[:, 1])}
    edges = np.linspace(0.0, span, count + 1)
    out = {key: [] for key in box}
    for j in range(count):
        q, qd, qdd = tube.evaluate(par, np.linspace(edges[j], edges[j + 1], POINTS))
        for key, v in (("q", q), ("qd", qd), ("u", np.asarray(inverse(q, qd, qdd)))):
            h, (below, above) = _hull(v), margins[key]
            out[key].append(np.stack([np.maximum(h[:, 0] - below, box[key][:, 0]),
                                      np.minimum(h[:, 1] + above, box[key][:, 1])], axis=1))
    out["u"][0] = box["u"]
    return spec, Slices(edges, float(span), *(np.array(out[key]) for key in ("q", "qd", "u")))


def prove(spec, slices, uncertainty, budget, reaching=True):
    """{condition: (status, bound, CPU s)} of M ≻ 0, M̂ ≻ 0, cond(M̂), reaching (unless not ``reaching``) over the
    slices (None: the range)."""
    robot, g = spec.dynamics, spec.gains
    enc = robot_sets.from_models(robot.robot, robot.robot_model, spec.ranges["q"], spec.ranges["qd"], spec.ranges["u"],
                           uncertainty, spec, slices=slices)
    c2, k, D = (np.asarray(g[key], float) for key in ("c2", "k", "D"))
    out = {}

    def timed(key, run):
        t0 = time.process_time()
        c = run(proved.Budget(budget, 1))
        out[key] = (c.status, c.value, time.process_time() - t0)
    timed("M", lambda b: proved.sign(enc, b)[0])
    timed("cond", lambda b: proved.conditioning(enc, b))
    if reaching:
        timed("reaching", lambda b: proved.reaching(enc, b, c2, k, D))
    else:
        out["reaching"] = ("not run", None, 0.0)
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec")
    parser.add_argument("--counts", default="16,32,64")
    parser.add_argument("--q", type=float, default=0.01)
    parser.add_argument("--qd", type=float, default=0.05)
    parser.add_argument("--budget", type=float, default=300.0, help="CPU seconds per condition")
    parser.add_argument("--plants", default="nominal,stated")
    parser.add_argument("--hull", action="store_true")
    parser.add_argument("--no-reaching", action="store_true", help="only the definiteness and conditioning")
    args = parser.parse_args(argv)
    print("| plant | slices | M, M̂ ≻ 0 | CPU s | cond₂(M̂) | CPU s | max W_i/k_i < 1 | CPU s |")
    print("|---|---|---|---|---|---|---|---|")
    counts = [int(c) for c in args.counts.split(",")] + ([0] if args.hull else [])
    for plant in args.plants.split(","):
        for count in counts:
            spec, slices = tube_slices(args.spec, max(count, 1), args.q, args.qd)
            unc = NOMINAL if plant == "nominal" else stated_uncertainty(spec)
            found = prove(spec, slices if count else None, unc, args.budget, not args.no_reaching)
            cells = [f"{s} ({v:.4g})" if v is not None else s for s, v, _ in found.values()]
            row = [plant, str(count) if count else "hull"] + [x for c, (*_, t) in zip(cells, found.values()) for x in (c, f"{t:.0f}")]
            print("| " + " | ".join(row) + " |", flush=True)


if __name__ == "__main__":
    main()
