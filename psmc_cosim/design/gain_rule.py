r"""The default gains of a robot's plant spec (``psmc plant import``, `spec_writer`): the rule.

Per joint, for the sample time h (every analytic condition holds by construction,
and the premise run of `psmc check` verifies the rest). Two bandwidth scales, $\sigma$ for the error
dynamics and $\gamma$ for the PD coupling (each 1, 1/2, 1/4, …; `BANDWIDTHS` is the order tried):

- error dynamics $\ddot e + c_2 \dot e + c_1 e = 0$ critically damped at
  $\omega_n = \sigma \min(50\ \mathrm{rad/s}, 0.05/h)$: $c_1 = \omega_n^2$, $c_2 = 2 \omega_n$ (both $> 0$, so M of (11)
  is Hurwitz; $\omega_n h \le 0.05$);
- PD coupling: a critically damped spring-damper at $\omega_c = \gamma \sigma \min(100\ \mathrm{rad/s}, 0.1/h)$ on the
  joint's smallest effective inertia $m_i = \min_q 1/(\hat M(q)^{-1})_{ii}$ over the q range (sampled):
  $D = 2 m_i \omega_c$, $P = m_i \omega_c^2$, so $D/P = 2/\omega_c \ge 20 h$ (the sampling condition $h \le D/P$);
- the proxy starts holding the arm against the model's gravity: $p_0 = q_0 + \hat g(q_0)/P$ (`holding_proxy`);
- $\lambda = 0.5/h$ ($\lvert s \rvert$ halves per sample), $m_p = 1$;
- k from the reaching need on the operating set, the reference's tube (`plants.tube`):
  $k_i = K_{\mathrm{MARGIN}} W_i$ with $W_i = \sup \lvert ((C_2 + J_2) d)_i \rvert$ (`switching_gains`; the need W is a
  parameter: `spec_writer.TubeInputs.reaching`, by default `tube_bounds.sampled_need`; by default the import's
  proved pass, `proved_gains`, then raises $k_i$ to $K_{\mathrm{MARGIN}} \max(\text{proved } W_i, \text{sampled } W_i)$
  where the proof bounds $W_i$ within its budget, and ``--sampled-k`` skips it), d the model's error for every
  plant of the stated uncertainty set (each body's mass and inertia $\pm 10\,\%$ by default, a payload;
  `tube_bounds.Uncertainty`), so $k > 0$ even for an exact model. The sampled supremum is over STATE_SAMPLES
  random states of the tube, the reference's own and the centre, and exact over the u box (d is affine in u);
  K_MARGIN covers the sampling. The import cuts the tube in `spec_writer.SLICES` time slices (`plants.slices`):
  then W is the largest over the slices of the need on each slice's states (SLICE_STATE_SAMPLES random ones of
  its box, the reference's own there and the centre) with that slice's u box (`tube_bounds.sampled_need`);
- the price of k is the torque's chatter. Per sample the switching terms of $f_{SMC}$ move $\dot p$ by
  $-h D^{-1} \hat M (k \circ \operatorname{sgn} s + \lambda \circ s)$, so $u = P(p - q) + D(\dot p - \dot q)$ by
  $-h \hat M (k \circ \operatorname{sgn} s + \lambda \circ s)$: the proxy does not filter it. The switching part alone
  moves u by at most $\Delta_i = h \max_q \sum_j \lvert \hat M_{ij}(q) \rvert k_j$ per
  sample (`swing`): the first sample's step from the start's hold is about $\Delta$ (measured on the
  held-out two-joint arm at 1 ms: $0.97 \Delta$ at $t = h$). In the sampled sliding regime $\operatorname{sgn} s$
  alternates and $\lvert s \rvert \le k h$ (Concepts: the bound B), so u zigzags about its smooth part with
  the amplitude $a = (1 + \lambda h)/2 \cdot \Delta$ (`chatter`; $0.75 \Delta$ here). Measured on the UR5 at
  $h = 1$ ms (k up to $1.9 \cdot 10^4$): $\max \lvert u - u_{k=1} \rvert = 0.60$–$0.73\,\Delta$ on every joint
  ($u_{k=1}$ the same run's torque with $k = 1$), the tracking identical; so the chatter costs nothing as long
  as the torque stays off the effort limits, where the plant clips it and $J_4$ of the clipped joint vanishes
  (measured: $4.4\times$ the error);
- the chatter's own need. The switching moves u by $\hat M z$ with $\lvert z_j \rvert \le h k_j$, and its part
  of d is $(M^{-1} - \hat M^{-1}) \hat M z = (M^{-1} \hat M - I) z$, so it adds at most $h (X k)_i$ to $W_i$,
  $X_{ij} = \max \lvert ((C_2 + J_2)(M^{-1} \hat M - I))_{ij} \rvert$ over the tube's states and the plant set
  (`tube_bounds.chatter_coupling`). k is the fixed point of $k = K_{\mathrm{MARGIN}} (W^{\mathrm{smooth}} + h X k)$,
  $W^{\mathrm{smooth}}$ the need on the u box without $\Delta$ (`spec_writer.settle`); a pair $(\sigma, \gamma)$ where it does
  not settle (the spectral radius of $K_{\mathrm{MARGIN}} h X$ is not below 1) is refused. The spec states that
  set: ``[operating_range] switching = true`` (`spec_writer.SWITCHING`, `plants.slices`), the written u box the
  smooth one (`spec_writer.written_step`) and the input set each slice's box $+ \hat M(q) Z$,
  $Z = \{\lvert z_j \rvert \le h k_j\}$, which ``psmc check`` proves reaching over (`verdicts.switching_set`) and
  the premise run checks sample by sample. So the box floor (`proved_gains.box_floor`) is the settled k's own
  need, $K_{\mathrm{MARGIN}} (W^{\mathrm{smooth}} + h X k)$. The earlier rule wrote the step into the u box,
  $\pm \Delta$ per joint, and took W over that box: that treats the step as any vector of $\pm \Delta$ and loses
  that it is $\hat M$ times a vector. Measured on the Panda at 1 ms, it multiplied W by 3 in one round and never
  settled at $\sigma = 1$, and since ``psmc check`` took W over the written box, the floor of 1.25 times the need
  there left the effort limits: the rule fell to $\sigma = \gamma = 1/4$ and tracked $19.8\times$ worse than
  $\sigma = 1$, $k = 1$. A pair whose need does not settle (`proved_gains.proof_box`, without the entry: the
  double pendulum at 1 ms with $1.2\times$ link masses grew W $3\times$ a round) is skipped, and when no pair
  settles the import says so (`proved_gains.UNCOVERED`);
- the bandwidth is the first $(\sigma, \gamma)$ of BANDWIDTHS whose settled torque tube, the model's torque
  along the reference and the start's holds $\pm$ (the uncertain plants' extra torque $+\ a$), and the
  first step $\hat g(q_0) \pm \Delta$ lie within the effort limits (`spec_writer.torque_fits`; the last pair
  otherwise). $\gamma$ shrinks before $\sigma$: W, k and $\Delta$ grow with $\lvert C_2 + J_2 \rvert$, whose $-\hat M^{-1} D$ part is
  $\approx 2 \omega_c$ on the diagonal, while the tracking error follows $\omega_n$ ($e \approx d/\omega_n^2$) and
  hardly $\omega_c$ (measured, UR5 at 1 ms, $k = 1$: $1.3 \cdot 10^{-3}$ rad at $\omega_c = 100$ rad/s,
  $2.2 \cdot 10^{-3}$ at 30 rad/s, and $23\times$ at $\sigma = 1/4$). $\gamma$ stops at COUPLING_MIN ($\omega_c = \omega_n/2$):
  below $\omega_c \approx \omega_n$ the diagonal of $C_2 + J_2$ grows again with $c_2$, and so does W.

`spec_writer.choose_gains` applies the rule to a spec's data. The bandwidths (50 and 100 rad/s)
are the reference's needs (sines of period 2 s), not the step's: a finer step keeps them and buys a smaller chatter.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..errors import PsmcError
from ..robots.dynamics import Data, crba, gravity

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from ..robots.model import Model

# the rule's constants (module docstring): ωn = σ·min(WN_MAX, WN_H/h), ωc = γ·σ·min(WC_MAX, WC_H/h),
# λ = LAMBDA_H/h, k = K_MARGIN·(the reaching need) or K
WN_MAX, WN_H, WC_MAX, WC_H, LAMBDA_H, K, K_MARGIN = 50.0, 0.05, 100.0, 0.1, 0.5, 1.0, 1.25
SCALES = tuple(2.0 ** -i for i in range(9))    # the bandwidth scales σ tried, widest first
r"""The bandwidth scales $\sigma = 1, 1/2, \dots, 2^{-8}$ the rule tries, widest first."""
COUPLING_MIN = 0.25    # the smallest coupling scale γ: ωc = ωn/2
COUPLINGS = tuple(2.0 ** -i for i in range(3))
BANDWIDTHS = tuple((s, g) for s in SCALES for g in COUPLINGS if g >= COUPLING_MIN)
r"""The (σ, γ) pairs the rule tries in order: for each σ (widest first) γ = 1, 1/2, 1/4."""


class GainRuleError(PsmcError):
    """A sample time the rule cannot design gains for."""


def mass_samples(model: Model, q_ranges: ArrayLike, samples: int = 64, seed: int = 0) -> np.ndarray:
    """M(q) at the points the rule takes its extrema over: the range's centre and uniform random points.

    Args:
        model: The robot's model.
        q_ranges: The joints' (low, high) rows of operating_range.q, (n, 2).
        samples: The random points' number.
        seed: Their random seed.

    Returns:
        The mass matrices, (samples + 1, n, n), the centre's first.
    """
    data, rng = Data(model), np.random.default_rng(seed)
    lo, hi = np.array(q_ranges).T
    points = [0.5 * (lo + hi)] + list(rng.uniform(lo, hi, (samples, model.n)))
    return np.array([crba(model, data, q) for q in points])


def effective_inertias(model: Model, q_ranges: ArrayLike) -> np.ndarray:
    r"""$m_i = \min_q 1/(M(q)^{-1})_{ii}$ over the sampled q (`mass_samples`).

    The inertia joint i sees when the others move freely.

    Args:
        model: The robot's model.
        q_ranges: The joints' (low, high) rows of operating_range.q, (n, 2).

    Returns:
        The inertias m, (n,).
    """
    return np.min([1.0 / np.diag(np.linalg.inv(M)) for M in mass_samples(model, q_ranges)], axis=0)


def gains(model: Model, q_ranges: ArrayLike, step: float, scale: float = 1.0, coupling: float = 1.0) -> dict[str, list[float]]:
    r"""The default controller gains per joint, with $k = K$ (module docstring; `switching_gains` gives k).

    Args:
        model: The robot's model.
        q_ranges: The joints' (low, high) rows of operating_range.q, (n, 2).
        step: The sample time h [s], $> 0$.
        scale: The bandwidth scale $\sigma$.
        coupling: The coupling scale $\gamma$.

    Returns:
        {"P", "D", "c1", "c2", "lambda", "k", "m_p": one value per joint}.

    Raises:
        GainRuleError: ``step`` is not a finite number $> 0$.
    """
    if not (isinstance(step, int | float) and math.isfinite(step) and step > 0):
        raise GainRuleError(f"the sample time h must be a finite number > 0, got {step!r}")
    wn, wc = scale * min(WN_MAX, WN_H / step), coupling * scale * min(WC_MAX, WC_H / step)
    m = effective_inertias(model, q_ranges)
    n = model.n
    return {"P": list(m * wc ** 2), "D": list(2.0 * m * wc), "c1": [wn ** 2] * n, "c2": [2.0 * wn] * n,
            "lambda": [LAMBDA_H / step] * n, "k": [K] * n, "m_p": [1.0] * n}


def switching_gains(need: ArrayLike) -> list[float]:
    r"""$k_i = K_{\mathrm{MARGIN}} W_i$ from the reaching need W; K where $W_i = 0$ (an exact model, no uncertainty).

    Args:
        need: The reaching need W, (n,) (sampled or proved on the tube: `spec_writer.TubeInputs.reaching`).

    Returns:
        k, one per joint.
    """
    return [K_MARGIN * float(w) if w > 0 else K for w in need]


def swing(model: Model, q_ranges: ArrayLike, k: ArrayLike, step: float) -> np.ndarray:
    r"""$\Delta_i = h \max_q \sum_j \lvert \hat M_{ij}(q) \rvert k_j$ per joint (q as in `mass_samples`): the most
    one sample's switching term $h \hat M (k \circ \operatorname{sgn} s)$ moves the torque (module docstring).

    Args:
        model: The robot's model.
        q_ranges: The joints' (low, high) rows of operating_range.q, (n, 2).
        k: The switching gains, (n,).
        step: The sample time h [s].

    Returns:
        $\Delta$, (n,).
    """
    return step * np.max(np.abs(mass_samples(model, q_ranges)) @ np.asarray(k, float), axis=0)


def chatter(model: Model, q_ranges: ArrayLike, k: ArrayLike, step: float, lam: ArrayLike | None = None) -> np.ndarray:
    r"""The torque's chatter amplitude after reaching per joint: $a = (1 + \lambda h)/2 \cdot \Delta$ (`swing`).

    The module docstring says why.

    Args:
        model: The robot's model.
        q_ranges: The joints' (low, high) rows of operating_range.q, (n, 2).
        k: The switching gains, (n,).
        step: The sample time h [s].
        lam: $\lambda$, a scalar or (n,) (None: LAMBDA_H/h).

    Returns:
        The amplitudes a, (n,).
    """
    lam_h = LAMBDA_H if lam is None else np.asarray(lam, float) * step
    return 0.5 * (1.0 + lam_h) * swing(model, q_ranges, k, step)


def holding_proxy(model: Model, q0: ArrayLike, P: ArrayLike) -> list[float]:
    r"""$p_0 = q_0 + \hat g(q_0)/P$ per joint: the proxy starts where the PD coupling holds the arm.

    With $u = P(p - q)$ against the model's gravity, at $t = 0$ $\hat f_1 = \hat M^{-1}(u - \hat g) = 0$ (without it the
    first samples see $\hat f_1 = -\hat M^{-1} \hat g$, s of order $\lvert \hat g \rvert / \hat M$, and the actuators saturate).

    Args:
        model: The robot's model.
        q0: The start's joint positions, (n,).
        P: The PD coupling's stiffness, (n,).

    Returns:
        p0, one per joint.
    """
    q0 = np.asarray(q0, dtype=float)
    return list(q0 + gravity(model, Data(model), q0) / np.asarray(P, dtype=float))
