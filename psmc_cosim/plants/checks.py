"""The conditions a plant spec adds to ``psmc check``, evaluated over its operating range.

With x1 = q, x2 = q̇, f̂1 = f̂ + b̂·u and the working surface (DESIGN.md section 3):

* b and b̂ of one sign: b/b̂ > 0 on the range and t in [0, T] (else the coupling feeds back
  positively: u pushes the plant away from where the model says it goes);
* b̂ bounded away from 0 with one sign on the range (the law (12) divides by ∂f̂1/∂x4);
* ∂f̂1/∂x4 = b̂·D invertible: min |b̂|·D > 0;
* reaching: ṡ = −k·sgn s − λs + g·d with g = c2 + ∂f̂1/∂x2 = c2 + ∂f̂/∂x2 + ∂b̂/∂x2·u − b̂·D and
  the model error d = q̈ − f̂1 = (f − f̂) + (b − b̂)·u + d_true, so s reaches 0 where
  k > sup|g|·sup|d|, both over q, q̇ in the range, u in operating_range.u and t in [0, T];
* sampling: h ≤ D/P (as for the built-in plant).

Each check is a small function returning a `PlantCheck`; `evaluate_all` runs them on a grid.
They hold on a run only while it stays in the range: `premises` verifies that on one run.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..analysis.conditions import sampling_condition
from .spec import evaluate, model_partials

GRID = 41
HORIZON = 10.0  # [s] of t over which f, b, d are sampled


@dataclass(frozen=True)
class PlantCheck:
    name: str
    holds: bool | None       # None: not checked (what is missing is in ``detail``)
    value: float | None
    detail: str
    key: str = ""            # short id: the condition's (premises.CONDITION_PREMISES) or the premise's
    at: float | None = None  # a premise: the time [s] it first failed (None: it held, or no time known)

    def to_dict(self):
        """As JSON allows: a non-finite value (an infinite bound B, say) is null; the detail names it."""
        return {"name": self.name, "key": self.key, "holds": self.holds, "value": _finite(self.value),
                "detail": self.detail, "at": _finite(self.at)}


def _finite(x):
    return x if x is None or math.isfinite(x) else None


def _grid(spec, with_u, horizon=HORIZON):
    axes = [np.linspace(*spec.q_range, GRID), np.linspace(*spec.qd_range, GRID), np.linspace(0.0, horizon, 11)]
    if with_u:
        axes.append(np.linspace(*spec.u_range, 11))
    return np.meshgrid(*axes, indexing="ij")


def _on(spec, expr, which, q, qd, t=0.0):
    return evaluate(expr, spec.values(which), q, qd, t)


def same_sign(spec, horizon=HORIZON):
    """b/b̂ > 0 everywhere on the range and t in [0, horizon]; the range of b/b̂ is the detail."""
    q, qd, t = np.meshgrid(np.linspace(*spec.q_range, GRID), np.linspace(*spec.qd_range, GRID),
                           np.linspace(0.0, horizon, GRID), indexing="ij")
    ratio = _on(spec, spec.b, "plant", q, qd, t) / _on(spec, spec.b_hat, "model", q, qd)
    lo, hi = float(np.min(ratio)), float(np.max(ratio))
    name = "b and b̂ of one sign: b/b̂ > 0"
    if lo > 0:
        return PlantCheck(name, True, lo, f"b/b̂ in [{lo:.4g}, {hi:.4g}] over the range and t in [0, {horizon:g}] s",
                          "sign")
    i = np.unravel_index(np.argmin(ratio), ratio.shape)
    return PlantCheck(name, False, lo, f"b/b̂ in [{lo:.4g}, {hi:.4g}]: the sign differs (b/b̂ = {lo:.4g} at q = "
                                       f"{q[i]:g}, qd = {qd[i]:g}, t = {t[i]:g} s): the loop feeds back positively",
                      "sign")


def b_hat_away_from_zero(spec):
    q, qd, _ = _grid(spec, False)
    b = _on(spec, spec.b_hat, "model", q, qd)
    low = float(np.min(np.abs(b)))
    one_sign = bool(np.all(b > 0) or np.all(b < 0))
    return PlantCheck("b̂ bounded away from 0 on the operating range", one_sign and low > 0, low,
                      f"min |b̂| = {low:.4g}, sign {'+' if np.all(b > 0) else '-' if np.all(b < 0) else 'changes'}",
                      "b_hat")


def dfhat1_dx4_invertible(spec, D):
    q, qd, _ = _grid(spec, False)
    low = float(np.min(np.abs(_on(spec, spec.b_hat, "model", q, qd)))) * D
    return PlantCheck("∂f̂1/∂x4 = b̂·D invertible", low > 0, low, f"min |b̂·D| = {low:.4g} (D = {D:g})", "dfhat1_dx4")


def reaching(spec, c2, k, D, horizon=HORIZON):
    if spec.u_range is None:
        return PlantCheck("reaching: k > sup|g|·sup|d|", None, None,
                          "not checked: the spec gives no operating_range.u to bound the input over", "reaching")
    q, qd, t, u = _grid(spec, True, horizon)
    p = model_partials(spec)
    g = c2 + _on(spec, p["df_dx2"], "model", q, qd) + _on(spec, p["db_dx2"], "model", q, qd) * u \
        - _on(spec, p["b"], "model", q, qd) * D
    true = _on(spec, spec.f, "plant", q, qd, t) + _on(spec, spec.b, "plant", q, qd, t) * u \
        + _on(spec, spec.d, "plant", q, qd, t)
    d = true - (_on(spec, p["f"], "model", q, qd) + _on(spec, p["b"], "model", q, qd) * u)
    need = float(np.max(np.abs(g)) * np.max(np.abs(d)))
    return PlantCheck("reaching: k > sup|g|·sup|d|", k > need, need,
                      f"sup|g| = {np.max(np.abs(g)):.4g}, sup|d| = {np.max(np.abs(d)):.4g}, product {need:.4g}, "
                      f"k = {k:g}", "reaching")


def sampling(step, P, D):
    s = sampling_condition(step, P, D)
    return PlantCheck("sampling: h <= D/P", bool(s.holds), float(step), f"h = {step:g}, D/P = {D / P:.4g}",
                      "sampling")


def evaluate_all(spec, *, c2, k, D, P, step, horizon=HORIZON):
    """Every plant condition for the gains given (the PSMC FMU's when the CLI has none), t over
    [0, horizon] where the plant depends on time."""
    return [same_sign(spec, horizon), b_hat_away_from_zero(spec), dfhat1_dx4_invertible(spec, D),
            reaching(spec, c2, k, D, horizon), sampling(step, P, D)]


def format_lines(checks):
    mark = {True: "holds", False: "FAILS", None: "not checked"}
    return [f"  {mark[c.holds]:12s} {c.name}: {c.detail}" for c in checks]
