"""The names of a plant's coordinates: one function, `element`, decides them (no sympy here,
so a command that prints names does not load it; `symbols` re-exports these names).

A plant has n coordinates. Coordinate i (0-based) of a per-coordinate variable is named by
`element`: the variable's own name for a plant of one coordinate (a scalar plant's variables keep
their names: ``q``, ``k``, ``u``), else ``q[2]`` (the FMI 2 element names, ``style="fmi"``) or
``q_2`` (the scalars of the generated C and the sympy symbols, ``style="c"``). `wording` is the
same decision for a text: what a label, unit or title reads for one coordinate (the scalar text)
and for several; `prefix` and `listed` are the two texts every per-coordinate detail is written with.
"""
from __future__ import annotations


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
