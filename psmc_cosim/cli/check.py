"""``psmc check``: the error dynamics (11) per coordinate, a plant spec's conditions and premises,
and the overall verdict as the last line printed.

Gains per coordinate: ``--c1 X`` sets every coordinate, ``--c1 1,2`` one value per coordinate
(the count must be the spec's n: else exit 2 naming the flag and n); where no flag is given the
spec's own gains (``spec.gains``; a scalar spec's [controller]) are used, then the PSMC FMU's
defaults (`verdicts.gains.effective_gains`). For each coordinate i, `verdicts.surface.analyze`
checks M = [[0, 1], [-c1_i, -c2_i]] (and the scalar conditions its flags ask for);
`verdicts.premises.verdicts` gives the spec's conditions and the premise run, and
`verdicts.overall.overall` the last line. With ``--plant`` the spec's conditions are proofs
(`verdicts.proved`, ``--budget`` seconds, default 20, a robot's spec 300): the exit code is 0 when every condition is
proved and no premise failed, 1 otherwise. ``--at POINT`` prints the conditions' quantities at one
point (`verdicts.at_point`) instead, exit 0.

The verdict modules are imported inside the functions below, not at the top: python-control and
sympy (about 2 s) stay out of ``psmc --help``.
"""
import json
import sys

import numpy as np

from ..cosim.scenarios import PAPER_STEP
from ..errors import ParameterError
from ..plants.naming import prefix, wording
from .common import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, add_plant, load_plant, number

VECTOR_GAINS = (("--c1", "c1", None, True), ("--c2", "c2", None, True), ("--k", "k", 0.0, True),
                ("--lambda", "lam", 0.0, True), ("--P", "P", 0.0, True), ("--D", "D", 0.0, True))
PSMC_NAME = {"c1": "c1", "c2": "c2", "k": "k", "lam": "lambda", "P": "P", "D": "D"}


def add(sub):
    p = sub.add_parser(
        "check", help="stability and bound analysis of the sliding surface",
        description="Stability of the error dynamics (11), dE/dt = M E + [0, gamma], "
                    "M = [[0, 1], [-c1, -c2]], per coordinate, and the bounds the theory promises, with "
                    "python-control. Gains: one value for every coordinate or a comma list, one per "
                    "coordinate. The last line is the overall verdict. Exit 0: M is Hurwitz and every "
                    "checked condition holds; 1: it is not or one fails; 2: bad input.")
    p.add_argument("--c1", metavar="X", help="surface gain c1 [1/s^2] (required without --plant)")
    p.add_argument("--c2", metavar="Y", help="surface gain c2 [1/s] (required without --plant)")
    p.add_argument("--kappa", metavar="K",
                   help="bound on |gamma| near the surface (>= 0): report the ultimate bounds "
                        "|e1| <= kappa ||g||_1 and |e2| <= kappa ||g2||_1")
    p.add_argument("--k", metavar="K", help="switching gain k > 0 (reaching condition)")
    p.add_argument("--lambda", dest="lam", metavar="L",
                   help="linear gain lambda > 0 (adds the continuous-time bound on |s|)")
    p.add_argument("--P", metavar="P", help="PD coupling stiffness P > 0 (sampling condition)")
    p.add_argument("--D", metavar="D", help="PD coupling damping D > 0 (reaching, sampling)")
    p.add_argument("--step", metavar="H", help="controller sample time h > 0 [s]: check h <= D/P (with --plant: also "
                                             "the premise run's step; default the spec's [controller] sample_time, "
                                             "else the paper's 1e-5)")
    p.add_argument("--dmax", metavar="DMAX",
                   help="bound >= 0 on the lumped disturbance |d| = |qdd - fhat1|: check "
                        "k > |c2 - D/m_hat| * dmax (needs --k and --D)")
    p.add_argument("--m-hat", dest="m_hat", metavar="M",
                   help="controller's nominal mass m_hat > 0 (default sqrt(5))")
    p.add_argument("--json", action="store_true", help="print the same numbers as JSON")
    add_plant(p)
    p.add_argument("--horizon", metavar="T",
                   help="with --plant: length T > 0 [s] of the premise run, the spec's reference loop run once "
                        "(container FMU + Monitor) to verify that q, qd, u stay in the operating range, sup|s| "
                        "stays within the sampled bound and the run does not diverge; also the t range of the "
                        "plant conditions (default 10 s)")
    p.add_argument("--budget", metavar="SECONDS",
                   help="with --plant: CPU seconds > 0 of branch and bound shared by the proofs of the spec's "
                        "conditions (default 20, a robot's spec 300: a proof stops once decided; CPU time, so a loaded machine "
                        "decides the same); a condition not decided in its share is 'not proved (gap ...)'")
    p.add_argument("--at", metavar="POINT",
                   help="with --plant: print the conditions' quantities at POINT = q=...,qd=...,u=...,t=... "
                        "(u and t optional; comma lists of n numbers, as a 'fails at' verdict prints them) in floats, "
                        "and exit 0")
    p.add_argument("--no-run", action="store_true",
                   help="with --plant: the analysis alone, without the premise run (the premises are then not verified)")
    p.set_defaults(func=run_check)


def gains_per_coordinate(option, text, n, minimum=None, limit=None, plant=True):
    """A gain flag's text as n values: one value (every coordinate) or a comma list of n; None
    when not given. ParameterError naming the flag (and n for a wrong count)."""
    if text is None:
        return None
    parts = text.split(",")
    if len(parts) not in (1, n):
        whose = "the plant has" if plant else "without --plant there is"
        raise ParameterError(f"{option} has {len(parts)} values, {whose} n = {n} "
                             f"{wording(n, 'coordinate', 'coordinates')}: give one value (every coordinate) or {n}")
    values = [number(option, part.strip() if len(parts) > 1 else text, minimum, limit=limit) for part in parts]
    return np.array(values * (n if len(values) == 1 else 1), dtype=float)


def in_effect(loaded, names, n, given):
    """The gains in effect as (n,) arrays by flag key: the PSMC FMU's defaults, then the spec's
    own, then the flags ``given`` (`verdicts.gains.effective_gains`)."""
    from ..plants.numeric import gain
    from ..verdicts.gains import declared_defaults, effective_gains

    values = effective_gains(loaded, declared_defaults(names), psmc_flags(given))
    return {key: gain(values, name, n) for key, name in PSMC_NAME.items()
            if name in values or f"{name}[1]" in values}


def psmc_flags(given):
    """The flags given ({key: (n,)}) by the PSMC's parameter names (`verdicts.gains.element_gains` names
    their elements: one value for one coordinate)."""
    return {PSMC_NAME[k]: v for k, v in given.items()}


def _inputs(args):
    """Validated flags and the plant: (n, per-coordinate gains {key: (n,)}, given flags, scalar
    options, horizon, (spec, names, view) or None)."""
    from ..analysis import stability

    loaded, names = load_plant(args)
    if loaded is not None:
        from ..plants.numeric import view    # here: sympy stays out of a check without --plant
    nv = view(loaded) if loaded is not None else None
    n = nv.n if nv is not None else 1
    given = {}
    for option, key, minimum, _ in VECTOR_GAINS:
        limit = stability.COEFFICIENT_LIMIT if key in ("c1", "c2") else None
        values = gains_per_coordinate(option, getattr(args, key), n, minimum, limit, loaded is not None)
        if values is not None:
            given[key] = values
    scalars = dict(kappa=number("--kappa", args.kappa, 0.0, strict=False), step=number("--step", args.step, 0.0),
                   dmax=number("--dmax", args.dmax, 0.0, strict=False))
    m_hat = number("--m-hat", args.m_hat, 0.0)
    if m_hat is not None:
        scalars["m_hat"] = m_hat
    horizon = number("--horizon", args.horizon, 0.0)
    scalars_plant = number("--budget", args.budget, 0.0)
    if loaded is None and (horizon is not None or args.no_run or scalars_plant is not None or args.at is not None):
        raise ParameterError("--horizon and --no-run apply to --plant SPEC only (the premise run of a spec), "
                             "and so do --budget and --at (its proofs)")
    if loaded is not None:
        from ..verdicts.proved import default_budget
        args.budget_seconds = default_budget(loaded) if scalars_plant is None else scalars_plant
    gains = dict(given)
    if loaded is not None:
        gains = in_effect(loaded, names, n, given)
    for option, key in (("--c1", "c1"), ("--c2", "c2")):
        if key not in gains:
            raise ParameterError(f"{option} is required (without --plant, or a spec and PSMC without a {key})")
    return n, gains, given, scalars, horizon, (loaded, names, nv) if loaded is not None else None


def _analyses(n, gains, given, scalars):
    """surface.analyze per coordinate: the c1, c2 in effect and the other gains' flags."""
    from ..verdicts import surface

    out = []
    for i in range(n):
        options = {key: float(given[key][i]) for key in ("k", "lam", "P", "D") if key in given}
        out.append(surface.analyze(float(gains["c1"][i]), float(gains["c2"][i]), **scalars, **options))
    return out


def run_check(args):
    from ..verdicts.overall import overall

    try:
        n, gains, given, scalars, horizon, plant = _inputs(args)
        results = _analyses(n, gains, given, scalars)
        conditions, premises, on_run = [], [], []
        if plant is not None and args.at is not None:
            return _at(plant[0], args.at, gains)
        if plant is not None:
            from ..verdicts import premises as premise_run    # here: sympy stays out of a check without --plant
            loaded, names, _ = plant
            step = scalars.get("step") or loaded.sample_time or PAPER_STEP
            conditions, premises, on_run = premise_run.verdicts(loaded, names, psmc_flags(given), step,
                                                                horizon or premise_run.DEFAULT_HORIZON,
                                                                run=not args.no_run, budget=args.budget_seconds)
    except ParameterError as exc:
        print(f"psmc check: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    nv = plant[2] if plant is not None else None
    ok, verdict = overall(results, conditions, premises, None if nv is None else nv.label, horizon)
    if args.json:
        print(json.dumps(_json(results, conditions, premises, on_run, nv, args, ok, verdict), indent=2,
                         allow_nan=False))
    else:
        _print(results, conditions, premises, on_run, nv, args, horizon)
        print(verdict)
    for i, result in enumerate(results):
        for warning in result.warnings:
            print(f"psmc check: warning: {_where(i, nv)}{warning}", file=sys.stderr)
    return EXIT_OK if ok else EXIT_FAILED


def _where(i, nv):
    """The coordinate prefix of a warning of analysis ``i`` (none without a plant)."""
    return "" if nv is None else prefix(i, nv.coordinates)


def _at(spec, text, gains):
    """``--at POINT``: the conditions' quantities there (`verdicts.at_point`), exit 0."""
    from ..verdicts import at_point

    point = at_point.parse(text, spec.n)
    zero = np.zeros(spec.n)
    print("\n".join(at_point.lines(spec, point, gains["c2"], gains.get("D", zero), gains.get("k", zero))))
    return EXIT_OK


def _print(results, conditions, premises, on_run, nv, args, horizon):
    from ..verdicts.surface import format_table

    for i, r in enumerate(results):
        if len(results) > 1:
            print(f"coordinate {nv.label(i)}: {r.verdict}")
        print(format_table(r, verdict=False))
    if not conditions:
        return
    from ..verdicts.plant_conditions import format_lines      # here: sympy stays out of a check without --plant
    from ..verdicts.premises import DEFAULT_HORIZON
    print(f"plant {args.plant}:", *format_lines(conditions), sep="\n")
    if premises:
        print(f"premise run: the spec's reference loop for T = {horizon or DEFAULT_HORIZON:g} s "
              "(container FMU + Monitor):", *format_lines(premises), sep="\n")
    print("conditions on that run:" if premises else "conditions (no run):")
    mark = {True: "premise held", False: "PREMISE FAILED", None: "not verified"}
    for c, held, text in on_run:
        print(f"  {mark[held]:15s} {c.name}: {text}")


def _json(results, conditions, premises, on_run, nv, args, ok, verdict):
    """One coordinate: the analysis's own dict (as before); several: one per coordinate under "coordinates";
    the plant's conditions and premises, and the overall verdict."""
    if len(results) == 1:
        data = results[0].to_dict()
    else:
        data = {"n": len(results), "coordinates": [{"coordinate": nv.coordinates[i]} | r.to_dict()
                                                   for i, r in enumerate(results)]}
    if conditions:
        data |= {"plant_conditions": [c.to_dict() for c in conditions], "premise_run": not args.no_run,
                 "premises": [p.to_dict() for p in premises],
                 "conditions_on_run": [{"key": c.key, "premises_held": held, "detail": text} for c, held, text in on_run]}
    return data | {"overall": {"ok": ok, "verdict": verdict}}
