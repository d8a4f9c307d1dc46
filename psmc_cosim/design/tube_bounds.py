r"""What the import's gain rule needs on the reference's tube (`plants.tube`), for a robot: the
dynamics on many states at once, the stated uncertainty of the plant, and the reaching need W.

- Batched dynamics: the chain's recordings (`recordings`) replayed on numpy arrays
  (`tape.NUMPY_OPS`): M, h = C·q̇ + g, ∂h/∂q̇ and τ = RNEA(q, q̇, q̈) on (n, m) states.
- `Uncertainty`: every moving body's mass and rotational inertia within ±``mass`` (relative) of
  the plant's, and a payload of 0 to ``payload`` kg on the last body (its inertia scaled alike,
  as ``--model-set`` scales a link's). `plant_set` samples that set: the nominal plant, all
  bodies low, all high with the payload, and SET_SAMPLES random vertices (seed 0).
- `reaching_need`: W_i = sup |((C2 + J2)·d)_i| over the sampled states of the tube, the plants of
  the set and the u box U = c ± r: with A = C2 + J2 = diag(c2) −
  M̂⁻¹(∂ĥ/∂q̇ + diag(D)) (independent of u) and d = a + G·u, a = −M⁻¹h + M̂⁻¹ĥ, G = M⁻¹ − M̂⁻¹,
  sup over U of |w_i| is |(A(a + G·c))_i| + Σ_j |(A·G)_ij|·r_j exactly. Over the states and the
  plants it is a sample (a lower estimate of the supremum), which the rule's factor covers.
- `chatter_coupling`: the need of the switching's own torque step $\hat M z$, $\lvert z_j \rvert \le h k_j$, at most
  $h (X k)_i$ with $X_{ij} = \max \lvert (A (M^{-1} \hat M - I))_{ij} \rvert$ (`gain_rule`; `spec_writer.settle`).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import PsmcError
from ..plants import tube
from ..plants.slices import robot_inverse, slice_boxes, slice_times
from ..verdicts.robot_uncertainty import RANGES
from ..robots import recordings
from ..robots.model import Body
from ..robots.tape import NUMPY_OPS, replay

SET_SAMPLES = 6      # random vertices of the uncertainty set besides the nominal and the two uniform ones
STATE_SAMPLES = 400  # random states of the tube's box besides the reference's own and the box's centre
SLICE_STATE_SAMPLES = 48  # random states of each slice's box besides the reference's own there and the box's centre
UNCERTAINTY_FORM = "--uncertainty mass=FRACTION,payload=KG (each optional; mass in [0, 1), payload >= 0)"


class UncertaintyError(PsmcError):
    """A bad --uncertainty."""


@dataclass(frozen=True)
class Uncertainty(tube.KeyedText):
    """Each body's mass and inertia within ±mass (relative); a payload of 0 to ``payload`` kg."""
    mass: float = 0.1
    payload: float = 0.0


def parse_uncertainty(text, flag="--uncertainty"):
    """"mass=0.1,payload=2" -> Uncertainty; UncertaintyError naming ``flag``, the allowed range
    and the form (`tube.parse_keyed`)."""
    return Uncertainty(**tube.parse_keyed(text, flag, RANGES, UNCERTAINTY_FORM, UncertaintyError))


def _inputs(**arrays):
    return recordings.inputs(**{k: [np.asarray(x, float) for x in v] for k, v in arrays.items()})


def _full(x, m):
    return np.broadcast_to(np.asarray(x, float), (m,))


def mass_and_bias(model, q, qd):
    """M (m, n, n) and h (m, n) at the states (q, q̇), each (n, m)."""
    n, m = model.n, np.shape(q)[1]
    out = replay(recordings.plant_dynamics(model), _inputs(q=q, qd=qd), NUMPY_OPS)
    M = np.stack([np.stack([_full(out[f"out->A[{i * n + k}]"], m) for k in range(n)], -1) for i in range(n)], -2)
    return M, -np.stack([_full(out[f"out->f[{i}]"], m) for i in range(n)], -1)


def model_terms(model, q, qd):
    """M̂ (m, n, n), ĥ (m, n) and ∂ĥ/∂q̇ (m, n, n) ([.., i, j] = ∂ĥ_i/∂q̇_j) at the states (n, m)."""
    n, m = model.n, np.shape(q)[1]
    names = [f"out->A[{a}]" for a in range(n * n)] + [f"out->f[{i}]" for i in range(n)] + \
            [f"out->df_dx2[{a}]" for a in range(n * n)]
    out = replay(recordings.plant_model(model), _inputs(x1=q, x2=qd), NUMPY_OPS, names)

    def square(key, sign=1.0):
        return sign * np.stack([np.stack([_full(out[f"out->{key}[{i * n + k}]"], m) for k in range(n)], -1)
                                for i in range(n)], -2)
    return square("A"), -np.stack([_full(out[f"out->f[{i}]"], m) for i in range(n)], -1), square("df_dx2", -1.0)


def inverse(model):
    """τ(q, q̇, q̈) on (n, m) arrays -> (n, m): the torque along a trajectory (`plants.slices.robot_inverse`)."""
    return robot_inverse(model)


def scaled(model, factors, payload=0.0):
    """The chain with body i's mass and inertia times ``factors[i]``, and ``payload`` kg more on
    the last body (its inertia scaled alike)."""
    joints = []
    for i, (joint, s) in enumerate(zip(model.joints, factors)):
        body = joint.body
        if body.mass == 0.0:
            joints.append(joint)
            continue
        mass = body.mass * s + (payload if i == model.n - 1 else 0.0)
        joints.append(replace(joint, body=Body(mass, body.com, body.inertia * (mass / body.mass))))
    return replace(model, joints=tuple(joints))


def plant_set(model, uncertainty, samples=SET_SAMPLES, seed=0):
    """The plants the rule bounds d over (module docstring): [Model, ...], the nominal first."""
    lo, hi, n = 1.0 - uncertainty.mass, 1.0 + uncertainty.mass, model.n
    if uncertainty.mass == 0 and uncertainty.payload == 0:
        return [model]
    out = [model, scaled(model, [lo] * n), scaled(model, [hi] * n, uncertainty.payload)]
    rng = np.random.default_rng(seed)
    for _ in range(samples):
        out.append(scaled(model, np.where(rng.random(n) < 0.5, lo, hi), uncertainty.payload * rng.integers(0, 2)))
    return out


def tube_states(box_q, box_qd, trajectory=(), samples=STATE_SAMPLES, seed=0):
    """(q, q̇), each (n, m): the box's centre, ``samples`` uniform random states of the box
    [box_q] x [box_qd] (each (n, 2)) and the states ``trajectory`` ((q_d, q̇_d), each (n, k))."""
    box = np.vstack([np.asarray(box_q, float), np.asarray(box_qd, float)])
    rng = np.random.default_rng(seed)
    pts = [box.mean(axis=1, keepdims=True), box[:, :1] + (box[:, 1:] - box[:, :1]) * rng.random((box.shape[0], samples))]
    if len(trajectory):
        pts.append(np.vstack(trajectory))
    states = np.hstack(pts)
    n = box.shape[0] // 2
    return states[:n], states[n:]


def loop_terms(estimate, q, qd, c2, D):
    r"""$A = C_2 + J_2$ (m, n, n), $\hat f$ (m, n) and $\hat M$ (m, n, n) at the states (q, q̇) (n, m),
    for the gains c2, D (module docstring)."""
    M_hat, h_hat, dh_dqd = model_terms(estimate, q, qd)
    A = np.diag(np.asarray(c2, float)) - np.linalg.solve(M_hat, dh_dqd + np.diag(np.asarray(D, float)))
    f_hat = -np.linalg.solve(M_hat, h_hat[..., None])[..., 0]
    return A, f_hat, M_hat


def reaching_need(estimate, plants, q, qd, u_box, c2, D):
    """W (n,): sup |((C2 + J2)·d)_i| over the states (q, q̇) (n, m), the ``plants`` and the u box
    ``u_box`` (n, 2), or one u box per state (m, n, 2) (the state's slice's), for the gains c2, D
    (module docstring)."""
    A, f_hat, M_hat = loop_terms(estimate, q, qd, c2, D)
    B_hat = np.linalg.inv(M_hat)
    u_box = np.asarray(u_box, float)
    c, r = u_box.mean(axis=-1), 0.5 * (u_box[..., 1] - u_box[..., 0])
    need = np.zeros(estimate.n)
    for plant in plants:
        M, h = mass_and_bias(plant, q, qd)
        B = np.linalg.inv(M)
        a = -np.einsum("mij,mj->mi", B, h) - f_hat
        AG = A @ (B - B_hat)
        if u_box.ndim == 2:
            w = np.abs(np.einsum("mij,mj->mi", A, a) + AG @ c) + np.abs(AG) @ r
        else:   # one u box per state
            w = np.abs(np.einsum("mij,mj->mi", A, a) + np.einsum("mij,mj->mi", AG, c)) + np.einsum("mij,mj->mi", np.abs(AG), r)
        need = np.maximum(need, w.max(axis=0))
    return need


def chatter_coupling(estimate, plants, q, qd, c2, D):
    r"""$X_{ij} = \max \lvert (A (M^{-1} \hat M - I))_{ij} \rvert$ (n, n) over the states (q, q̇) (n, m) and the
    ``plants``: the reaching need of the switching's own torque.

    The switching moves the torque by $\hat M z$ with $\lvert z_j \rvert \le h k_j$ (`gain_rule.swing`), and
    its model error $G \hat M z = (M^{-1} - \hat M^{-1}) \hat M z = (M^{-1} \hat M - I) z$ enters
    $w = A d$, so it needs at most $h (X k)_i$ on joint i: small where $M^{-1} \hat M \approx I$, whereas
    a box of $\pm h \sum_j \lvert \hat M_{ij} \rvert k_j$ per joint, multiplied by $\lvert A G \rvert$, loses
    that the step is $\hat M$ times a vector."""
    A, _, M_hat = loop_terms(estimate, q, qd, c2, D)
    out = np.zeros((estimate.n, estimate.n))
    for plant in plants:
        M, _ = mass_and_bias(plant, q, qd)
        E = np.linalg.solve(M, M_hat) - np.eye(estimate.n)
        out = np.maximum(out, np.abs(A @ E).max(axis=0))
    return out


def sampled_need(inputs, u_box, c2, D):
    """`reaching_need` on the tube's sampled states ``inputs.states`` over ``inputs.plants``: the
    gain rule's default need (a lower estimate of the supremum; `spec_writer.TubeInputs`). With
    ``inputs.slicing`` (`Slicing`) each state's u box is its slice's box of ``u_box`` (`Slicing.boxes`):
    the need is the largest over the slices."""
    slicing = getattr(inputs, "slicing", None)
    if slicing is not None:
        u_box = slicing.boxes(u_box).u[slicing.index]
    return reaching_need(inputs.estimate, inputs.plants, *inputs.states, u_box, c2, D)


@dataclass(frozen=True)
class Slicing:
    """How the import cuts its tube (`plants.slices`): ``count`` slices of the ``reference``'s window, u_ref
    from ``inverse``, slice 0 holding ``points`` (n, p) (the model's and the nominal plant's holds at q0, as
    `plants.slices.slices_of` reads them back from the spec), the tube's q and q̇ boxes; ``index`` (m,) the
    slice of each sampled state (`slice_states`)."""
    count: int
    reference: dict
    inverse: object
    points: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    index: np.ndarray = None

    def boxes(self, u_box=None):
        """The `plants.slices.Slices` of the tube with the u box ``u_box`` (n, 2) (None: no u boxes)."""
        box = {"q": self.q, "qd": self.qd, "u": None if u_box is None else np.asarray(u_box, float)}
        return slice_boxes(self.reference, len(self.q), box, self.count, self.inverse, self.points)


def slice_states(slicing, samples=SLICE_STATE_SAMPLES, seed=0):
    """(q, q̇), each (n, m), and the slice of each state (m,): per slice its box's centre, ``samples``
    uniform random states of its q and q̇ boxes, and the reference's own states at the slice's times
    (`plants.slices.slice_times`)."""
    found = slicing.boxes()
    par = tube.parameters(slicing.reference, len(slicing.q))
    t, starts = slice_times(par, found.edges)
    q_d, qd_d, _ = tube.evaluate(par, t)
    ends = [*starts[1:], len(t)]
    rng = np.random.default_rng(seed)
    parts, index = [], []
    for j in range(found.count):
        box = np.vstack([found.q[j], found.qd[j]])
        pts = np.hstack([box.mean(axis=1, keepdims=True), box[:, :1] + (box[:, 1:] - box[:, :1]) * rng.random((box.shape[0], samples)),
                         np.vstack([q_d[:, starts[j]:ends[j]], qd_d[:, starts[j]:ends[j]]])])
        parts.append(pts)
        index.append(np.full(pts.shape[1], j))
    states, n = np.hstack(parts), len(slicing.q)
    return (states[:n], states[n:]), np.concatenate(index)


def sampled_coupling(inputs, c2, D):
    """`chatter_coupling` on the tube's sampled states ``inputs.states`` over ``inputs.plants``."""
    return chatter_coupling(inputs.estimate, inputs.plants, *inputs.states, c2, D)


def torque_spread(estimate, plants, q, qd, qdd):
    """max over the plants and the states of |τ_plant − τ̂| per joint (n,): the torque the plant
    needs along (q, q̇, q̈) beyond what the model says."""
    tau_hat = inverse(estimate)(q, qd, qdd)
    return np.max([np.max(np.abs(inverse(p)(q, qd, qdd) - tau_hat), axis=1) for p in plants], axis=0)
