r"""Vectorized interval arithmetic with outward rounding: `Interval` holds arrays ``lo``, ``hi``.

An `Interval` of shape S stands for the set of arrays x with $\mathrm{lo} \le x \le \mathrm{hi}$ elementwise: one
interval per element, so thousands of boxes are evaluated by one numpy operation each.

Outward rounding. IEEE 754 double $+$, $-$, $\times$, $/$ and sqrt are correctly rounded: the computed
$\mathrm{fl}(a \circ b)$ is the double nearest the exact $a \circ b$, so the exact value lies in
$[\mathrm{pred}(\mathrm{fl}), \mathrm{succ}(\mathrm{fl})]$ (pred/succ = `numpy.nextafter` towards
$\mp\infty$). Every operation here computes
its end points in round-to-nearest and then moves the lower end one double down and the upper
one double up (`outward`). The result therefore contains the exact image of the operands' set:
for $x \in [a, b]$, $y \in [c, d]$, $x \circ y$ lies between the extreme exact end-point products, each
within one rounding of its computed value. (A test evaluates 0.1 + 0.2 and 1/3 and shows the
exact value outside the round-to-nearest interval and inside the outward one.)

Unbounded results are never silent: dividing by an interval that contains 0 gives $[-\infty, +\infty]$;
$0 \cdot \infty$ (which IEEE makes NaN) is skipped when taking the end points, and a NaN left over becomes
the unbounded end. A bound computed from such a result is $+\infty$ and a proof using it fails.
"""
from __future__ import annotations

import numbers
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ParameterError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

INF = np.inf
"""An unbounded end."""


def down(x):
    r"""The next double below each element (towards $-\infty$): a lower bound of a rounded value."""
    return np.nextafter(x, -INF)


def up(x):
    r"""The next double above each element (towards $+\infty$): an upper bound of a rounded value."""
    return np.nextafter(x, INF)


def _clean(lo, hi):
    r"""NaN ends (from $0 \cdot \infty$ or $\infty - \infty$) become the unbounded ends."""
    lo = np.where(np.isnan(lo), -INF, lo)
    hi = np.where(np.isnan(hi), INF, hi)
    return lo, hi


class Interval:
    r"""Arrays of intervals [lo, hi] (same shape), closed under $+$, $-$, $\times$, $/$, ``**`` with outward rounding.

    ``Interval(lo, hi)`` takes arrays or numbers (hi defaults to lo: a point). The end points
    are not checked here (hot path); `box` checks user input. Python numbers mixed in
    (``2 * x``, ``x + 0.5``) are taken as exact doubles.

    Args:
        lo: The lower ends, an array or a number.
        hi: The upper ends, of lo's shape (None: lo, a point).
    """
    __slots__ = ("lo", "hi")
    __array_priority__ = 1000      # numpy scalars defer to our reflected operators

    def __init__(self, lo: ArrayLike, hi: ArrayLike | None = None):
        self.lo = np.asarray(lo, dtype=float)
        self.hi = self.lo if hi is None else np.asarray(hi, dtype=float)

    # ------------------------------------------------------------ views
    @property
    def shape(self) -> tuple:
        """The broadcast shape of lo and hi."""
        return np.broadcast_shapes(self.lo.shape, self.hi.shape)

    def __getitem__(self, index):
        lo, hi = np.broadcast_arrays(self.lo, self.hi)
        return Interval(lo[index], hi[index])

    def __repr__(self):
        return f"Interval(lo={self.lo!r}, hi={self.hi!r})"

    def mid(self) -> np.ndarray:
        r"""The midpoint, a double inside [lo, hi] ($\tfrac12 \mathrm{lo} + \tfrac12 \mathrm{hi}$ cannot overflow and rounds monotonically).

        Returns:
            The midpoints, of the interval's shape.
        """
        return 0.5 * self.lo + 0.5 * self.hi

    def width(self) -> np.ndarray:
        r"""$\mathrm{hi} - \mathrm{lo}$ (rounded to nearest: a measure, not an enclosure).

        Returns:
            The widths, of the interval's shape.
        """
        return self.hi - self.lo

    def mag(self) -> np.ndarray:
        r"""$\max \lvert x \rvert$ over the interval (exact: a maximum of end points' magnitudes).

        Returns:
            The magnitudes, of the interval's shape.
        """
        return np.maximum(np.abs(self.lo), np.abs(self.hi))

    def mig(self) -> np.ndarray:
        r"""$\min \lvert x \rvert$ over the interval: 0 if it contains 0, else the end nearest 0.

        Returns:
            The mignitudes, of the interval's shape.
        """
        return np.where((self.lo <= 0) & (self.hi >= 0), 0.0, np.minimum(np.abs(self.lo), np.abs(self.hi)))

    def contains(self, x: ArrayLike) -> np.ndarray:
        r"""$\mathrm{lo} \le x \le \mathrm{hi}$, elementwise.

        Args:
            x: Points, broadcastable to the interval's shape.

        Returns:
            A boolean array: whether each point lies in its interval.
        """
        x = np.asarray(x, dtype=float)
        return (self.lo <= x) & (x <= self.hi)

    def is_bounded(self) -> np.ndarray:
        """Both ends finite, elementwise.

        Returns:
            A boolean array of the interval's shape.
        """
        return np.isfinite(self.lo) & np.isfinite(self.hi)

    # ------------------------------------------------------------ arithmetic
    # An operand that is neither an Interval nor numeric (e.g. a forward-mode Dual) gets
    # NotImplemented, so that its own reflected operator runs.
    def __add__(self, other):
        o = _operand(other)
        if o is None:
            return NotImplemented
        return Interval(down(self.lo + o.lo), up(self.hi + o.hi))

    __radd__ = __add__

    def __sub__(self, other):
        o = _operand(other)
        if o is None:
            return NotImplemented
        return Interval(down(self.lo - o.hi), up(self.hi - o.lo))

    def __rsub__(self, other):
        o = _operand(other)
        return NotImplemented if o is None else o - self

    def __neg__(self):
        return Interval(-self.hi, -self.lo)          # exact

    def __pos__(self):
        return self

    def __mul__(self, other):
        o = _operand(other)
        if o is None:
            return NotImplemented
        if o.lo is o.hi and o.lo.ndim == 0:
            return _scale(self, float(o.lo))
        p = (self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi)
        lo = np.fmin(np.fmin(p[0], p[1]), np.fmin(p[2], p[3]))
        hi = np.fmax(np.fmax(p[0], p[1]), np.fmax(p[2], p[3]))
        return Interval(*_clean(down(lo), up(hi)))

    __rmul__ = __mul__

    def __truediv__(self, other):
        o = _operand(other)
        return NotImplemented if o is None else self * reciprocal(o)

    def __rtruediv__(self, other):
        o = _operand(other)
        return NotImplemented if o is None else o * reciprocal(self)

    def __pow__(self, exponent):
        return power(self, exponent)

    def __abs__(self):
        return absolute(self)


def _scale(x, c):
    r"""$c \cdot [\mathrm{lo}, \mathrm{hi}]$ for a double c: the ends swap when $c < 0$; $0 \cdot x = 0$ (x's points are real numbers)."""
    if c == 0.0:
        return Interval(np.zeros(x.shape))
    a, b = x.lo * c, x.hi * c
    if c < 0:
        a, b = b, a
    return Interval(*_clean(down(a), up(b)))


def _operand(x):
    """x as an Interval when it is one or numeric (a number or an array), else None."""
    if isinstance(x, (Interval, numbers.Number, np.ndarray, np.generic, list, tuple)):
        return lift(x)
    return None


def lift(x):
    """An Interval as is; a number or array as the point interval of its exact double value."""
    if isinstance(x, Interval):
        return x
    if isinstance(x, numbers.Integral) and abs(int(x)) > 2 ** 53:
        v = float(x)
        return Interval(down(v), up(v))
    return Interval(x)


def hull(lo, hi):
    """The interval [lo, hi] from end points (no check; see `box` for user input)."""
    return Interval(lo, hi)


def box(lo: ArrayLike, hi: ArrayLike, name: str = "box") -> tuple[np.ndarray, np.ndarray]:
    r"""Check and return the user's box [lo, hi] as float arrays of one shape.

    Args:
        lo: The lower bounds.
        hi: The upper bounds, of lo's shape.
        name: What the error message calls the box.

    Returns:
        ``(lo, hi)`` as float arrays.

    Raises:
        ParameterError: An end point is NaN or infinite, $\mathrm{lo} > \mathrm{hi}$ somewhere, or the shapes differ
            (the message names ``name``).
    """
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    if lo.shape != hi.shape:
        raise ParameterError(f"{name}: lower and upper bounds must have one shape, got {lo.shape} and {hi.shape}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ParameterError(f"{name}: bounds must be finite numbers, got lower {lo.tolist()} and upper {hi.tolist()}")
    bad = np.flatnonzero(lo > hi)
    if bad.size:
        i = int(bad[0])
        raise ParameterError(f"{name}: lower bound must be <= upper bound, got {lo.flat[i]!r} > {hi.flat[i]!r} at index {i}")
    return lo, hi


def reciprocal(x):
    r"""$1/x$; $[-\infty, +\infty]$ wherever x contains 0 (never silent), else [1/hi, 1/lo] rounded outward."""
    zero = (x.lo <= 0) & (x.hi >= 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        lo, hi = down(1.0 / x.hi), up(1.0 / x.lo)
    return Interval(np.where(zero, -INF, lo), np.where(zero, INF, hi))


def absolute(x):
    """|x|: [mig, mag] (exact)."""
    return Interval(x.mig(), x.mag())


def sign(x):
    r"""$\operatorname{sgn} x$ as an interval of $\{-1, 0, 1\}$:
    $[\operatorname{sgn} \mathrm{lo}, \operatorname{sgn} \mathrm{hi}]$ (exact; sgn is monotone)."""
    return Interval(np.sign(x.lo), np.sign(x.hi))


def minimum(a, b):
    """The elementwise min of two intervals (or numbers): [min lo, min hi]."""
    a, b = lift(a), lift(b)
    return Interval(np.minimum(a.lo, b.lo), np.minimum(a.hi, b.hi))


def maximum(a, b):
    """The elementwise max of two intervals (or numbers): [max lo, max hi]."""
    a, b = lift(a), lift(b)
    return Interval(np.maximum(a.lo, b.lo), np.maximum(a.hi, b.hi))


def _power_nonneg(m, n, rounding):
    r"""$m^n$ for $m \ge 0$ and integer $n \ge 1$ by repeated squaring, each product rounded by ``rounding``
    (``down`` or ``up``): monotone on $m \ge 0$, so the result bounds the exact power on that side."""
    result, base = None, m
    while n:
        if n & 1:
            result = base if result is None else rounding(result * base)
        n >>= 1
        if n:
            base = rounding(base * base)
    return result


def power(x, n):
    r"""$x^n$ for an integer n (even powers of an interval containing 0 start at 0; $n < 0$ is
    $1/x^{\lvert n \rvert}$). A real exponent is `elementary.power`'s ($\exp(n \log x)$); here it raises."""
    if isinstance(n, Interval) or not float(n).is_integer():
        raise ParameterError(f"exponent must be an integer here (elementary.power takes real ones), got {n!r}")
    n = int(n)
    if n == 0:
        return Interval(np.ones(x.shape))
    if n < 0:
        return reciprocal(power(x, -n))
    if n == 1:
        return x
    lo_m, hi_m = x.mig(), x.mag()
    with np.errstate(over="ignore"):
        lo_p, hi_p = _power_nonneg(lo_m, n, down), _power_nonneg(hi_m, n, up)
        if n % 2 == 0:
            return Interval(np.maximum(lo_p, 0.0), hi_p)
        # odd: monotone increasing; the ends' powers with their signs
        a = np.where(x.lo >= 0, _power_nonneg(np.abs(x.lo), n, down), -_power_nonneg(np.abs(x.lo), n, up))
        b = np.where(x.hi >= 0, _power_nonneg(np.abs(x.hi), n, up), -_power_nonneg(np.abs(x.hi), n, down))
    return Interval(a, b)


def sqrt(x):
    r"""$\sqrt{x}$ for $x \ge 0$ (correctly rounded, then outward); $[-\infty, +\infty]$ where x reaches below 0 ($\sqrt{\cdot}$ is
    not real there: flagged, never clipped)."""
    neg = x.lo < 0
    with np.errstate(invalid="ignore"):
        lo = np.maximum(down(np.sqrt(np.maximum(x.lo, 0.0))), 0.0)
        hi = up(np.sqrt(np.maximum(x.hi, 0.0)))
    return Interval(np.where(neg, -INF, lo), np.where(neg, INF, hi))


def stack(items, axis=-1):
    """One Interval from a list of Intervals (or numbers) of broadcastable shapes, stacked on ``axis``."""
    items = [lift(i) for i in items]
    shape = np.broadcast_shapes(*(i.shape for i in items))
    lo = np.stack([np.broadcast_to(i.lo, shape) for i in items], axis=axis)
    hi = np.stack([np.broadcast_to(i.hi, shape) for i in items], axis=axis)
    return Interval(lo, hi)


def total(x, axis=-1):
    r"""$\sum$ along ``axis`` with each partial sum rounded outward (a left-to-right loop)."""
    x = lift(x)
    lo, hi = np.moveaxis(np.broadcast_to(x.lo, x.shape), axis, 0), np.moveaxis(np.broadcast_to(x.hi, x.shape), axis, 0)
    s_lo, s_hi = lo[0], hi[0]
    for k in range(1, lo.shape[0]):
        s_lo, s_hi = down(s_lo + lo[k]), up(s_hi + hi[k])
    return Interval(s_lo, s_hi)
