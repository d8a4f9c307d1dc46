r"""The numeric view of a plant spec that the per-coordinate checks evaluate (n coordinates).

The checks of ``psmc check --plant`` are written once, for n coordinates, against the numeric
API of a spec (the n-DOF contract, section 5):

```text
plant_numeric(t, q, qd) -> (f (n,), B (n, n), d (n,))      q̈ = f + B·u + d
model_numeric(q, qd) -> (f̂ (n,), B̂ (n, n))                 q̈ = f̂ + B̂·u (the controller's model)
model_jacobians(q, qd, u) -> (∂F/∂q, ∂F/∂q̇), each (n, n),   F = f̂ + B̂·u
```

`view(spec)` wraps a spec into a `Numeric` whose evaluators take a batch of points at once:
``q``, ``qd``, ``u`` of shape (n, *shape) and ``t`` of shape ``shape``, and return ``f``
(n, *shape), ``B`` (n, n, *shape), and its `grid`, the points a check takes its suprema over
(`samples`, `box_points`). A spec of several coordinates is evaluated point by point through its
own API, on `FactorialGrid`. A spec of one coordinate is evaluated on whole arrays, its $f$, $b$, $d$,
$\hat f$, $\hat b$ with `symbols.evaluate`, on `ScalarGrid`, the grid the scalar checks always used ($41 \times 41$
values of $q$ and $\dot q$, $t$ and $u$ on 11 or 41 values): the numbers of `psmc check` on a scalar spec
(docs/measured/check*.txt) are those of that grid, and a different sampling would change them.
`view` makes that choice once (a robot's one joint, with no expressions, takes the factorial grid).

`FactorialGrid` is a full factorial grid with the same number m of values on each of the 2n state axes, m the
largest (at least 2: the corners of the box) with at most `BUDGET` points; t on 3 values
and $u$ on the corners of its box (plus its centre): $d$ and $\partial F/\partial \dot q$ are affine in $u$, so their
moduli take their suprema over the $u$ box at its corners. Past $2^{2n} > \mathrm{BUDGET} / (3 (2^n + 1))$
($n \ge 5$) the states are `BUDGET` uniform random points (seed 0) plus the box's centre: a sample,
not a proof, as every grid is.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .spec import model_partials
from .symbols import elements, evaluate, label

if TYPE_CHECKING:
    from collections.abc import Callable, Mapping

    from .spec import PlantSpec

GRID = 41        # n = 1: values per state axis (the scalar checks' grid)
BUDGET = 4000    # FactorialGrid: at most this many points of (q, q̇, t, u) per check
MAX_CORNERS = 64  # FactorialGrid: the u box's corners taken (all of them up to n = 6)


@dataclass(frozen=True)
class Numeric:
    """A spec's plant and model as batched numpy functions (see the module docstring)."""

    n: int
    """The number of coordinates."""
    coordinates: tuple
    """The coordinates' names, one per coordinate."""
    ranges: dict
    """The operating range: ``{"q": (n, 2), "qd": (n, 2), "u": (n, 2) or None}``."""
    plant: Callable
    """``(t, q, qd) -> (f, B, d)``, batched."""
    model: Callable
    """``(q, qd) -> (f_hat, B_hat)``, batched."""
    jacobians: Callable
    """``(q, qd, u) -> (dF_dq, dF_dqd)``, batched."""
    gains: dict = field(default_factory=dict)
    """``{name: (n,) array}``: the spec's own gains."""
    grid: object = None
    """`ScalarGrid` or `FactorialGrid`: the points of `samples` and `box_points`."""

    def label(self, i: int) -> str:
        """The i-th coordinate as the output names it.

        Args:
            i: The coordinate's index (0-based).

        Returns:
            ``q[2] (elbow)``; ``q`` for $n = 1$.
        """
        return label(i, self.coordinates)


def view(spec: PlantSpec, model_values: Mapping[str, float] | None = None) -> Numeric:
    """The `Numeric` of a spec: one coordinate evaluated on whole arrays on the scalar checks'
    grid, several point by point through the spec's n-DOF API on a factorial grid (the module
    docstring says why one coordinate keeps its own).

    Args:
        spec: The plant spec.
        model_values: ``{name: value}`` replacing the model's parameter values (as the PSMC's
            values in effect do on a run; one coordinate only).

    Returns:
        The batched view.
    """
    ranges = {k: None if spec.ranges.get(k) is None else np.asarray(spec.ranges[k], float) for k in ("q", "qd", "u")}
    gains = {k: np.asarray(v, float) for k, v in spec.gains.items()}
    scalar = spec.n == 1 and spec.f is not None       # a robot's one joint has no expressions: its API, point by point
    evaluators, grid = (_arrays(spec, model_values), ScalarGrid) if scalar else (_points(spec), FactorialGrid)
    return Numeric(spec.n, tuple(spec.coordinates), ranges, *evaluators, gains, grid)


def _arrays(spec, model_values=None):
    """One coordinate: f, b, d, f̂, b̂ and the model's partials through `symbols.evaluate`, on
    the arrays given (no per-point loop)."""
    plant_values = spec.values("plant")
    model = spec.values("model")
    if model_values:
        model = {sym: model_values.get(sym.name, value) for sym, value in model.items()}
    p = model_partials(spec)

    def ev(expr, values, q, qd, t=0.0):
        return evaluate(expr, values, q[0], qd[0], t)

    def plant(t, q, qd):
        return (ev(spec.f, plant_values, q, qd, t)[None], ev(spec.b, plant_values, q, qd, t)[None, None],
                ev(spec.d, plant_values, q, qd, t)[None])

    def model_fn(q, qd):
        return ev(p["f"], model, q, qd)[None], ev(p["b"], model, q, qd)[None, None]

    def jacobians(q, qd, u):
        return ((ev(p["df_dx1"], model, q, qd) + ev(p["db_dx1"], model, q, qd) * u[0])[None, None],
                (ev(p["df_dx2"], model, q, qd) + ev(p["db_dx2"], model, q, qd) * u[0])[None, None])

    return plant, model_fn, jacobians


def _points(spec):
    """An n-DOF spec (contract section 5) as a batched view: its evaluators called point by point."""
    n = int(spec.n)

    def each(fn, *arrays):
        shape = np.shape(arrays[-1])[1:]
        flat = [np.reshape(a, (-1,) if a.ndim == len(shape) else (n, -1)) for a in arrays]
        outs = [fn(*(a[j] if a.ndim == 1 else a[:, j] for a in flat)) for j in range(flat[-1].shape[-1])]
        return tuple(np.stack([np.asarray(o[k], float) for o in outs], axis=-1).reshape(np.shape(outs[0][k]) + shape)
                     for k in range(len(outs[0])))

    return (lambda t, q, qd: each(spec.plant_numeric, np.broadcast_to(t, np.shape(q)[1:]), q, qd),
            lambda q, qd: each(spec.model_numeric, q, qd),
            lambda q, qd, u: each(spec.model_jacobians, q, qd, u))


def samples(nv: Numeric, horizon: float, t_points: int = 11, with_u: bool = False,
            with_t: bool = True) -> dict[str, np.ndarray]:
    """The points a check takes its suprema over, on the view's grid.

    Args:
        nv: The view (`view`).
        horizon: The last time of the t axis (s).
        t_points: Values of t on the scalar grid.
        with_u: Whether to sample u over its box too.
        with_t: False (a model-only check): $t = 0$ alone on a factorial grid (the scalar grid
            keeps its t axis).

    Returns:
        ``{"q", "qd": (n, *shape), "t": shape, "u": (n, *shape) when with_u}``.
    """
    return nv.grid.samples(nv, horizon, t_points, with_u, with_t)


def box_points(nv: Numeric, lo: np.ndarray, hi: np.ndarray, m: int = 21) -> tuple[np.ndarray, np.ndarray]:
    r"""$(q, \dot q)$ points of the box [lo, hi]: on the scalar grid the $m \times m$ grid, on a factorial grid
    at most $m^2$ points.

    Args:
        nv: The view (`view`).
        lo: (n, 2): row i the low ends of $(q_i, \dot q_i)$.
        hi: (n, 2): row i the high ends.
        m: Values per axis.

    Returns:
        ``(q, qd)``, each (n, *shape).
    """
    return nv.grid.box_points(nv, lo, hi, m)


class ScalarGrid:
    """One coordinate's points: the scalar checks' grids, as whole (1, ...) arrays."""

    @staticmethod
    def samples(nv, horizon, t_points, with_u, with_t):
        q, qd = nv.ranges["q"], nv.ranges["qd"]
        axes = [np.linspace(*q[0], GRID), np.linspace(*qd[0], GRID), np.linspace(0.0, horizon, t_points)]
        if with_u:
            axes.append(np.linspace(*nv.ranges["u"][0], 11))
        grid = np.meshgrid(*axes, indexing="ij")
        out = {"q": grid[0][None], "qd": grid[1][None], "t": grid[2]}
        return out | ({"u": grid[3][None]} if with_u else {})

    @staticmethod
    def box_points(nv, lo, hi, m):
        grid_q, grid_qd = np.meshgrid(np.linspace(lo[0, 0], hi[0, 0], m), np.linspace(lo[0, 1], hi[0, 1], m))
        return grid_q[None], grid_qd[None]


class FactorialGrid:
    """n coordinates' points: a factorial grid within `BUDGET` (the module docstring), flattened to one axis."""

    @staticmethod
    def samples(nv, horizon, t_points, with_u, with_t):
        n, box = nv.n, np.vstack([nv.ranges["q"], nv.ranges["qd"]])
        times = np.linspace(0.0, horizon, 3 if with_t else 1)
        inputs = _corners(nv.ranges["u"]) if with_u else np.zeros((n, 1))
        per_state = len(times) * inputs.shape[1]
        states = _states(box, max(1, BUDGET // per_state))
        # every (state, t, u) combination, flattened to one axis of points
        s, k, j = np.meshgrid(np.arange(states.shape[1]), np.arange(len(times)), np.arange(inputs.shape[1]), indexing="ij")
        s, k, j = s.ravel(), k.ravel(), j.ravel()
        out = {"q": states[:n, s], "qd": states[n:, s], "t": times[k]}
        return out | ({"u": inputs[:, j]} if with_u else {})

    @staticmethod
    def box_points(nv, lo, hi, m):
        states = _states(np.vstack([np.stack([lo[:, 0], hi[:, 0]], 1), np.stack([lo[:, 1], hi[:, 1]], 1)]), m * m)
        return states[:nv.n], states[nv.n:]


def _corners(box):
    """The u box's corners (the first MAX_CORNERS) and its centre, as columns (n, m)."""
    n = box.shape[0]
    corners = [np.array(c) for c in itertools.islice(itertools.product((0, 1), repeat=n), MAX_CORNERS)]
    cols = [box[np.arange(n), c] for c in corners] + [box.mean(axis=1)]
    return np.stack(cols, axis=1)


def _states(box, budget):
    """(2n, m) points of the state box: a factorial grid of m values per axis (m >= 2), or
    random points plus the centre where even the corners exceed the budget."""
    dims = box.shape[0]
    m = int(np.floor(budget ** (1.0 / dims) + 1e-9))
    if m >= 2:
        axes = [np.linspace(lo, hi, m) for lo, hi in box]
        return np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")])
    rng = np.random.default_rng(0)
    points = box[:, :1] + (box[:, 1:] - box[:, :1]) * rng.random((dims, budget))
    return np.hstack([box.mean(axis=1, keepdims=True), points])


def gain(values: Mapping[str, float], name: str, n: int) -> np.ndarray:
    """A gain as an (n,) array from PSMC parameter values by name.

    Args:
        values: Parameter values by name: the elements (`symbols.elements`: ``name[1]`` ..
            ``name[n]``, the FMI 2 element names; ``name`` itself for $n = 1$), or an (n,) or
            scalar value stored under ``name``.
        name: The gain's name.
        n: The number of coordinates.

    Returns:
        (n,) array.
    """
    names = elements(name, n)
    if names != [name] and names[0] in values:
        return np.array([float(values[k]) for k in names])
    return np.broadcast_to(np.asarray(values[name], float), (n,)).copy()
