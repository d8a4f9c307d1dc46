"""Units as products of symbols with integer exponents ("N.s/m" = N·s·m⁻¹, "N/(m.s)", "m/s2",
"kg.m2", "1/s"), rewritten into a plant spec's units and expanded into SI base units for the
FMI ``<UnitDefinitions>``.

The built-in declarations write a coordinate in m and a force in N (the paper's vehicle). A
spec's coordinate i has its own units (spec.coordinate_units: q in rad or m, u in N.m or N, or
any other, e.g. a maglev's A2): `for_coordinate` puts L = the coordinate's unit for m, F = the
force's unit for N, and F·s²/L for kg (the proxy mass m_p of a revolute joint is an inertia).
"""
from __future__ import annotations

import re
from dataclasses import replace

_FACTOR = re.compile(r"([A-Za-z%]+)(-?\d+)?")
# SI base units of the symbols the declarations and the shipped specs use: {symbol: (factor, {base: exponent})}
_BASE = {"m": (1.0, {"m": 1}), "s": (1.0, {"s": 1}), "kg": (1.0, {"kg": 1}), "A": (1.0, {"A": 1}),
         "K": (1.0, {"K": 1}), "mol": (1.0, {"mol": 1}), "cd": (1.0, {"cd": 1}), "rad": (1.0, {"rad": 1}),
         "N": (1.0, {"kg": 1, "m": 1, "s": -2}), "Hz": (1.0, {"s": -1}), "V": (1.0, {"kg": 1, "m": 2, "s": -3, "A": -1}),
         "W": (1.0, {"kg": 1, "m": 2, "s": -3}), "J": (1.0, {"kg": 1, "m": 2, "s": -2}), "%": (0.01, {})}
BASE_ORDER = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")   # the attributes of FMI's <BaseUnit>


def parse(text):
    """{symbol: exponent} of unit ``text`` in the order the symbols appear; None when it is not a
    product of symbols ("1" stands for no symbol; one level of parentheses after a '/')."""
    out, sign, depth = {}, 1, 0
    for token in re.findall(r"[A-Za-z%]+-?\d*|[./()]|\d+", text.replace(" ", "")):
        if token == "/":
            sign = -1
        elif token == "(":
            depth += 1
        elif token == ")":
            depth, sign = depth - 1, 1
        elif token == ".":
            sign = sign if depth else 1
        elif token.isdigit():
            if token != "1":
                return None
        else:
            m = _FACTOR.fullmatch(token)
            if m is None:
                return None
            out[m[1]] = out.get(m[1], 0) + sign * int(m[2] or 1)
            sign = sign if depth else 1
    return {k: e for k, e in out.items() if e}


def render(powers):
    """Unit text of {symbol: exponent}: the positive powers joined by '.', then '/' and the negative
    ones (parenthesised when several); "1" for none."""
    def term(k, e):
        return k if e == 1 else f"{k}{e}"
    num = [term(k, e) for k, e in powers.items() if e > 0]
    den = [term(k, -e) for k, e in powers.items() if e < 0]
    top = ".".join(num) or "1"
    if not den:
        return top
    return f"{top}/{den[0]}" if len(den) == 1 else f"{top}/({'.'.join(den)})"


def _times(a, b, k=1):
    out = dict(a)
    for s, e in b.items():
        out[s] = out.get(s, 0) + k * e
    return {s: e for s, e in out.items() if e}


def rewrite(unit, length, force):
    """``unit`` (a declaration's, in m and N) with m -> ``length`` and N -> ``force`` (unit texts);
    kg -> force·s²/length. ``unit`` itself when a text does not parse, or length and force are m and N."""
    if unit is None or (length, force) == ("m", "N"):
        return unit
    powers, L, F = parse(unit), parse(length), parse(force)
    if powers is None or L is None or F is None:
        return unit
    mass = _times(_times(F, {"s": 2}), L, -1)
    out = {}
    for s, e in powers.items():
        out = _times(out, {"m": L, "N": F, "kg": mass}.get(s, {s: 1}), e)
    return render(out)


def base_units(unit):
    """(factor, {base: exponent}) of ``unit`` in SI base units (BASE_ORDER), or None if a symbol is unknown."""
    powers = parse(unit)
    if powers is None:
        return None
    factor, base = 1.0, {}
    for s, e in powers.items():
        if s not in _BASE:
            return None
        f, b = _BASE[s]
        factor *= f ** e
        base = _times(base, b, e)
    return factor, {k: base[k] for k in BASE_ORDER if k in base}


def for_coordinates(component, units):
    """``component`` with the units of its non-plant-specific variables in the spec's units:
    ``units`` {"q": [unit of coordinate i], "u": [...]} (spec.coordinate_units). An array's element
    i takes coordinate i's; a scalar the coordinates' common one (its declared unit when they mix)."""
    lengths, forces = units.get("q") or [], units.get("u") or []
    if not lengths or not forces or None in lengths or None in forces:
        return component

    def unit_of(v):
        if v.plant_specific or v.unit is None:
            return v.unit
        if v.index:
            i = v.index[0] - 1
            return rewrite(v.unit, lengths[i], forces[i])
        if len(set(lengths)) == 1 and len(set(forces)) == 1:
            return rewrite(v.unit, lengths[0], forces[0])
        return None

    return replace(component, variables=tuple(replace(v, unit=unit_of(v)) for v in component.variables))
