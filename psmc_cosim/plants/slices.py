r"""The reference's tube cut in time: one box of (q, q̇, u) per slice of the window (issue 29).

The box hull of `tube` holds every state the loop visits, but also every combination of the
coordinates' extremes, which it never visits (on an arm whose joints follow one sine, the hull of
q is a cube where the tube is a thin curve along its diagonal). A verdict needs its bound only at
the states the loop is in at each time, so the set may be the union of the slices' boxes: slice j
holds the reference over t in [edges[j], edges[j + 1]] (times taken modulo ``window``), widened by
the margins. The premise run verifies that the state at each time lies in the box of its slice.

The switching set (``[operating_range] switching = true``, a robot spec's, with slices): the input set of
slice j is not its u box U_j but $U_j + \hat M(q) Z$, $Z = \{\lvert z_l \rvert \le h k_l\}$ with the
controller's step h and gains k: the switching terms move the torque by $\hat M(q)$ times a vector of at most
$h k$ per joint, so U_j holds the smooth torque only (`robot_mass` gives $\hat M(q)$ at the run's samples).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import tube


@dataclass(frozen=True)
class Slices:
    """The tube's boxes per slice of time.

    Attributes:
        edges: The slices' ends in time, (m + 1,), increasing, from 0 to ``window``.
        window: The span the slices repeat with [s]: t is taken modulo it.
        q: Slice j's box of q, (m, n, 2) ([..., 0] the low ends).
        qd: Slice j's box of q̇, (m, n, 2).
        u: Slice j's box of u, (m, n, 2), or None (no u box).
    """
    edges: np.ndarray
    window: float
    q: np.ndarray
    qd: np.ndarray
    u: np.ndarray | None

    @property
    def count(self) -> int:
        """The number of slices m."""
        return len(self.edges) - 1

    def index(self, t) -> np.ndarray:
        """The slice of each time ``t`` (array): the j with edges[j] <= t mod window < edges[j + 1]."""
        phase = np.mod(np.asarray(t, float), self.window)
        return np.clip(np.searchsorted(self.edges, phase, side="right") - 1, 0, self.count - 1)


MAX_SLICES = 4096
"""The most slices a spec may state (``[operating_range] slices``): far beyond the need (the UR5's
enclosures were within 5 % of their estimate at 64), and each slice is one proof."""
SLICE_SAMPLES = 17
"""Dense times per slice besides the window's own samples (`tube.times`) falling inside it and its ends."""


def _hull(x):
    return np.stack([x.min(axis=1), x.max(axis=1)], axis=1)


def slice_times(par, edges):
    """The times each slice's hull is taken over: (t, starts): every slice's ends, SLICE_SAMPLES dense
    times, and the window's samples inside it (`tube.times`: every extremum of sin θ and cos θ, so a
    sine's hull over a slice is exact), concatenated slice after slice; ``starts[j]`` is where slice j's
    times begin in ``t``."""
    whole = tube.times(par, float(edges[-1]))
    parts = []
    for a, b in zip(edges[:-1], edges[1:]):
        inside = whole[(whole >= a) & (whole <= b)]
        parts.append(np.unique(np.concatenate([np.linspace(a, b, SLICE_SAMPLES), inside])))
    starts = np.cumsum([0] + [len(p) for p in parts[:-1]])
    return np.concatenate(parts), starts


def _per_slice(x, starts):
    """(m, n, 2): the hull of the columns of ``x`` (n, total) over each slice's run of times."""
    return np.stack([np.minimum.reduceat(x, starts, axis=1).T, np.maximum.reduceat(x, starts, axis=1).T], axis=2)


def _widened(hulls, whole, box, what):
    """``hulls`` (m, n, 2) widened by the per-side margins that separate ``box`` (n, 2) from ``whole``
    (n, 2), the window's hull (never below 0), then intersected with ``box``; TubeError when a slice
    lies outside the box."""
    lo_margin = np.maximum(whole[:, 0] - box[:, 0], 0.0)
    hi_margin = np.maximum(box[:, 1] - whole[:, 1], 0.0)
    out = np.stack([np.maximum(hulls[..., 0] - lo_margin, box[:, 0]), np.minimum(hulls[..., 1] + hi_margin, box[:, 1])], axis=2)
    bad = np.argwhere(out[..., 0] > out[..., 1])
    if bad.size:
        j, i = (int(x) for x in bad[0])
        raise tube.TubeError(f"the reference's {what}[{i + 1}] over slice {j + 1} [{hulls[j, i, 0]:g}, {hulls[j, i, 1]:g}] "
                             f"lies outside operating_range.{what}[{i + 1}] [{box[i, 0]:g}, {box[i, 1]:g}]")
    return out


def slice_boxes(reference, n, box, count, inverse=None, points=None, horizon=tube.HORIZON) -> Slices:
    """The tube cut into ``count`` equal slices of its window (`tube.window`), each a box of (q, q̇, u).

    Slice j's box of x (q, q̇, u) is the hull of the reference's x over the slice's times (`slice_times`),
    widened per side by what separates ``box[x]`` from the window's hull of x (box edge minus hull edge,
    never below 0: nothing new is stated), within ``box[x]``. u is the model's torque along the reference,
    ``inverse(q, qd, qdd)`` on (n, m) arrays (as `tube.operating_set` takes it); ``points`` (n, p) are
    the torques the box holds at the start beyond it (the holds at t = 0): they enter the window's hull
    and slice 0's, which also holds u = 0 where the box does (the first sample's u when the proxy starts
    at the plant, p0 = q0; a robot's import starts it holding the arm, u = ĝ(q0), one of its points),
    without widening the others. So every slice lies in the box, and the box is (where its margins are
    >= 0 and it is not clipped) the hull of the slices.

    Args:
        reference: The spec's [reference] (`tube.parameters`).
        n: The coordinates.
        box: {"q", "qd", "u"}: the spec's operating range, (n, 2) each (u may be None).
        count: The slices m, >= 1.
        inverse: u_ref(q, q̇, q̈), or None (no u boxes).
        points: (n, p) torques slice 0 holds besides u_ref, or None.
        horizon: The window when the reference is not periodic (`tube.window`).

    Returns:
        The `Slices`.

    Raises:
        TubeError: ``count`` is not a whole number in [1, MAX_SLICES], or a slice of the reference
            lies outside the box.
    """
    if isinstance(count, bool) or not isinstance(count, int | np.integer) or not 1 <= count <= MAX_SLICES:
        raise tube.TubeError(f"slices must be a whole number in [1, {MAX_SLICES}], got {count!r}")
    par = tube.parameters(reference, n)
    if not periodic(par):
        raise tube.TubeError("slices need a periodic reference (every coordinate a sine or a square wave of one period): "
                             "the slices repeat with it")
    window = float(tube.window(par, horizon))
    edges = np.linspace(0.0, window, int(count) + 1)
    t, starts = slice_times(par, edges)
    q, qd, qdd = tube.evaluate(par, t)
    out = {"q": q, "qd": qd}
    boxes = {key: np.asarray(box[key], float) for key in ("q", "qd")}
    found = {key: _widened(_per_slice(x, starts), _hull(x), boxes[key], key) for key, x in out.items()}
    u = None
    if inverse is not None and box.get("u") is not None:
        u_ref = np.asarray(inverse(q, qd, qdd), float)
        hulls = _per_slice(u_ref, starts)
        whole = _hull(u_ref)
        if points is not None:
            held = _hull(np.asarray(points, float).reshape(n, -1))
            whole = np.stack([np.minimum(whole[:, 0], held[:, 0]), np.maximum(whole[:, 1], held[:, 1])], axis=1)
            hulls[0] = np.stack([np.minimum(hulls[0, :, 0], held[:, 0]), np.maximum(hulls[0, :, 1], held[:, 1])], axis=1)
        u_box = np.asarray(box["u"], float)
        u = _widened(hulls, whole, u_box, "u")
        held = (u_box[:, 0] <= 0.0) & (0.0 <= u_box[:, 1])     # u = 0 at t = 0, where the box holds it
        u[0, :, 0] = np.where(held, np.minimum(u[0, :, 0], 0.0), u[0, :, 0])
        u[0, :, 1] = np.where(held, np.maximum(u[0, :, 1], 0.0), u[0, :, 1])
    return Slices(edges, window, found["q"], found["qd"], u)


def periodic(par):
    """Whether the reference of the parameters ``par`` (`tube.parameters`) repeats with one period:
    every coordinate a sine or a square wave of the same period (no gap)."""
    return len(set(par["period"].tolist())) == 1 and not np.any(par["shape"] == tube.SHAPES["gap"])


def _full(x, m):
    return np.broadcast_to(np.asarray(x, float), (m,))


def replay_inputs(**arrays):
    """The inputs of a chain's recording (`robots.recordings.inputs`) from named (n, m) arrays."""
    from ..robots import recordings

    return recordings.inputs(**{k: [np.asarray(x, float) for x in v] for k, v in arrays.items()})


def robot_inverse(model):
    """τ(q, q̇, q̈) = M(q)q̈ + C(q, q̇)q̇ + g(q) of the chain ``model`` on (n, m) arrays -> (n, m): its
    RNEA recording replayed on numpy arrays (the torque along a trajectory)."""
    from ..robots import recordings
    from ..robots.tape import NUMPY_OPS, replay

    def tau(q, qd, qdd):
        out = replay(recordings.inverse_dynamics(model), replay_inputs(q=q, qd=qd, qdd=qdd), NUMPY_OPS)
        return np.stack([_full(out[f"tau[{i}]"], np.shape(q)[1]) for i in range(model.n)])
    return tau


def robot_mass(model):
    """M(q) of the chain ``model`` on (n, m) arrays -> (m, n, n): its mass matrix recording replayed on numpy arrays."""
    from ..robots import recordings
    from ..robots.tape import NUMPY_OPS, replay

    def mass(q):
        n, m = model.n, np.shape(q)[1]
        names = [f"out->A[{a}]" for a in range(n * n)]
        out = replay(recordings.plant_dynamics(model), replay_inputs(q=q, qd=np.zeros_like(np.asarray(q, float))),
                     NUMPY_OPS, names)
        return np.stack([_full(out[name], m) for name in names], axis=-1).reshape(m, n, n)
    return mass


def switching_mass(spec):
    r"""$\hat M(q)$ on (n, m) arrays of a spec with ``[operating_range] switching`` (`robot_mass` of its model's
    chain; module docstring), or None without the entry."""
    if not getattr(spec, "switching", False):
        return None
    return robot_mass(spec.dynamics.robot_model)


def model_inverse(spec):
    r"""u_ref(q, q̇, q̈) of a spec's model on (n, m) arrays -> (n, m): for a robot its chain's RNEA
    (`robot_inverse`); for the expressions' forms $\hat B^{-1}(\ddot q - \hat f)$ point by point
    (manipulator form: $\hat M \ddot q + \hat c + \hat g$)."""
    from .robot_dynamics import Robot

    if isinstance(spec.dynamics, Robot):
        return robot_inverse(spec.dynamics.robot_model)

    def u_ref(q, qd, qdd):
        out = np.empty_like(np.asarray(qdd, float))
        for k in range(out.shape[1]):
            f_hat, B_hat = spec.model_numeric(q[:, k], qd[:, k])
            out[:, k] = np.linalg.solve(np.atleast_2d(B_hat), np.asarray(qdd[:, k], float) - np.ravel(f_hat))
        return out
    return u_ref


def start_points(spec):
    r"""(n, p): the torques the spec's u box holds at t = 0 besides u_ref: a robot's holds at q0, the
    model's $\hat g(q_0)$ and the plant's g(q0) (the PSMC starts holding the arm: `gain_rule.holding_proxy`);
    None for the expressions' forms."""
    from ..robots.dynamics import Data, gravity
    from .robot_dynamics import Robot

    if not isinstance(spec.dynamics, Robot):
        return None
    q0 = np.asarray(spec.initial.get("q0", np.zeros(spec.n)), float).reshape(spec.n)
    return np.stack([gravity(m, Data(m), q0) for m in (spec.dynamics.robot_model, spec.dynamics.robot)], axis=1)


def slices_of(spec) -> Slices | None:
    """The spec's `Slices` (``[operating_range] slices = N``; `slice_boxes` over its operating range with
    the model's u_ref and the start's holds), or None when the spec states none.

    Computed once per spec object and kept in its ``memo`` (`spec.PlantSpec.memo`): the reader's check, the
    proofs and the premise run of one ``psmc check`` share it (its arrays read-only). A failure is not kept.

    Raises:
        TubeError: The reference is not periodic, or a slice of it lies outside the range.
    """
    count = getattr(spec, "slices", None)
    if count is None:
        return None
    memo = getattr(spec, "memo", None)
    if memo is not None and "slices" in memo:
        return memo["slices"]
    box = {key: spec.ranges[key] for key in ("q", "qd")} | {"u": spec.ranges.get("u")}
    inverse = model_inverse(spec) if box["u"] is not None else None
    found = slice_boxes(spec.reference, spec.n, box, count, inverse, start_points(spec))
    if memo is not None:
        for boxes in (found.edges, found.q, found.qd, found.u):
            if boxes is not None:
                boxes.flags.writeable = False          # shared by every caller: none may change it in place
        memo["slices"] = found
    return found
