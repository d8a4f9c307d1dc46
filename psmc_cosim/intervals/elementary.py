"""sin, cos, exp, log, tanh, atan of `Interval`s, from numpy's double functions widened by ULPS.

numpy's float64 sin, cos, exp, log, tanh and arctan are not correctly rounded. Their error is
bounded in units in the last place (ulp) of the result: glibc's libm documents at most 1–2 ulp
for these on x86-64 (its manual, "Errors in Math Functions"), and numpy's own SIMD kernels state
at most 4 ulp (numpy 1.22 release notes, the SVML-based float64 kernels). Each end point computed
here is therefore moved ``ULPS`` = 8 ulp outward (twice the largest stated error), then clamped to
the function's range (|sin|, |cos|, |tanh| ≤ 1, exp ≥ 0, |atan| ≤ π/2). tests/test_intervals.py
checks the premise on this machine: numpy's error against mpmath at 50 digits stays ≤ 4 ulp on
sampled and hard arguments (near multiples of π/2, large arguments, exp/log near 1).

Monotone functions (exp, log, tanh, atan) map the end points. sin and cos also take their
maximum 1 (minimum −1) when the interval contains a crest p + 2kπ; that test is made
conservatively (a margin of 1e-9 periods), which can only widen the result. Width ≥ 2π or an
end beyond ±1e5 gives [−1, 1]. log of an interval reaching below 0 is [−∞, +∞] (flagged).
"""
from __future__ import annotations

import math

import numpy as np

from . import arith
from .arith import INF, Interval, down, lift, up

ULPS = 8
"""How many units in the last place numpy's results are widened by (its functions are not correctly rounded)."""
PI = Interval(down(math.pi), up(math.pi))          # π lies within one ulp of math.pi
_TWO_PI = 2.0 * math.pi
_BIG = 1e5                                          # beyond this, sin/cos give [−1, 1]
_MARGIN = 1e-9                                      # periods: the crest test's slack


def widen_down(v):
    """v moved ULPS ulp towards −∞ (and one more double, for the subtraction's rounding); ±∞ stay."""
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(v), down(v - ULPS * np.abs(np.spacing(v))), v)


def widen_up(v):
    """``v`` rounded up by ULPS units in the last place (an infinite or nan value as it is)."""
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(v), up(v + ULPS * np.abs(np.spacing(v))), v)


def _monotone(fn, x, lo_clip=-INF, hi_clip=INF):
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        lo, hi = fn(x.lo), fn(x.hi)
    return Interval(np.clip(widen_down(lo), lo_clip, hi_clip), np.clip(widen_up(hi), lo_clip, hi_clip))


def exp(x):
    """An enclosure of exp over the interval ``x`` (numpy's exp widened by ULPS)."""
    return _monotone(np.exp, lift(x), 0.0)


def tanh(x):
    """An enclosure of tanh over the interval ``x``, within [−1, 1]."""
    return _monotone(np.tanh, lift(x), -1.0, 1.0)


def atan(x):
    """An enclosure of atan over the interval ``x``, within [−π/2, π/2]."""
    half_pi = float(PI.hi) / 2.0                     # exact halving of an upper bound of π
    return _monotone(np.arctan, lift(x), -half_pi, half_pi)


def log(x):
    """log x; −∞ at a lower end 0, and [−∞, +∞] where x reaches below 0 (log is not real there)."""
    x = lift(x)
    r = _monotone(np.log, Interval(np.maximum(x.lo, 0.0), np.maximum(x.hi, 0.0)))
    neg = x.lo < 0
    return Interval(np.where(neg, -INF, r.lo), np.where(neg, INF, r.hi))


def _contains_crest(x, phase):
    """Whether [lo, hi] may contain phase + 2kπ for an integer k (True when unsure)."""
    k_first = np.ceil((x.lo - phase) / _TWO_PI - _MARGIN)
    k_last = np.floor((x.hi - phase) / _TWO_PI + _MARGIN)
    return k_first <= k_last


def _periodic(fn, x, crest, trough):
    """fn ∈ {sin, cos} over x: the widened end values, 1 at a crest, −1 at a trough inside."""
    x = lift(x)
    with np.errstate(invalid="ignore"):
        a, b = fn(x.lo), fn(x.hi)
    lo = np.minimum(widen_down(a), widen_down(b))
    hi = np.maximum(widen_up(a), widen_up(b))
    hi = np.where(_contains_crest(x, crest), 1.0, hi)
    lo = np.where(_contains_crest(x, trough), -1.0, lo)
    whole = (x.hi - x.lo >= _TWO_PI) | (np.abs(x.lo) > _BIG) | (np.abs(x.hi) > _BIG) | ~np.isfinite(x.lo) | ~np.isfinite(x.hi)
    lo = np.where(whole, -1.0, np.maximum(lo, -1.0))
    hi = np.where(whole, 1.0, np.minimum(hi, 1.0))
    return Interval(lo, hi)


def sin(x):
    """sin over x: crests at π/2 + 2kπ, troughs at −π/2 + 2kπ."""
    return _periodic(np.sin, x, math.pi / 2, -math.pi / 2)


def cos(x):
    """cos over x: crests at 2kπ, troughs at π + 2kπ."""
    return _periodic(np.cos, x, 0.0, math.pi)


def power(x, n):
    """x**n: `arith.power` for an integer n, else exp(n·log x) (x must stay > 0; n may be an Interval)."""
    if not isinstance(n, Interval) and float(n).is_integer():
        return arith.power(lift(x), int(n))
    return exp(log(x) * n)
