"""The names of a plant's coordinates, and the sympy symbols its expressions are written over.

A plant has n coordinates. Coordinate i (0-based) of a per-coordinate variable is named by
`element`, the one function that decides it: the variable's own name for a plant of one
coordinate (a scalar plant's variables keep their names: ``q``, ``k``, ``u``), else ``q[2]``
(the FMI 2 element names, ``style="fmi"``) or ``q_2`` (the scalars of the generated C and the
sympy symbols, ``style="c"``). `wording` is the same decision for a text: what a label, unit or
title reads for one coordinate (the scalar text) and for several; `prefix` and `listed` are the
two texts every per-coordinate detail is written with.
"""
from __future__ import annotations

import numpy as np
import sympy

Q, QD, T = sympy.symbols("q qd t", real=True)
STATE = {"q": Q, "qd": QD}


def wording(n, one, several):
    """The text of a label for n coordinates: ``one`` (the scalar plant's text) for a plant of one
    coordinate, else ``several``. Every n = 1 name or label of the package is decided here."""
    return one if n == 1 else several


def element(name, i, n, style="fmi"):
    """Coordinate i's (0-based) element of ``name`` for n coordinates: ``name`` for n = 1, else
    ``name[i+1]`` (style "fmi"), ``name_{i+1}`` (style "c") or ``name{i+1}`` (style "plain")."""
    return indexed(name, i + 1, n, style)


def indexed(name, index, n, style="fmi"):
    """``name`` for n = 1, else ``name[index]`` (style "fmi"), ``name_index`` (style "c") or ``nameindex``
    (style "plain": a proof's axis, ``u2``): `element` with any index text (a coordinate's name, say)."""
    return wording(n, name, {"fmi": f"{name}[{index}]", "c": f"{name}_{index}", "plain": f"{name}{index}"}[style])


def elements(name, n, style="fmi"):
    """[`element`(name, i, n, style) for each coordinate i]."""
    return [element(name, i, n, style) for i in range(n)]


def label(i, coordinates):
    """Coordinate i as an output names it: ``q[2] (elbow)``, or ``q`` for one coordinate."""
    name = element("q", i, len(coordinates))
    return wording(len(coordinates), name, f"{name} ({coordinates[i]})")


def prefix(i, coordinates):
    """What a per-coordinate text of coordinate i starts with: ``q[2] (elbow): ``, nothing for one coordinate."""
    return wording(len(coordinates), "", f"{label(i, coordinates)}: ")


def listed(texts):
    """Texts of one value per coordinate as one text: ``[a, b]``, or the one text itself for one coordinate."""
    return wording(len(texts), texts[0], "[" + ", ".join(texts) + "]")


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
