"""Proofs on the whole operating range, made when a spec is read: the mass matrices symmetric,
and the matrix each side inverts nonsingular everywhere in the range, not only on a sample.

* `check_symmetric`: in the manipulator form, M and M̂ are symmetric as written: for i < j
  the entries M[i,j] and M[j,i] are the same expression (sympy: M_ij − M_ji == 0, or
  ``simplify`` shows it). Where they differ, a numeric check at random points of the range
  (the parameters at their values) names a point where they differ; entries equal only for
  the parameters' values, or that sympy cannot show equal, are refused too: symmetry is a
  property of the mass matrix, not of its current values.
* `prove_nonsingular`: the matrix the law inverts (the model's M̂ in the manipulator form, B̂
  in the general form, b̂ for one coordinate) and the plant's M, over the box of the range
  (q, q̇ and, for the plant, t in [0, HORIZON]; only the axes the matrix depends on), by
  interval branch and bound (`intervals.minimize`, BUDGET seconds each). The quantity: up to
  DET_MAX coordinates the determinant (sympy's; its mean-value form is tight near its
  minimum) times its sign at the box's centre (for n = 1 the entry itself: b̂, M̂); beyond,
  for a symmetric matrix of one sign at the centre its least eigenvalue (of −M for a
  negative definite one), else σ_min² = λ_min(XᵀX). Proved when its rigorous lower bound is
  above TINY of the matrix's scale at the centre (TINY_SIGMA for σ_min); refused (SpecError
  naming the entry and the point) when a point is found where its rigorous upper bound is at
  or below that (a change of sign included: det is continuous, so it is 0 between that
  point and the centre); else accepted with a warning on stderr naming the gap.

A proof is made once per spec: "proved" is remembered under a key of the spec's `digest` (its
bytes and the files its dynamics reads), the side, the budget and the package's version, in
memory and as an empty file in ``<build dir>/proofs/`` (`building.toolchain.default_build_dir`),
so that the sweep and tune workers and the next ``psmc`` command skip it. Only "proved" is kept:
it is a fact about the spec, while "fails" and "not proved" print (or refuse) every time.
"""
from __future__ import annotations

import hashlib
import os
import sys
import tempfile

import numpy as np
import sympy

from .. import __version__, intervals
from ..building.toolchain import default_build_dir
from .naming import wording
from .symbols import T, state_symbols

BUDGET = 2.0        # seconds per matrix
TINY = 1e-9         # "singular": |det| within TINY of Hadamard's bound, λ_min within TINY of the largest entry
RANDOM = 64         # random points of the symmetry check
TINY_SIGMA = 1e-7   # the same for σ_min: its square's rounding at a point is about n·ε·scale², ~1e-15·scale²
DET_MAX = 3         # up to this n the determinant is enclosed (beyond, its sympy gradient takes seconds)
HORIZON = 10.0      # the plant's t range [0, HORIZON], as the sample check's (range_checks.HORIZON)
CACHE_FORMAT = 1    # part of the cache key: a change of the method proves again
PROVED = set()      # the cache keys proved in this process


def axes(spec, side):
    """[(symbol, name, low, high)]: q, q̇ of each coordinate (the names a spec writes) and t."""
    n = spec.n
    qs, qds = state_symbols(n)
    names = ([wording(n, "q", c) for c in spec.coordinates], [wording(n, "qd", f"qd_{c}") for c in spec.coordinates])
    out = []
    for syms, labels, key in ((qs, names[0], "q"), (qds, names[1], "qd")):
        out += [(s, labels[i], *spec.ranges[key][i]) for i, s in enumerate(syms)]
    if side == "plant":
        out.append((T, "t", 0.0, HORIZON))
    return out


def point_text(names, x):
    return ", ".join(f"{k} = {v:.6g}" for k, v in zip(names, x))


# ------------------------------------------------------------ symmetry
def check_symmetric(reader, spec):
    """Refuse (reader.fail) a manipulator form's M or M̂ whose M[i,j] and M[j,i] differ."""
    for side in ("plant", "model"):
        form = spec.forms[side]
        if form.kind != "manipulator" or form.A is None:
            continue
        a = form.A
        for i in range(a.rows):
            for j in range(i + 1, a.cols):
                diff = a[i, j] - a[j, i]
                if diff != 0 and sympy.simplify(diff) != 0:
                    reader.fail(f"{side}.M[{i + 1},{j + 1}]", _asymmetry(spec, side, a, i, j))


def _asymmetry(spec, side, a, i, j):
    """The refusal's text: where M[i,j] and M[j,i] differ at the parameters' values (by more
    than rounding: 1e-12 of their size), or that they differ as written."""
    hat = "̂" if side == "model" else ""
    head = (f"M{hat} is not symmetric: {side}.M[{i + 1},{j + 1}] and {side}.M[{j + 1},{i + 1}] differ")
    free = a[i, j].free_symbols | a[j, i].free_symbols
    box = [b for b in axes(spec, side) if b[0] in free] or axes(spec, side)[:1]
    fn = sympy.lambdify([b[0] for b in box], [a[i, j].subs(spec.values(side)), a[j, i].subs(spec.values(side))],
                        modules="numpy")
    lo, hi = np.array([b[2] for b in box]), np.array([b[3] for b in box])
    points = lo + np.random.default_rng(0).random((RANDOM, len(box))) * (hi - lo)
    with np.errstate(all="ignore"):
        upper, lower = (np.broadcast_to(np.asarray(v, dtype=float), (RANDOM,)) for v in fn(*points.T))
        values = upper - lower
        apart = np.abs(values) > 1e-12 * np.maximum(np.abs(upper), np.abs(lower))
    k = int(np.nanargmax(np.where(apart, np.abs(values), np.nan))) if apart.any() else 0
    if apart[k]:
        where = point_text([b[1] for b in box], points[k])
        return f"{head} by {values[k]:.6g} at {where} (a mass matrix is symmetric)"
    return (f"{head} as written (equal at the parameters' values only, or not provably): write the same "
            "expression in both (a mass matrix is symmetric for every parameter value)")


# ------------------------------------------------------------ nonsingular
def inverted(spec, side):
    """(key, name, matrix) of the matrix ``side`` inverts, or None (the plant's general form
    inverts nothing)."""
    form = spec.forms[side]
    hat = "̂" if side == "model" else ""
    if form.A is not None:
        return f"{side}.M", f"M{hat}", form.A
    if side == "plant":
        return None
    scalar = "model.b" in spec.texts
    return ("model.b", "b̂", form.B) if scalar else ("model.B", "B̂", form.B)


def prove_nonsingular(reader, spec, budget=None):
    """Each inverted matrix proved nonsingular on the range, refused where it is singular (with
    the point), or a warning on stderr naming the gap (``budget`` seconds each, default BUDGET)."""
    budget = BUDGET if budget is None else budget
    for side in ("model", "plant"):
        which = inverted(spec, side)
        if which is None:
            continue
        key, name, matrix = which
        remembered = cache_key(spec, side, budget)
        if is_proved(remembered):
            continue
        outcome = nonsingular(matrix, axes(spec, side), spec.values(side), name, budget)
        if outcome.status == "proved":
            remember(remembered)
        if outcome.status == "fails":
            reader.fail(key, outcome.text)
        if outcome.status == "not proved":
            print(f"psmc: warning: {reader.path}: {key}: {outcome.text}", file=sys.stderr)


def cache_key(spec, side, budget):
    """The key of "``side``'s inverted matrix is nonsingular on the range" for ``spec``, or None
    where the spec has no file to digest."""
    try:
        digest = spec.digest()
    except (AttributeError, OSError, TypeError):
        return None
    text = f"{CACHE_FORMAT}|{__version__}|{digest}|{side}|{float(budget)!r}"
    return hashlib.sha256(text.encode()).hexdigest()


def _cache_dir():
    return default_build_dir() / "proofs"


def is_proved(key):
    """True if ``key`` was proved in this process or by an earlier one (its file exists)."""
    if key is None:
        return False
    if key in PROVED:
        return True
    try:
        found = (_cache_dir() / key).is_file()
    except OSError:
        return False
    if found:
        PROVED.add(key)
    return found


def remember(key):
    """Keep ``key`` as proved: in memory, and as a file when the build folder is writable (written
    under a temporary name and renamed, so a parallel worker never reads half of it)."""
    if key is None:
        return
    PROVED.add(key)
    try:
        folder = _cache_dir()
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".part-")
        os.close(fd)
        os.replace(tmp, folder / key)
    except OSError:
        pass


def nonsingular(matrix, box, values, name, budget=BUDGET):
    """`intervals.Verdict` of "``matrix`` is nonsingular on ``box``" ([(symbol, name, lo, hi)]);
    ``values`` {Symbol: float} are the parameters'."""
    free = matrix.free_symbols
    used = [b for b in box if b[0] in free] or [(sympy.Dummy("unused"), "none", 0.0, 1.0)]
    syms, names = [b[0] for b in used], [b[1] for b in used]
    lo, hi = np.array([b[2] for b in used]), np.array([b[3] for b in used])
    try:
        goal = _objective(matrix, syms, values, 0.5 * (lo + hi), name)
    except intervals.UnsupportedExpression as exc:
        return intervals.Verdict("not proved", f"{name} not proved nonsingular on the operating range: {exc}")
    if goal is None:
        return intervals.Verdict("not proved", f"{name} not proved nonsingular on the operating range: "
                                               "not finite at the range's centre")
    objective, what, threshold, centre = goal
    bound = intervals.minimize(objective, lo, hi, threshold=threshold, budget=budget, names=tuple(names))
    if bound.holds(threshold):
        return intervals.Verdict("proved", f"{name} nonsingular: {what} >= {bound.bound:.6g} on the operating range")
    if bound.fails(threshold):
        return intervals.Verdict("fails", f"{name} is singular inside the operating range: {what} <= "
                                          f"{bound.estimate:.3g} at {point_text(names, bound.witness)} "
                                          f"({what} = {centre:.3g} at the range's centre)", bound.point())
    return intervals.Verdict("not proved", f"{name} not proved nonsingular on the operating range within "
                                           f"{budget:g} s: {what} between a proved {bound.bound:.3g} and "
                                           f"{bound.estimate:.3g} at {point_text(names, bound.witness)} "
                                           f"(gap {bound.gap:.3g}, stopped by {bound.reason})")


def _objective(matrix, syms, values, mid, name):
    """(objective, its name, threshold, its value at the centre) of `nonsingular`, or None when
    the matrix is not finite at the centre. Up to DET_MAX coordinates: s·det (s the sign of det
    at the centre), its threshold TINY·Π_i ‖row_i‖ there (Hadamard's bound of |det|); beyond:
    `_spectral`."""
    f = intervals.IntervalFunction(matrix, syms, constants=values)
    at = np.asarray(f.at(mid[None]).mid(), dtype=float)[0]
    if not np.all(np.isfinite(at)):
        return None
    if matrix.rows > DET_MAX:
        return _spectral(f, at, name)
    det = intervals.IntervalFunction(matrix.det(method="berkowitz"), syms, constants=values)
    value = float(np.asarray(det.at(mid[None]).mid(), dtype=float).reshape(-1)[0])
    sign = -1.0 if value < 0 else 1.0
    hadamard = float(np.prod(np.linalg.norm(at, axis=1)))
    what = ("" if sign > 0 else "−") + (f"det {name}" if matrix.rows > 1 else name)
    return (lambda lo, hi: det.enclose(lo, hi) * sign), what, TINY * max(hadamard, np.finfo(float).tiny), sign * value


def _spectral(f, at, name):
    """`_objective` beyond DET_MAX: for a symmetric matrix of one sign at the centre its least
    eigenvalue (of −X for a negative definite one), else σ_min² = λ_min(XᵀX); the threshold
    TINY (TINY_SIGMA²) of the largest entry's magnitude (squared) there."""
    scale = max(float(np.abs(at).max()), np.finfo(float).tiny)
    if np.array_equal(at, at.T):
        lam = np.linalg.eigvalsh(at)
        for sign, what in ((1.0, f"λ_min({name})"), (-1.0, f"λ_min(−{name})")):
            if np.all(sign * lam > 0):
                return intervals.least_eigenvalue(lambda lo, hi, s=sign: f.enclose(lo, hi) * s), what, TINY * scale, \
                    float(sign * lam[0])

    def gram(lo, hi):
        s = f.enclose(lo, hi)
        return intervals.matmul(intervals.transpose(s), s)
    sigma = float(np.linalg.svd(at, compute_uv=False).min())
    return intervals.least_eigenvalue(gram), f"σ_min({name})²", (TINY_SIGMA * scale) ** 2, sigma ** 2
