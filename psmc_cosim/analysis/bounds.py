r"""Bounds on the sliding variable $s$: the paper's eq. (16), the continuous-time bound,
and the sampled-data bound this toolkit derives (shown in the report).

With the working surface $e_3 = \hat{f}_1 - \ddot{q}_d$ and the law (12), in continuous time

$$\dot{s} = -k\,\mathrm{sgn}(s) - \lambda s + g d, \qquad g = c_2 + \frac{\partial \hat{f}_1}{\partial x_2},
\quad d = \ddot{q} - \hat{f}_1,$$

so $s$ reaches 0 where $k > |g|\,|d|$ (bound $\max(0, |g| \sup|d| - k) / \lambda$ otherwise).

Sampled at $h$ with $u$, $f_{smc}$ and the proxy acceleration held over a step, integrating
$\dot{s}$ over $[t_k, t_k + h)$ gives exactly

$$s_{k+1} = (1 - \lambda h)\, s_k - k h\, \mathrm{sgn}(s_k) + w_k,$$

where $w_k$ collects the disturbance over the step, $\int g d\, dt$, and what drifts within
the step because $f_{smc}$ and $u$ are held: the terms of $K$ through the proxy,
$P \hat{b}\, \dot{x}_4$, the coupling force the plant does not see, $g \hat{b}\,(u_k - f_{PD}(t))$,
and the terms through the plant acceleration. With $\hat{b} = \sup |\hat{b}(q, \dot{q})|$ over the run
($1/\hat{m}$ for the underwater vehicle), to first order in $h$,

$$|w_k| \le W = h \sup|g d| + \frac{h^2}{2} \left[ (P \hat{b} + |g| D \hat{b}) \sup|\dot{x}_4|
+ |g| P \hat{b} \sup|x_4 - x_2| + (c_1 + P \hat{b}) \sup|\ddot{q}| \right],$$

with $\sup|\dot{x}_4| \approx k / (\hat{b} D)$ when $k$ dominates, so
$W \approx h |g| \sup|d| + \frac{k h^2}{2} \left(\frac{P}{D} + |g|\right)$.

Lemma: the band $|s| \le B = \max\left(k h + W, \frac{W - k h}{\lambda h}\right)$ is invariant, and
outside it $|s|$ shrinks by at least $k h - W$ per step when $W < k h$. (For $|s_k| \le k h$,
$|(1 - \lambda h) s_k - k h\, \mathrm{sgn}\, s_k| \le k h$; for $k h < |s_k| \le B$ it is
$(1 - \lambda h)|s_k| - k h \le B - W$ when $W - k h \le \lambda h B$.)
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

# The derivation above, for the report: paragraphs with their formulas as $LaTeX$ ($$...$$: on a line of its own).
DERIVATION = (
    r"With the working surface $e_3 = \hat{f}_1 - \ddot{q}_d$ and the law (12), in continuous time",
    r"$$\dot{s} = -k\,\mathrm{sgn}(s) - \lambda s + g d, \qquad g = c_2 + \frac{\partial \hat{f}_1}{\partial x_2}, "
    r"\quad d = \ddot{q} - \hat{f}_1,$$",
    r"so $s$ reaches 0 where $k > |g|\,|d|$ (bound $\max(0, |g| \sup|d| - k) / \lambda$ otherwise).",
    r"Sampled at $h$ with $u$, $f_{smc}$ and the proxy acceleration held over a step, integrating $\dot{s}$ over "
    r"$[t_k, t_k + h)$ gives exactly",
    r"$$s_{k+1} = (1 - \lambda h)\, s_k - k h\, \mathrm{sgn}(s_k) + w_k,$$",
    r"where $w_k$ collects the disturbance over the step, $\int g d\, dt$, and what drifts within the step because "
    r"$f_{smc}$ and $u$ are held: the terms of $K$ through the proxy, $P \hat{b}\, \dot{x}_4$, the coupling force the "
    r"plant does not see, $g \hat{b}\,(u_k - f_{PD}(t))$, and the terms through the plant acceleration. With "
    r"$\hat{b} = \sup |\hat{b}(q, \dot{q})|$ over the run ($1/\hat{m}$ for the underwater vehicle), to first order in $h$,",
    r"$$|w_k| \le W = h \sup|g d| + \frac{h^2}{2} \left[ (P \hat{b} + |g| D \hat{b}) \sup|\dot{x}_4| "
    r"+ |g| P \hat{b} \sup|x_4 - x_2| + (c_1 + P \hat{b}) \sup|\ddot{q}| \right],$$",
    r"with $\sup|\dot{x}_4| \approx k / (\hat{b} D)$ when $k$ dominates, so "
    r"$W \approx h |g| \sup|d| + \frac{k h^2}{2} \left(\frac{P}{D} + |g|\right)$.",
    r"Lemma: the band $|s| \le B = \max\left(k h + W, \frac{W - k h}{\lambda h}\right)$ is invariant, and outside it "
    r"$|s|$ shrinks by at least $k h - W$ per step when $W < k h$. (For $|s_k| \le k h$, "
    r"$|(1 - \lambda h) s_k - k h\, \mathrm{sgn}\, s_k| \le k h$; for $k h < |s_k| \le B$ it is "
    r"$(1 - \lambda h)|s_k| - k h \le B - W$ when $W - k h \le \lambda h B$.)",
)


def literal_bound_16(dfhat1_dx2: float, dmax: float, k: float) -> float:
    r"""The right-hand side of the paper's (16), $\frac{\partial \hat{f}_1}{\partial x_2} \lVert D \rVert - k$, taken as printed.

    Args:
        dfhat1_dx2: $\partial \hat f_1 / \partial x_2$ of the controller's model.
        dmax: $\sup \lvert d \rvert$, the bound on the lumped disturbance.
        k: The switching gain.

    Returns:
        ``dfhat1_dx2 * dmax - k`` (negative whenever $k$ dominates: the bound as printed is no bound).
    """
    return float(dfhat1_dx2 * dmax - k)


def continuous_bound(g_max: float, dmax: float, k: float, lam: float) -> float:
    r"""Ultimate bound on $\lvert s \rvert$ in continuous time: $\max(0, \lvert g \rvert \sup \lvert d \rvert - k) / \lambda$.

    Args:
        g_max: $\sup \lvert g \rvert$, $g = c_2 + \partial \hat f_1 / \partial x_2$.
        dmax: $\sup \lvert d \rvert$.
        k: The switching gain.
        lam: $\lambda$, the linear term of the reaching law.

    Returns:
        The bound: 0 when $k > \lvert g \rvert \sup \lvert d \rvert$ ($s$ reaches 0), inf when it does not and $\lambda \le 0$.
    """
    excess = max(0.0, g_max * dmax - k)
    if excess == 0.0:
        return 0.0
    return math.inf if lam <= 0 else excess / lam


def step_perturbation(h: float, sup_gd: float, g_max: float, P: float, D: float, c1: float, b_hat: float,
                      sup_proxy_acc: float, sup_slip: float, sup_qdd: float) -> float:
    r"""$W$: first-order bound on $\lvert w_k \rvert$ per step (see the module docstring).

    Args:
        h: The sample time (s).
        sup_gd: $\sup \lvert g d \rvert$ over the run.
        g_max: $\sup \lvert g \rvert$.
        P: The PD coupling's stiffness.
        D: The PD coupling's damping.
        c1: The surface's $c_1$.
        b_hat: $\sup \lvert \hat b \rvert$ over the run ($1/\hat m$ for a constant-mass plant).
        sup_proxy_acc: $\sup \lvert \dot x_4 \rvert$, the proxy's acceleration.
        sup_slip: $\sup \lvert x_4 - x_2 \rvert$, the proxy's velocity relative to the plant's.
        sup_qdd: $\sup \lvert \ddot q \rvert$.

    Returns:
        $W$, in the units of $s$.
    """
    return h * sup_gd + 0.5 * h * h * ((P * b_hat + g_max * D * b_hat) * sup_proxy_acc
                                       + g_max * (P * b_hat) * sup_slip + (c1 + P * b_hat) * sup_qdd)


def coupled_step_perturbation(h: float, i: int, sup_gd: float, g_max: float, c1: float, b_abs: ArrayLike,
                              P: ArrayLike, D: ArrayLike, sup_proxy_acc: ArrayLike, sup_slip: ArrayLike,
                              sup_qdd: ArrayLike) -> float:
    r"""$W_i$ of coordinate $i$ of $n$: `step_perturbation` with the joints' couplings.

    For $n$ coordinates the drift terms of the module docstring are vectors: $J_3 \dot x_4 = \hat B P \dot x_4$,
    the coupling force $A \hat B\,(u_k - f_{PD}(t))$ with $A = C_2 + J_2$, and $\hat B P \ddot q$. With
    $\bar B_{ij} = \sup \lvert \hat B_{ij} \rvert$ and $\bar g_i = \sup \sum_j \lvert A_{ij} \rvert$ (the Monitor's sup_g),

    $$W_i = h \sup\lvert (A d)_i \rvert + \frac{h^2}{2} \Big[ \sum_j \bar B_{ij} P_j \sup\lvert \dot x_{4,j} \rvert
    + \bar g_i \max_l \sum_j \bar B_{lj} \big( D_j \sup\lvert \dot x_{4,j} \rvert + P_j \sup\lvert x_{4,j} - x_{2,j} \rvert \big)
    + c_{1,i} \sup\lvert \ddot q_i \rvert + \sum_j \bar B_{ij} P_j \sup\lvert \ddot q_j \rvert \Big],$$

    since $\lvert (\hat B v)_i \rvert \le \sum_j \bar B_{ij} \lvert v_j \rvert$ and
    $\lvert (A \hat B v)_i \rvert \le \bar g_i \max_l \lvert (\hat B v)_l \rvert$. Coordinate $i$ thus reads the other
    joints' $P_j \sup\lvert \dot x_{4,j} \rvert$ through $\hat B$: its own $P_i$, $\sup\lvert \dot x_{4,i} \rvert$ and the row sum
    $\sum_j \bar B_{ij}$ (`step_perturbation` per coordinate) are no bound when a stiffer joint $j$ couples into $i$.
    For $n = 1$ ($\bar B = \sup\lvert \hat b \rvert$) it is `step_perturbation`.

    Args:
        h: The sample time (s).
        i: The coordinate (0-based).
        sup_gd: $\sup \sum_j \lvert A_{ij} \rvert \lvert d_j \rvert$ of coordinate i (the Monitor's sup_gd).
        g_max: $\bar g_i$.
        c1: Coordinate i's $c_1$.
        b_abs: (n, n): $\bar B_{lj}$, the entrywise suprema of $\lvert \hat B \rvert$.
        P: (n,): the PD coupling's stiffness per coordinate.
        D: (n,): its damping.
        sup_proxy_acc: (n,): $\sup\lvert \dot x_{4,j} \rvert$.
        sup_slip: (n,): $\sup\lvert x_{4,j} - x_{2,j} \rvert$.
        sup_qdd: (n,): $\sup\lvert \ddot q_j \rvert$.

    Returns:
        $W_i$, in the units of s.
    """
    B = np.atleast_2d(np.asarray(b_abs, dtype=float))
    P, D, acc, slip, qdd = (np.atleast_1d(np.asarray(x, dtype=float)) for x in (P, D, sup_proxy_acc, sup_slip, sup_qdd))
    coupling = float(np.max(B @ (D * acc + P * slip)))
    return float(h * sup_gd + 0.5 * h * h * (B[i] @ (P * acc) + g_max * coupling + c1 * qdd[i] + B[i] @ (P * qdd)))


EVERY_COORDINATE = ("sup_acc", "sup_slip", "sup_qdd")
"""The Monitor's numbers $W_i$ reads of every coordinate (`coordinate_perturbation`)."""


def coordinate_perturbation(h: float, i: int, sup_gd: float, g_max: float, every: dict, P: ArrayLike, D: ArrayLike,
                            c1: float, b_hat: float | None = None, b_abs: ArrayLike | None = None) -> float:
    r"""$W_i$ of coordinate $i$ from the Monitor's numbers of every coordinate: `coupled_step_perturbation`
    with ``b_abs`` (several coordinates), else `step_perturbation` with ``b_hat`` (the report and
    ``psmc check``'s premise both call this).

    Args:
        h: The sample time (s).
        i: The coordinate (0-based).
        sup_gd: Coordinate i's sup_gd (the Monitor's).
        g_max: Coordinate i's sup_g.
        every: {name: (n,) values} for each name of `EVERY_COORDINATE`.
        P: (n,): the PD coupling's stiffness per coordinate.
        D: (n,): its damping.
        c1: Coordinate i's $c_1$.
        b_hat: $\sup \lvert \hat b \rvert$ of coordinate i (without ``b_abs``).
        b_abs: (n, n): the entrywise suprema of $\lvert \hat B \rvert$, or None.

    Returns:
        $W_i$, in the units of s, as a Python float.
    """
    v = {k: np.atleast_1d(np.asarray(every[k], dtype=float)) for k in EVERY_COORDINATE}
    P, D = np.atleast_1d(np.asarray(P, dtype=float)), np.atleast_1d(np.asarray(D, dtype=float))
    if b_abs is not None:
        return float(coupled_step_perturbation(h, i, sup_gd, g_max, c1, b_abs, P, D, v["sup_acc"], v["sup_slip"],
                                               v["sup_qdd"]))
    return float(step_perturbation(h, sup_gd, g_max, P[i], D[i], c1, b_hat, v["sup_acc"][i], v["sup_slip"][i],
                                   v["sup_qdd"][i]))


def sampled_bound(h: float, k: float, lam: float, W: float) -> float:
    r"""$B = \max\left(k h + W, \frac{W - k h}{\lambda h}\right)$: the invariant band of the sampled loop.

    Args:
        h: The sample time (s).
        k: The switching gain.
        lam: $\lambda$, the linear term of the reaching law.
        W: The per-step perturbation bound (`step_perturbation`).

    Returns:
        $B$; $k h + W$ when $W \le k h$, inf when $W > k h$ and $\lambda \le 0$.
    """
    if W <= k * h:
        return k * h + W
    return math.inf if lam <= 0 else max(k * h + W, (W - k * h) / (lam * h))


def measured_w(s: ArrayLike, h: float, k: float, lam: float) -> np.ndarray:
    r"""$w_k = s_{k+1} - (1 - \lambda h)\, s_k + k h\, \mathrm{sgn}(s_k)$, from $s$ recorded at every step.

    Args:
        s: The sliding variable at every step (array-like, n values).
        h: The sample time (s).
        k: The switching gain.
        lam: $\lambda$, the linear term of the reaching law.

    Returns:
        The $n - 1$ values $w_k$.
    """
    s = np.asarray(s, dtype=float)
    return s[1:] - (1.0 - lam * h) * s[:-1] + k * h * np.sign(s[:-1])
