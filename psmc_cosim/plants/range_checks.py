"""The checks a reader makes on the operating range, before anything is built from a spec.

`check_on_range` picks the check by the number of coordinates:

* one coordinate (`check_scalar`): every expression (f, b, d, f̂, b̂, A solved out) finite on
  a grid of GRID x GRID values of (q, q̇) with t on GRID values of [0, HORIZON], and b̂
  bounded away from 0 there with one sign (eq. 12 divides by ∂f̂1/∂x4 = b̂·D);
* n >= 2 (`check_forms`): every entry of the plant's A, f, B, d and the model's Â, f̂, B̂
  finite on the sample of the range, and the matrix each side inverts (B in the general form,
  M in the manipulator form) with a determinant of one sign, never 0, there: det is
  continuous, so a sign change on the sample means a singular point in between. The sample
  (`sample`): for n = 2 a full grid of GRID_2 values per axis of (q, q̇); for n >= 3 the box's
  centre and RANDOM uniform random points (seed 0), a sample, not a proof; t on 5 values of
  [0, HORIZON].

After the sample, `range_proofs`: M and M̂ symmetric as written (manipulator form), and the
matrix the law inverts (M̂, B̂; b̂ for one coordinate) and the plant's M proved nonsingular on
the whole range by interval branch and bound (refused with the point where it is singular, a
warning when neither is shown within its budget).

A URDF spec's check is its reader's (`urdf_spec`: M positive definite, h finite).
"""
from __future__ import annotations

import numpy as np
import sympy

from . import range_proofs
from .symbols import T, evaluate, state_symbols

GRID = 41
GRID_2 = 9
RANDOM = 4000
HORIZON = 10.0


def sample(ranges, n):
    """(q, q̇) points of the range as (n, m) arrays, and a description of the sample."""
    box = np.vstack([ranges["q"], ranges["qd"]])
    if n == 2:
        axes = np.meshgrid(*(np.linspace(lo, hi, GRID_2) for lo, hi in box), indexing="ij")
        points = np.stack([a.ravel() for a in axes])
        what = f"a grid of {GRID_2} values per axis of q and qd"
    else:
        u = np.random.default_rng(0).random((2 * n, RANDOM))
        points = np.hstack([box.mean(axis=1)[:, None], box[:, :1] + u * (box[:, 1:] - box[:, :1])])
        what = f"the centre and {RANDOM} random points (seed 0) of the q, qd box"
    return points[:n], points[n:], what


def _evaluate(matrix, values, symbols, arrays):
    """Each entry of ``matrix`` on the arrays (broadcast): shape (rows, cols, *points)."""
    shape = np.broadcast_shapes(*(np.shape(a) for a in arrays))
    out = np.empty((matrix.rows, matrix.cols) + shape)
    for i in range(matrix.rows):
        for j in range(matrix.cols):
            fn = sympy.lambdify(symbols, matrix[i, j].subs(values), modules="numpy")
            with np.errstate(all="ignore"):
                out[i, j] = np.broadcast_to(np.asarray(fn(*arrays), dtype=float), shape)
    return out


def _where(q, qd, k):
    fmt = ", ".join
    return f"q = [{fmt(f'{x:g}' for x in q[:, k])}], qd = [{fmt(f'{x:g}' for x in qd[:, k])}]"


def _keys(form, side, which):
    """The spec's key of an entry of the uniform form (for messages)."""
    if which == "A":
        return lambda i, j: f"{side}.M[{i + 1},{j + 1}]"
    if which == "B":
        return lambda i, j: f"{side}.B[{i + 1},{j + 1}]"
    if which == "f" and form.kind == "manipulator":
        return lambda i, j: f"{side}.c[{i + 1}] or {side}.g[{i + 1}]"
    return lambda i, j: f"{side}.{which}[{i + 1}]"


def check_forms(reader, spec):
    """n >= 2: fail (reader.fail: file: key: problem) where an entry is not finite or the inverted
    matrix is singular on the sample of the operating range."""
    n = spec.n
    q, qd, what = sample(spec.ranges, n)
    qs, qds = state_symbols(n)
    times = np.linspace(0.0, HORIZON, 5)[:, None]
    for side in ("plant", "model"):
        form, values = spec.forms[side], spec.values(side)
        symbols = (T, *qs, *qds)
        arrays = (times if side == "plant" else 0.0, *q, *qd)
        parts = {"A": form.A, "f": form.f, "B": form.B, "d": form.d}
        evaluated = {}
        for which, matrix in parts.items():
            if matrix is None:
                continue
            v = _evaluate(matrix, values, symbols, arrays)
            bad = ~np.isfinite(v)
            if bad.any():
                i, j, *rest = np.unravel_index(np.argmax(bad), bad.shape)
                reader.fail(_keys(form, side, which)(i, j),
                            f"not finite at {_where(q, qd, rest[-1])} inside the operating range (checked on {what})")
            evaluated[which] = v
        inverted = "A" if form.A is not None else "B"
        det = np.linalg.det(np.moveaxis(evaluated[inverted], (0, 1), (-2, -1)))
        if not (np.all(det > 0) or np.all(det < 0)):
            k = np.unravel_index(np.argmin(np.abs(det)), det.shape)[-1]
            name = {"A": "M", "B": "B"}[inverted] + ("̂" if side == "model" else "")
            reader.fail(f"{side}.{'M' if inverted == 'A' else 'B'}",
                        f"{name} is singular on the operating range: det {name} reaches 0 or changes sign near "
                        f"{_where(q, qd, k)} (checked on {what})")


def check_on_range(reader, spec):
    """The check of the spec's range: the symmetry of M and M̂, `check_scalar` for one coordinate,
    else `check_forms`, then the proof that the inverted matrices are nonsingular on the range."""
    range_proofs.check_symmetric(reader, spec)
    (check_scalar if spec.n == 1 else check_forms)(reader, spec)
    range_proofs.prove_nonsingular(reader, spec)


def check_scalar(reader, spec):
    """One coordinate: every expression finite on the grid of the range (t in [0, HORIZON]), and
    b̂ of one sign, never 0, there."""
    grid_q, grid_qd = np.meshgrid(np.linspace(*spec.q_range, GRID), np.linspace(*spec.qd_range, GRID))
    for key, expr, which in (("plant.f", spec.f, "plant"), ("plant.b", spec.b, "plant"), ("plant.d", spec.d, "plant"),
                             ("model.f", spec.f_hat, "model"), ("model.b", spec.b_hat, "model")):
        values = evaluate(expr, spec.values(which), grid_q, grid_qd, np.linspace(0.0, HORIZON, GRID)[:, None])
        if not np.isfinite(values).all():
            i = np.unravel_index(np.argmin(np.isfinite(values)), values.shape)
            reader.fail(key, f"not finite at q = {grid_q[i]:g}, qd = {grid_qd[i]:g} inside the operating range")
        if key == "model.b" and not (np.all(values > 0) or np.all(values < 0)):
            i = np.unravel_index(np.argmin(np.abs(values)), values.shape)
            reader.fail(key, f"b̂ reaches 0 (or changes sign) at q = {grid_q[i]:g}, qd = {grid_qd[i]:g} inside the "
                             "operating range: the law (12) divides by b̂·D")
