r"""What a trial's numbers mean: the analytic conditions of ``psmc check`` that reject a trial
before it runs, and, from a trial's Monitor metrics, its objective values, its constraint values
(Optuna's convention: $c \le 0$ where the constraint holds) and its feasibility.

Rejection, with the trial's gains (searched, else the spec's values), per
coordinate i (a scalar controller's gains are coordinate 1's, named as they are):
* $M_i = \begin{bmatrix} 0 & 1 \\ -c_{1,i} & -c_{2,i} \end{bmatrix}$ Hurwitz, i.e. $c_{1,i} > 0$ and $c_{2,i} > 0$
  (`stability.is_hurwitz`);
* sampling $h \le D_i/P_i$ (`conditions.sampling_condition`);
* reaching $k > \lvert c_2 - D/\hat m \rvert\, d_{max}$ when a scalar controller's spec gives ``dmax`` (`conditions.reaching_condition`);
  for a plant spec every condition of `verdicts.plant_conditions.evaluate_all` (reaching over its operating range);
  for a controller of several coordinates the proofs of `verdicts.proved.prove_all` within TUNE_BUDGET seconds:
  a trial is rejected where a condition fails at a point of the range (a condition not proved in that budget
  does not reject it).
A trial is feasible when it was not rejected, no scenario diverged or failed, and every
constraint holds.
"""
from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING

import numpy as np

from ..analysis import conditions, stability
from ..errors import PsmcError
from ..plants.symbols import element, wording

if TYPE_CHECKING:
    from collections.abc import Iterable, Mapping

    from .spec import Goal, Tune

DIVERGED = "diverged"   # the extra constraint of every trial: 1 when a scenario diverged, else 0
TUNE_BUDGET = 2.0       # [s] of branch and bound per trial of several coordinates (verdicts.proved)
GAINS = ("c1", "c2", "k", "lambda", "P", "D", "m_hat", "c_hat")


def gains(tune: Tune, params: Mapping[str, float]) -> dict[str, float | list[float]]:
    """The controller's gains in a trial: the searched value, else the spec's.

    Args:
        tune: The tune spec (its first run's system gives the spec's values).
        params: The trial's searched values by key (``controller.c1`` sets every element of an
            n-DOF gain, ``controller.c1[2]`` one).

    Returns:
        ``{name: value}``; for an n-DOF controller each a list of n.
    """
    system = tune.runs[0].system
    out = {}
    for name in GAINS:
        key = f"controller.{name}"
        try:
            spec_value = system.get(key)
        except PsmcError:  # this controller has no such gain (e.g. PID)
            continue
        if not isinstance(spec_value, list):
            out[name] = float(params[key]) if key in params else float(spec_value)
            continue
        values = [float(params[key]) if key in params else float(v) for v in spec_value]
        out[name] = [float(params.get(f"{key}[{i}]", v)) for i, v in enumerate(values, 1)]
    return out


def coordinates(g):
    """The number of coordinates of a trial's gains: the length of its list gains (1 without any)."""
    return max((len(v) for v in g.values() if isinstance(v, list)), default=1)


def _per_coordinate_rejection(tune, g):
    """The conditions of a trial per coordinate i: M_i = [[0, 1], [-c1_i, -c2_i]] Hurwitz and
    h <= D_i/P_i (the plant spec's coupled conditions follow in `rejection`)."""
    n = coordinates(g)
    at = {name: (v if isinstance(v, list) else [v] * n) for name, v in g.items()}
    for i in range(n):
        name = {base: element(base, i, n) for base in ("c1", "c2", "P", "D")}
        if "c1" in at and "c2" in at and not stability.is_hurwitz(at["c1"][i], at["c2"][i]):
            return (f"rejected: M{wording(n, '', f' of coordinate {i + 1}')} is not Hurwitz ({name['c1']} = "
                    f"{at['c1'][i]:.6g}, {name['c2']} = {at['c2'][i]:.6g}; needs c1 > 0 and c2 > 0)")
        if {"P", "D"} <= set(at) and min(at["P"][i], at["D"][i]) > 0:
            s = conditions.sampling_condition(tune.step, at["P"][i], at["D"][i])
            if not s.holds:
                return (f"rejected: sampling condition fails{wording(n, '', f' on coordinate {i + 1}')}: h = "
                        f"{s.step:.6g} > {name['D']}/{name['P']} = {s.limit:.6g}")
    return ""


@functools.lru_cache(maxsize=8)
def plant_spec(path):
    """(spec, component names) of a plant spec file."""
    from ..plants.generate import from_file

    return from_file(path)


def rejection(tune: Tune, params: Mapping[str, float]) -> str:
    """Why the analytic conditions reject a trial: per coordinate, then a plant spec's every
    condition (the coupled reaching of several coordinates included).

    Args:
        tune: The tune spec.
        params: The trial's searched values by key.

    Returns:
        ``"rejected: ..."``, or ``""`` when no condition rejects it.
    """
    g = gains(tune, params)
    vector = any(isinstance(v, list) for v in g.values())
    reason = _per_coordinate_rejection(tune, g)
    if reason:
        return reason
    if tune.plant is not None and {"c2", "k", "P", "D"} <= set(g):
        from ..verdicts.plant_conditions import evaluate_all

        spec, _ = plant_spec(tune.plant)
        at = {name: np.asarray(g[name], float) if vector else g[name] for name in ("c2", "k", "P", "D")}
        if vector:   # several coordinates: the proofs (verdicts.proved), a trial rejected where a condition fails at a point
            from ..plants.slices import slices_of
            from ..verdicts.proved import prove_all
            found = prove_all(spec, **at, step=tune.step, budget=TUNE_BUDGET, slices=slices_of(spec))
        else:
            found = evaluate_all(spec, **at, step=tune.step)
        for check in found:
            if check.holds is False:
                return f"rejected: {check.name}: {check.detail}"
    elif not vector and tune.dmax is not None and {"c2", "k", "D"} <= set(g):
        r = conditions.reaching_condition(g["c2"], g["k"], g["D"], tune.dmax, lam=g.get("lambda"),
                                         m_hat=g.get("m_hat", conditions.DEFAULT_M_HAT))
        if not r.holds:
            return f"rejected: reaching condition fails: k = {r.k:.6g} <= |c2 - D/m_hat|*dmax = {r.required_k:.6g}"
    return ""


def value(metrics: Mapping[str, float], goal: Goal) -> float:
    """The metric of a goal in a trial's metrics.

    Args:
        metrics: The trial's ``{column: value}``.
        goal: An objective or constraint (its ``column``).

    Returns:
        The value, nan when that scenario did not run.
    """
    return float(metrics.get(goal.column, math.nan))


def constraint_values(tune, metrics, diverged):
    """The constraint values of a trial's row: metric - bound (at_most) or bound - metric (at_least),
    nan when its metric is missing, and the divergence constraint (1 when a scenario diverged or
    failed, else 0)."""
    return [*(g.violation(value(metrics, g)) for g in tune.constraints), 1.0 if diverged else 0.0]


ANALYTIC = "analytic"   # the constraint of a rejected trial (1) or one that ran (0)
TOTAL = "violation"     # the one constraint Optuna is told: the sum of the positive told values


def told_constraints(tune, true, rejected):
    """{name: value} of the constraints as the sampler sees them: each spec constraint relative to
    its bound, violation/|bound| (so that violations in N and in m add up), 1 where unknown; the
    divergence one; and the analytic one (1 when the conditions rejected the trial). Optuna is told
    their positive sum (TOTAL): TPE and NSGA-II rank infeasible trials by that sum."""
    out = {}
    for g, c in zip(tune.constraints, true):
        scale = abs(g.bound) if g.bound else 1.0
        out[str(g)] = 0.0 if rejected else (c / scale if math.isfinite(c) else 1.0)
    return out | {DIVERGED: 0.0 if rejected else true[-1], ANALYTIC: 1.0 if rejected else 0.0}


def feasible(constraints: Iterable[float]) -> bool:
    r"""Whether every constraint value is known and $\le 0$.

    Args:
        constraints: The trial's constraint values (Optuna's convention, $c \le 0$ where it holds).

    Returns:
        True when all are finite and $\le 0$.
    """
    return all(math.isfinite(c) and c <= 0 for c in constraints)


def objective_values(tune, metrics):
    return [value(metrics, g) for g in tune.objectives]


PENALTY = 1e12


def penalised(tune, values, told):
    """The single value CMA-ES is told (it has no constraint handling): the objective when every
    told constraint holds, else PENALTY plus the total relative violation (worse than any feasible
    value, ranked by how far from feasible), with the sign of the direction."""
    excess = sum(max(c, 0.0) for c in told.values())
    if excess == 0 and all(math.isfinite(v) for v in values):
        return values[0]
    sign = 1.0 if tune.objectives[0].sense == "minimize" else -1.0
    return sign * (PENALTY + excess)
