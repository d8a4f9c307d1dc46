"""Interval engines on a 2-link arm, and the branch-and-bound proofs psmc check will run on it.

    python benchmarks/bench_intervals.py [--boxes 10000] [--budget 30] [--plants a.toml,b.toml] [--skip-libraries]

1. Libraries, by measurement: the 2-link arm's M(q) and f(q, q̇) = −C(q, q̇)·q̇ (six expressions of
   examples/plants/arm2.toml) over ``--boxes`` boxes (random centres in the operating range,
   widths 1 % of it), with python-flint's arb balls, mpmath's ``iv`` and intvalpy (each through
   ``sympy.lambdify`` with the library's functions), and psmc_cosim.intervals (numpy, all boxes
   at once; natural form, and natural ∩ mean-value). The slow libraries run on a subset and are
   scaled, as stated. Each row also gives the mean width of the M₁₁ enclosure (tightness) and
   whether every box's enclosure holds the float value at its centre.
2. Proofs on the operating ranges of arm2 and arm3 (q, q̇ and u from the specs, DESIGN §8):
   sup |d_i| (the plant's disturbance torque), inf λ_min(M̂) and inf λ_min(M) (> 0 is proved),
   sup cond(M̂), and the acceleration mismatch w = a(x) + G(x)·u with G = M⁻¹ − M̂⁻¹,
   a = M⁻¹(d + f) − M̂⁻¹f̂, whose sup over the u box is taken exactly (`AffineInU`), with M⁻¹ once
   from sympy (one expression) and once from interval matrices (`inverse`, as a robot's tape
   would): boxes, seconds, bound, estimate and gap of each.
"""
from __future__ import annotations

import argparse
import pathlib
import sys
import time

import numpy as np
import sympy

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from psmc_cosim import intervals as iv  # noqa: E402
from psmc_cosim.plants.load import load  # noqa: E402
from psmc_cosim.plants.symbols import state_symbols  # noqa: E402


def plant(path):
    """The spec, the state symbols (q, q̇) and every parameter's value (plant's and model's)."""
    spec = load(ROOT / path)
    q, qd = state_symbols(spec.n)
    values = {k: p.value for k, p in spec.parameters.items()}
    values.update({k: p.value for k, p in spec.model_parameters.items()})
    return spec, q + qd, values


def random_boxes(spec, count, seed=0):
    lo = np.concatenate([spec.ranges["q"][:, 0], spec.ranges["qd"][:, 0]])
    hi = np.concatenate([spec.ranges["q"][:, 1], spec.ranges["qd"][:, 1]])
    rng = np.random.default_rng(seed)
    half = 0.005 * (hi - lo)
    c = lo + half + rng.random((count, lo.size)) * (hi - lo - 2 * half)
    return c - half, c + half, c


def library_rows(exprs, symbols, values, boxes):
    """[(engine, seconds per 10⁴ boxes, mean width of M₁₁, contains centre value)] for each engine."""
    lo, hi, centre = boxes
    exprs = [e.subs({sympy.Symbol(k, real=True): v for k, v in values.items()}) for e in exprs]
    point = sympy.lambdify(symbols, exprs, "numpy")
    truth = np.array([np.broadcast_to(v, len(centre)) for v in point(*centre.T)]).T
    rows = []
    f = iv.IntervalFunction(exprs, symbols)
    for name, call in (("psmc_cosim.intervals natural", f), ("psmc_cosim.intervals natural ∩ mean value", f.enclose)):
        t = time.perf_counter()
        e = call(lo, hi)
        dt = time.perf_counter() - t
        ok = bool(np.all((e.lo <= truth) & (truth <= e.hi)))
        rows.append((name, dt * 1e4 / len(lo), float(np.mean(e.hi[:, 0] - e.lo[:, 0])), ok, len(lo)))
    for engine in (_flint, _intvalpy, _mpmath):
        try:
            rows.append(engine(exprs, symbols, lo, hi, truth))
        except ImportError as e:            # python-flint and intvalpy are not dependencies of the project
            rows.append((f"{engine.__name__[1:]} (not installed: {e.name})", float("nan"), float("nan"), False, 0))
    return rows


def _flint(exprs, symbols, lo, hi, truth, count=2000):
    import flint

    fn = sympy.lambdify(symbols, exprs, [{"sin": lambda x: x.sin(), "cos": lambda x: x.cos()}])
    t, widths, ok = time.perf_counter(), [], True
    for k in range(min(count, len(lo))):
        args = [flint.arb.union(flint.arb(a), flint.arb(b)) for a, b in zip(lo[k], hi[k])]
        out = fn(*args)
        out = [o if isinstance(o, flint.arb) else flint.arb(o) for o in out]
        widths.append(float(out[0].rad()) * 2)
        ok &= all(o.contains(flint.arb(float(v))) for o, v in zip(out, truth[k]))
    n = min(count, len(lo))
    return ("python-flint arb (per box, lambdify)", (time.perf_counter() - t) * 1e4 / n, float(np.mean(widths)), ok, n)


def _intvalpy(exprs, symbols, lo, hi, truth):
    import intvalpy as ip

    fn = sympy.lambdify(symbols, exprs, [{"sin": ip.sin, "cos": ip.cos}])
    t = time.perf_counter()
    args = [ip.Interval(lo[:, j], hi[:, j]) for j in range(lo.shape[1])]
    out = fn(*args)
    dt = time.perf_counter() - t
    a, b = np.asarray(ip.inf(out[0]), dtype=float), np.asarray(ip.sup(out[0]), dtype=float)
    ok = bool(np.all((a <= truth[:, 0]) & (truth[:, 0] <= b)))
    return ("intvalpy ArrayInterval (vectorized, lambdify)", dt * 1e4 / len(lo), float(np.mean(b - a)), ok, len(lo))


def _mpmath(exprs, symbols, lo, hi, truth, count=300):
    from mpmath import iv as mpiv

    fn = sympy.lambdify(symbols, exprs, [{"sin": mpiv.sin, "cos": mpiv.cos}])
    t, widths, ok = time.perf_counter(), [], True
    for k in range(min(count, len(lo))):
        out = fn(*(mpiv.mpf([a, b]) for a, b in zip(lo[k], hi[k])))
        out = [mpiv.mpf(o) for o in out]
        widths.append(float(out[0].delta))
        ok &= all(float(o.a) <= v <= float(o.b) for o, v in zip(out, truth[k]))
    n = min(count, len(lo))
    return ("mpmath iv (per box, lambdify)", (time.perf_counter() - t) * 1e4 / n, float(np.mean(widths)), ok, n)


def operating_range(spec):
    """x = (q, q̇) and u boxes of the spec's [operating_range]."""
    x_lo = np.concatenate([spec.ranges["q"][:, 0], spec.ranges["qd"][:, 0]])
    x_hi = np.concatenate([spec.ranges["q"][:, 1], spec.ranges["qd"][:, 1]])
    return x_lo, x_hi, spec.ranges["u"]


def tube(spec, symbols, values, dq=0.05, dv=0.2, du=0.3):
    """DESIGN §8's set for a sine reference q_d = o + A·sin(ωt − π/2): q ∈ [o − A − δq, o + A + δq],
    q̇ ∈ ±(Aω + δv), u ∈ hull of u_ref(t) = M̂(q_d)q̈_d − f̂(q_d, q̇_d) ± du·max|u_ref| (400 samples of t)."""
    ref = spec.reference
    if set(ref["shape"]) != {"sine"}:
        return None
    o, a = np.asarray(ref["offset"], dtype=float), np.asarray(ref["amplitude"], dtype=float)
    w = 2 * np.pi / np.asarray(ref["period"], dtype=float)
    tt = np.linspace(0, float(np.max(ref["period"])), 400)[:, None]
    qd_ = o + a * np.sin(w * tt - np.pi / 2)
    vd, ad = a * w * np.cos(w * tt - np.pi / 2), -a * w * w * np.sin(w * tt - np.pi / 2)
    model = spec.forms["model"]
    m_fn = sympy.lambdify(symbols, model.A.subs({sympy.Symbol(k, real=True): v for k, v in values.items()}), "numpy")
    f_fn = sympy.lambdify(symbols, model.f.subs({sympy.Symbol(k, real=True): v for k, v in values.items()}), "numpy")
    u_ref = np.array([np.asarray(m_fn(*q, *v), dtype=float) @ acc - np.asarray(f_fn(*q, *v), dtype=float).ravel()
                      for q, v, acc in zip(qd_, vd, ad)])
    margin = du * np.abs(u_ref).max(axis=0)
    x_lo = np.concatenate([o - a - dq, -(a * w + dv)])
    x_hi = np.concatenate([o + a + dq, a * w + dv])
    return x_lo, x_hi, np.stack([u_ref.min(axis=0) - margin, u_ref.max(axis=0) + margin], axis=1)


def proofs(spec, symbols, values, budget, sets):
    """The bounds on the operating set ``sets`` = (x_lo, x_hi, u box): [(what, Bound)]."""
    plant, model = spec.forms["plant"], spec.forms["model"]
    x_lo, x_hi, u = sets
    names = [f"q{i + 1}" for i in range(spec.n)] + [f"qd{i + 1}" for i in range(spec.n)]
    opts = dict(budget=budget, rtol=1e-3, names=names)
    fn = {k: iv.IntervalFunction(e, symbols, values) for k, e in
          (("d", plant.d), ("M", plant.A), ("Mh", model.A), ("f", plant.f), ("fh", model.f))}
    rows = [(f"sup |d_{i + 1}|", iv.maximize(iv.abs_component(fn["d"], (i, 0)), x_lo, x_hi, **opts)) for i in range(spec.n)]
    rows.append(("inf λ_min(M̂) > 0", iv.minimize(iv.least_eigenvalue(fn["Mh"]), x_lo, x_hi, threshold=0.0, **opts)))
    rows.append(("inf λ_min(M) > 0", iv.minimize(iv.least_eigenvalue(fn["M"]), x_lo, x_hi, threshold=0.0, **opts)))
    rows.append(("sup cond(M̂)", iv.maximize(iv.condition(fn["Mh"]), x_lo, x_hi, **opts)))
    fn["dM"] = iv.IntervalFunction(model.A - plant.A, symbols, values)
    fn["df"] = iv.IntervalFunction(plant.d + plant.f - model.f, symbols, values)
    centre, radius = u.mean(axis=1), 0.5 * (u[:, 1] - u[:, 0])
    w = iv.AffineInU(*symbolic_mismatch(spec, symbols, values), centre=centre, radius=radius)
    rows += [(f"sup_u |w_{i + 1}|, M⁻¹ by sympy", iv.maximize(w.component(i), x_lo, x_hi, **opts)) for i in range(spec.n)]
    w = iv.AffineInU(*interval_mismatch(fn), centre=centre, radius=radius)
    rows += [(f"sup_u |w_{i + 1}|, M⁻¹ by intervals", iv.maximize(w.component(i), x_lo, x_hi, **opts)) for i in range(spec.n)]
    return rows


def symbolic_mismatch(spec, symbols, values):
    """q̈ − q̈̂ = a + G·u with a = M⁻¹(d + f) − M̂⁻¹f̂, G = M⁻¹ − M̂⁻¹, inverted by sympy (adjugate/det):
    one expression each, so the mean-value form sees the whole of it."""
    plant, model = spec.forms["plant"], spec.forms["model"]
    m_inv = plant.A.adjugate() / plant.A.det()
    mh_inv = model.A.adjugate() / model.A.det()
    a = iv.IntervalFunction(m_inv * (plant.d + plant.f) - mh_inv * model.f, symbols, values)
    g = iv.IntervalFunction(m_inv - mh_inv, symbols, values)
    return (lambda lo, hi: a.enclose(lo, hi)[..., 0]), g


def interval_mismatch(fn):
    """The same a and G from interval matrices (a robot's way: M⁻¹, M̂⁻¹ by `intervals.inverse_mean_value`
    from M, M̂ and their partials),
    written on the differences ΔM = M̂ − M and Δf = d + f − f̂ (tight: their partials are small):
    G = M⁻¹ − M̂⁻¹ = M⁻¹·ΔM·M̂⁻¹ and a = M⁻¹(d + f) − M̂⁻¹f̂ = M⁻¹·Δf + G·f̂."""
    def parts(lo, hi):
        m_inv = iv.inverse_mean_value(fn["M"], fn["M"].gradient(), lo, hi)
        mh_inv = iv.inverse_mean_value(fn["Mh"], fn["Mh"].gradient(), lo, hi)
        g = iv.matmul(iv.matmul(m_inv, fn["dM"].enclose(lo, hi)), mh_inv)
        df, fh = (fn[k].enclose(lo, hi)[..., 0] for k in ("df", "fh"))
        return iv.matvec(m_inv, df) + iv.matvec(g, fh), g
    return (lambda lo, hi: parts(lo, hi)[0]), (lambda lo, hi: parts(lo, hi)[1])


def robot_rows(budget, half=0.1, count=1024):
    """The UR5's CRBA and RNEA (robots.algorithms, run on Intervals directly: the tape's sin/cos
    dispatch is wrapped here for the run, since its replay with `ops` is another change) on
    ``count`` boxes of width 0.01 rad around a pose, natural form and mean-value form (the
    partials from tape.Dual over Intervals, all six directions at once), and inf λ_min(M) over
    that pose ± ``half`` rad by branch and bound with each form."""
    from bench_codegen import CHAINS

    from psmc_cosim.robots import algorithms as generic, tape, urdf

    model = urdf.load(CHAINS["UR5 (6)"])
    sin0, cos0 = tape.sin, tape.cos
    tape.sin = lambda v: iv.sin(v) if isinstance(v, iv.Interval) else sin0(v)
    tape.cos = lambda v: iv.cos(v) if isinstance(v, iv.Interval) else cos0(v)
    try:
        pose = np.array([0.0, -1.2, 1.5, -0.3, 1.6, 0.0])[:model.n]
        natural, mean_value = robot_mass_matrix(model, generic, tape)
        lo = pose + np.random.default_rng(0).uniform(-0.1, 0.1, (count, model.n))
        widths, secs = [], []
        for form in (natural, mean_value):
            t = time.perf_counter()
            m = form(lo, lo + 0.01)
            secs.append(time.perf_counter() - t)
            widths.append(float(np.mean(m.hi - m.lo)))
        qd = [iv.Interval(np.full(count, -0.5), np.full(count, 0.5))] * model.n
        t = time.perf_counter()
        generic.rnea(model, generic.kinematics(model, [iv.Interval(lo[:, j], lo[:, j] + 0.01) for j in range(model.n)]), qd)
        rnea_s = time.perf_counter() - t
        runs = [(name, iv.minimize(iv.least_eigenvalue(form), pose - half, pose + half, budget=budget, rtol=1e-2, threshold=0.0))
                for name, form in (("natural", natural), ("mean value", mean_value))]
    finally:
        tape.sin, tape.cos = sin0, cos0
    print(f"\n## UR5 ({model.n} joints), robots.algorithms on Intervals, {count} boxes of width 0.01 rad\n")
    print(f"CRBA M(q), natural form: {secs[0]:.3f} s, mean width of an entry {widths[0]:.3g}; mean-value form (Duals): "
          f"{secs[1]:.3f} s, mean width {widths[1]:.3g}. RNEA h(q, q̇), natural: {rnea_s:.3f} s")
    for name, r in runs:
        print(f"inf λ_min(M) over pose ± {half:g} rad, {name} form: bound {r.bound:.6g} (proved > 0: {r.bound > 0}), "
              f"estimate {r.estimate:.6g}, {r.boxes} boxes, {r.seconds:.1f} s, stopped by {r.reason}")


def robot_mass_matrix(model, generic, tape):
    """M(X) by CRBA on Intervals (natural), and M(c) + Σ_k ∂_kM(X)·(X_k − c_k) with ∂M(X) from one CRBA
    on Duals whose value is an Interval (K, 1) and whose tangent an Interval (K, n) (`forms.mean_value`)."""
    n = model.n

    def crba(q):
        return generic.crba(model, generic.kinematics(model, q))

    def natural(lo, hi):
        rows = crba([iv.Interval(lo[:, j], hi[:, j]) for j in range(n)])
        return iv.stack([iv.stack(r, axis=-1) for r in rows], axis=-2)

    def gradient(lo, hi):
        seeds = np.eye(n)
        q = [tape.Dual(iv.Interval(lo[:, j:j + 1], hi[:, j:j + 1]), iv.Interval(np.broadcast_to(seeds[j], (len(lo), n))))
             for j in range(n)]
        rows = crba(q)
        return iv.stack([iv.stack([e.d if isinstance(e, tape.Dual) else iv.Interval(np.zeros((len(lo), n))) for e in r],
                                  axis=-2) for r in rows], axis=-3)

    def mean_value(lo, hi):
        mv = iv.mean_value(natural, gradient, lo, hi)
        return iv.intersect(natural(lo, hi), mv)
    return natural, mean_value


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--boxes", type=int, default=10_000)
    parser.add_argument("--budget", type=float, default=30.0, help="seconds per bound")
    parser.add_argument("--plants", default="examples/plants/arm2.toml,examples/plants/arm3.toml")
    parser.add_argument("--skip-libraries", action="store_true")
    parser.add_argument("--robot", action="store_true", help="also the UR5's CRBA/RNEA on Intervals (example-robot-data)")
    parser.add_argument("--robot-half", type=float, default=0.1, help="half-width of the UR5's q box [rad]")
    parser.add_argument("--sets", default="tube,range", help="tube (the reference's, DESIGN §8) and/or range (the spec's)")
    args = parser.parse_args(argv)
    if not args.skip_libraries:
        spec, symbols, values = plant("examples/plants/arm2.toml")
        exprs = list(spec.forms["plant"].A) + list(spec.forms["plant"].f)
        print(f"## Interval engines: arm2's M (4 entries) and f (2) over {args.boxes} boxes of width 1 % of the range\n")
        print("| engine | s per 10^4 boxes | mean width of M11 | holds the centre's value | boxes timed |")
        print("|---|---|---|---|---|")
        for name, sec, width, ok, n in library_rows(exprs, symbols, values, random_boxes(spec, args.boxes)):
            print(f"| {name} | {sec:.3g} | {width:.3g} | {ok} | {n} |")
    if args.robot:
        sys.path.insert(0, str(ROOT / "benchmarks"))
        robot_rows(args.budget, args.robot_half)
    for path in filter(None, args.plants.split(",")):
        spec, symbols, values = plant(path)
        for which in args.sets.split(","):
            sets = tube(spec, symbols, values) if which == "tube" else operating_range(spec)
            if sets is not None:
                table(spec, symbols, values, args.budget, which, sets, path)


def table(spec, symbols, values, budget, which, sets, path):
    """Print the bounds of `proofs` on one set as a markdown table, and their total time."""
    x_lo, x_hi, u = sets
    box = ", ".join(f"[{a:.3g}, {b:.3g}]" for a, b in zip(x_lo, x_hi))
    ubox = ", ".join(f"[{a:.3g}, {b:.3g}]" for a, b in u)
    print(f"\n## {spec.name} ({path}) on the {which}: x = (q, q̇) in {box}; u in {ubox}; budget {budget:g} s each, rtol 1e-3\n")
    print("| quantity | bound (rigorous) | estimate (at witness) | gap | boxes | s | stopped by |")
    print("|---|---|---|---|---|---|---|")
    total = 0.0
    for what, b in proofs(spec, symbols, values, budget, sets):
        total += b.seconds
        print(f"| {what} | {b.bound:.6g} | {b.estimate:.6g} | {b.gap:.3g} | {b.boxes} | {b.seconds:.2f} | {b.reason} |")
    print(f"\n{spec.name} on the {which}: all bounds {total:.1f} s")


if __name__ == "__main__":
    main()
