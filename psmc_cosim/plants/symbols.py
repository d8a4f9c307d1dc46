"""The sympy symbols a plant's expressions are written over, and the names of its coordinates
(`naming`, re-exported here: `element`, `wording`, `label`, `prefix`, `listed`, ...).
"""
from __future__ import annotations

import numpy as np
import sympy

from .naming import element, elements, indexed, label, listed, prefix, wording  # noqa: F401  (the names, re-exported)

Q, QD, T = sympy.symbols("q qd t", real=True)
STATE = {"q": Q, "qd": QD}


def state_symbols(n):
    """The sympy symbols of q and q̇ for n coordinates: (q,), (qd,) for n = 1 (those of a scalar
    spec), (q_1, ..., q_n), (qd_1, ..., qd_n) for several."""
    return (tuple(sympy.Symbol(s, real=True) for s in elements("q", n, "c")),
            tuple(sympy.Symbol(s, real=True) for s in elements("qd", n, "c")))


def derivative(expr, var):
    """∂expr/∂var, with the derivatives of |x|, sgn, min and max taken almost everywhere
    (DiracDelta → 0, Heaviside(x) → [x > 0]) so that every result prints as C."""
    d = sympy.diff(expr, var)
    d = d.replace(sympy.DiracDelta, lambda *args: sympy.Integer(0))
    return d.replace(sympy.Heaviside, lambda x, *args: sympy.Piecewise((1, x > 0), (0, True)))


def evaluate(expr, values, q, qd, t=0.0):
    """``expr`` (over q, qd, t) with parameter ``values`` ({Symbol: float}) at arrays q, qd (and
    t), as numpy (sympy's lambdify of an expression that `expressions.parse` built)."""
    fn = sympy.lambdify((Q, QD, T), expr.subs(values), modules="numpy")
    with np.errstate(all="ignore"):
        return np.broadcast_to(np.asarray(fn(q, qd, t), dtype=float), np.broadcast_shapes(np.shape(q), np.shape(t)))
