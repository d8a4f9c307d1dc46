"""Performance metrics, each defined once; the report prints each ``FORMULAS`` entry.

All functions take plain numpy arrays (time ``t`` in seconds, uniformly sampled or not)
and return plain floats.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

FORMULAS = {
    "max_tracking_error": "E_max = max_{t >= t0} |q(t) - q_d(t)|",
    "overshoot": "OS = 100 % * max(0, max_{t_j <= t < t_j + W} sgn(dq_d) (q - q_d)) / |dq_d|, dq_d the jump of q_d at t_j",
    "settling_time": "T_s = (last t in [t_j, t_j + W) with |q - q_d| > 2 % |dq_d|) - t_j",
    "reaching_time": "t_r = first t >= t_j at which s changes sign",
    "sup_s": "S = max_{t >= t_r} |s(t)|",
    "chattering_index": "C = (1/T) sum_k |r_{k+1} - r_k|, r = x - MA_W(x) (x minus its centred moving average "
                        "over W = 1 ms, rounded to an odd number of samples)",
    "lumped_disturbance": "d = plant.qdd - controller.fhat1 (true acceleration minus the controller's model of it)",
}
"""{metric: its definition as plain text}: what the report prints beside each number."""


def _arrays(*xs):
    return [np.asarray(x, dtype=float) for x in xs]


def max_tracking_error(t: ArrayLike, q: ArrayLike, q_d: ArrayLike, t0: float = 0.0) -> float:
    r"""$E_{max} = \max_{t \ge t_0} \lvert q(t) - q_d(t) \rvert$ (``FORMULAS["max_tracking_error"]``).

    Args:
        t: Sample times (s).
        q: The plant's position at those times.
        q_d: The reference at those times.
        t0: The first time that counts (s).

    Returns:
        $E_{max}$, in the unit of q.

    Raises:
        ValueError: no sample at $t \ge t_0$.
    """
    t, q, q_d = _arrays(t, q, q_d)
    mask = t >= t0
    if not mask.any():
        raise ValueError(f"no samples at t >= {t0}")
    return float(np.max(np.abs(q - q_d)[mask]))


def _window(t, t_jump, width):
    return (t >= t_jump) & (t < t_jump + width)


def overshoot(t: ArrayLike, q: ArrayLike, q_d: ArrayLike, t_jump: float, jump: float, width: float) -> float:
    """Percent overshoot of q past the reference after a jump ``jump`` of q_d at ``t_jump``.

    Args:
        t: Sample times (s).
        q: The plant's position at those times.
        q_d: The reference at those times.
        t_jump: The time of the jump (s).
        jump: The jump of q_d (signed, nonzero).
        width: The window after the jump (s).

    Returns:
        OS in percent (0 when q never passes the new reference).
    """
    t, q, q_d = _arrays(t, q, q_d)
    if jump == 0:
        raise ValueError("jump must be non-zero")
    w = _window(t, t_jump, width)
    past = np.sign(jump) * (q - q_d)[w]
    return float(100.0 * max(0.0, past.max()) / abs(jump))


def settling_time(t: ArrayLike, q: ArrayLike, q_d: ArrayLike, t_jump: float, jump: float, width: float, band: float = 0.02) -> float:
    r"""Time after ``t_jump`` until $\lvert q - q_d \rvert$ stays within ``band`` $\cdot \lvert \mathrm{jump} \rvert$ (within the window).

    Args:
        t: Sample times (s).
        q: The plant's position at those times.
        q_d: The reference at those times.
        t_jump: The time of the jump (s).
        jump: The jump of q_d (signed, nonzero).
        width: The window after the jump (s).
        band: The band, as a fraction of $\lvert \mathrm{jump} \rvert$.

    Returns:
        $T_s$ (s): 0 when the error is within the band throughout, inf when it is not at the window's end.
    """
    t, q, q_d = _arrays(t, q, q_d)
    w = _window(t, t_jump, width)
    tw, err = t[w], np.abs(q - q_d)[w]
    outside = np.nonzero(err > band * abs(jump))[0]
    if outside.size == 0:
        return 0.0
    if outside[-1] == err.size - 1:
        return float("inf")  # never settled inside the window
    return float(tw[outside[-1] + 1] - t_jump)


def reaching_time(t: ArrayLike, s: ArrayLike, t_start: float = 0.0) -> float:
    r"""First time at or after ``t_start`` where s changes sign (or is exactly 0); inf if never.

    Args:
        t: Sample times (s).
        s: The sliding variable at those times.
        t_start: The first time that counts (s).

    Returns:
        $t_r$ (s), or $\infty$ when s never changes sign.
    """
    t, s = _arrays(t, s)
    idx = np.nonzero(t >= t_start)[0]
    if idx.size == 0:
        return float("inf")
    sign = np.sign(s[idx])
    first = sign[0]
    if first == 0:
        return float(t[idx[0]])
    changed = np.nonzero(sign != first)[0]
    return float(t[idx[changed[0]]]) if changed.size else float("inf")


def sup_after(t: ArrayLike, x: ArrayLike, t_from: float, t_to: float = np.inf) -> float:
    r"""$\sup \lvert x \rvert$ over the samples with $t_{from} \le t < t_{to}$ (S of ``FORMULAS["sup_s"]`` with $t_{from} = t_r$).

    Args:
        t: Sample times (s).
        x: The signal at those times (s, the sliding variable, for S).
        t_from: The window's start (s), included.
        t_to: The window's end (s), excluded.

    Returns:
        The supremum, or nan when no sample lies in the window.
    """
    t, x = _arrays(t, x)
    mask = (t >= t_from) & (t < t_to)
    return float(np.max(np.abs(x[mask]))) if mask.any() else float("nan")


def chattering_index(t: ArrayLike, x: ArrayLike, window: float = 1e-3) -> float:
    r"""Total variation per second of x minus its centred moving average over ``window``.

    A smooth signal (slow against ``window``) scores near 0; a component that
    alternates within ``window`` scores its own total variation rate, e.g.
    $4 A f$ for a sinusoid $A \sin(2 \pi f t)$ with $f \gg 1/\mathrm{window}$.

    Args:
        t: Sample times (s), at least 3.
        x: The signal (u, or the error) at those times.
        window: The moving average's width (s), rounded to an odd number of samples.

    Returns:
        C, in the unit of x per second.

    Raises:
        ValueError: fewer than 3 samples, or fewer than the window holds.
    """
    t, x = _arrays(t, x)
    if t.size < 3:
        raise ValueError("need at least 3 samples")
    h = float(np.median(np.diff(t)))
    n = max(1, int(round(window / h)))
    if n % 2 == 0:
        n += 1
    if x.size <= n:
        raise ValueError(f"signal shorter than the {window} s window")
    # r_(k+1) - r_k = (x_(k+1) - x_k) - (x_(k+m+1) - x_(k-m)) / n: the moving average's own
    # difference, with no running sum to cancel (the Monitor FMU computes the same terms).
    m = n // 2
    dr = (x[m + 1: x.size - m] - x[m: x.size - m - 1]) - (x[2 * m + 1:] - x[: x.size - 2 * m - 1]) / n
    span = t[x.size - m - 1] - t[m]
    return float(np.sum(np.abs(dr)) / span)


def lumped_disturbance(qdd: ArrayLike, fhat1: ArrayLike) -> np.ndarray:
    r"""$d = \ddot{q} - \hat{f}_1$: the true acceleration minus the controller's model of it, per sample.

    Args:
        qdd: The plant's acceleration (``plant.qdd``).
        fhat1: The controller's model of it (``controller.fhat1``).

    Returns:
        d at each sample.
    """
    qdd, fhat1 = _arrays(qdd, fhat1)
    return qdd - fhat1


def active_window(t: ArrayLike, active: ArrayLike) -> tuple[float, float] | None:
    """The time window where a boolean mask over the samples is true, e.g. a run's contact.

    Args:
        t: Sample times (s).
        active: A boolean per sample (e.g. ``f_contact < 0``).

    Returns:
        (first t where ``active``, first t after its last active sample: inf when that is
        the last sample), or None if never active.
    """
    t, active = np.asarray(t, dtype=float), np.asarray(active, dtype=bool)
    idx = np.nonzero(active)[0]
    if idx.size == 0:
        return None
    last = idx[-1] + 1
    return float(t[idx[0]]), float(t[last] if last < t.size else np.inf)


def fault_recovery(t: ArrayLike, q: ArrayLike, q_d: ArrayLike, t_start: float, t_end: float, width: float,
                   band: float = 0.02) -> tuple[float, float, float]:
    r"""Recovery after a fault acting on $[t_s, t_f)$ (``t_start``, ``t_end``).

    $E$ is the error $q - q_d$ of largest magnitude on that window; then `overshoot` and
    `settling_time` with $t_j = t_f$ and the jump $\Delta q_d = -E$ (the reference lies $-E$
    from where the fault left the plant).

    Args:
        t: Sample times (s).
        q: The plant's position at those times.
        q_d: The reference at those times.
        t_start: The fault's start (s).
        t_end: The fault's end (s), the jump's time for OS and $T_s$.
        width: The window after ``t_end`` of OS and $T_s$ (s).
        band: The settling band, a fraction of $\lvert E \rvert$.

    Returns:
        ($E$ [m], OS [%], $T_s$ [s]); all nan when the fault window or what follows holds no
        sample (or ``width <= 0``); OS and $T_s$ nan when $E = 0$.
    """
    t, q, q_d = _arrays(t, q, q_d)
    during = (t >= t_start) & (t < t_end)
    if not during.any() or not (t >= t_end).any() or width <= 0:
        return float("nan"), float("nan"), float("nan")
    err = (q - q_d)[during]
    E = float(err[np.argmax(np.abs(err))])
    if E == 0:
        return E, float("nan"), float("nan")
    return (E, overshoot(t, q, q_d, t_end, -E, width),
            settling_time(t, q, q_d, t_end, -E, width, band))


def signal_range(x: ArrayLike) -> tuple[float, float]:
    r"""$(\min x, \max x)$ over every sample: the Monitor's min_q / max_q (and of qd, u).

    Args:
        x: The signal at every sample.

    Returns:
        $(\min x, \max x)$.
    """
    (x,) = _arrays(x)
    return float(np.min(x)), float(np.max(x))


def box_exit(t: ArrayLike, signals: Mapping[str, ArrayLike], box: Mapping[str, tuple[float, float]]) -> tuple[float, int]:
    """The first sample outside a box: the Monitor's box_exit_time and box_exit_signal.

    Args:
        t: Sample times (s).
        signals: {name: array} in order (the Monitor's: q, qd, u).
        box: {name: (low, high)}, closed intervals.

    Returns:
        (time of the first sample with any signal outside, the 1-based position of the first
        such signal in ``signals``), or (-1.0, 0) when none leaves the box.
    """
    t = np.asarray(t, dtype=float)
    outside = np.stack([~((x >= box[n][0]) & (x <= box[n][1])) for n, x in
                        ((n, np.asarray(v, dtype=float)) for n, v in signals.items())])
    hits = np.nonzero(outside.any(axis=0))[0]
    if hits.size == 0:
        return -1.0, 0
    k = hits[0]
    return float(t[k]), int(np.argmax(outside[:, k])) + 1
