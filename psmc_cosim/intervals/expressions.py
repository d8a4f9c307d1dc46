r"""sympy expressions → vectorized interval functions: the natural and the mean-value form.

`IntervalFunction(exprs, symbols, constants)` walks the expressions' tree once into a program
(one step per distinct sub-expression, so shared terms such as $\cos(q_2)$ are computed once) and
evaluates it on K boxes at a time: ``f(lo, hi)`` with lo, hi of shape (K, d) returns an
`Interval` of shape (K, *f.shape) holding f's image of each box.

- **Natural form**: every node is replaced by its interval operation. Numbers are exact: an
  Integer or a Float is its double value (a spec's "0.1" is the double the generated C uses),
  a Rational p/q is the interval [p]/[q], $\pi$ and e are one-ulp intervals. ``constants`` maps
  symbols to doubles or Intervals (a parameter's nominal value or its uncertainty).
- **Mean-value form**: for f differentiable (or Lipschitz with a Clarke gradient) on the box X
  with centre c, $f(x) = f(c) + \nabla f(\xi) \cdot (x - c)$ for a $\xi \in X$, so
  $f(X) \subseteq f([c, c]) + \sum_j \partial_j f(X) (X_j - c_j)$. Its overestimate shrinks like $\mathrm{width}^2$ (the
  natural form's like width), so it is much tighter on small boxes. `enclose` intersects both.
  $\nabla f$ comes from sympy; a derivative that is not Lipschitz (DiracDelta, from sgn) disables it.

Supported: $+$ $-$ $\times$ $/$, integer and real powers, sqrt, sin, cos, tan, exp, log, tanh, atan, atan2,
sinh, cosh, Abs, sign, Min, Max, Heaviside (as the interval $[H(\mathrm{lo}), H(\mathrm{hi})]$ with $H(0) \in [0, 1]$).
Anything else raises `UnsupportedExpression` naming it.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import sympy

from ..errors import ParameterError, PsmcError
from . import arith, elementary, forms
from .arith import Interval, lift

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence

    from numpy.typing import ArrayLike


class UnsupportedExpression(PsmcError):
    """An expression uses a function or symbol the interval evaluator cannot enclose."""


def _heaviside(x, *args):
    return Interval(np.where(x.lo > 0, 1.0, 0.0), np.where(x.hi >= 0, 1.0, 0.0))


def _atan2(y, x):
    r"""atan2(y, x): atan(y/x) where $x > 0$ on the whole box, else the whole range $[-\pi, \pi]$."""
    r = elementary.atan(y / x)
    right = x.lo > 0
    return Interval(np.where(right, r.lo, -elementary.PI.hi), np.where(right, r.hi, elementary.PI.hi))


def _tan(x):
    return elementary.sin(x) / elementary.cos(x)


def _sinh(x):
    return (elementary.exp(x) - elementary.exp(-x)) * 0.5


def _cosh(x):
    return (elementary.exp(x) + elementary.exp(-x)) * 0.5


def _fold(op):
    def apply(*xs):
        out = xs[0]
        for x in xs[1:]:
            out = op(out, x)
        return out
    return apply


FUNCTIONS = {
    sympy.sin: elementary.sin, sympy.cos: elementary.cos, sympy.tan: _tan, sympy.exp: elementary.exp,
    sympy.log: elementary.log, sympy.tanh: elementary.tanh, sympy.atan: elementary.atan, sympy.atan2: _atan2,
    sympy.sinh: _sinh, sympy.cosh: _cosh, sympy.Abs: arith.absolute, sympy.sign: arith.sign,
    sympy.Min: _fold(arith.minimum), sympy.Max: _fold(arith.maximum), sympy.Heaviside: _heaviside,
    sympy.Add: _fold(lambda a, b: a + b), sympy.Mul: _fold(lambda a, b: a * b),
}


def number(value):
    r"""The interval of a sympy number: exact doubles for Integers ($\lvert n \rvert \le 2^{53}$) and Floats, p/q for Rationals."""
    if value is sympy.pi:
        return elementary.PI
    if value is sympy.E:
        return elementary.exp(Interval(1.0))
    if isinstance(value, sympy.Integer):
        return lift(int(value))
    if isinstance(value, sympy.Rational):
        return lift(int(value.p)) / lift(int(value.q))
    if isinstance(value, sympy.Float):
        return Interval(float(value))
    raise UnsupportedExpression(f"the number {value} has no interval form here")


def _power(base, exponent):
    if isinstance(exponent, sympy.Rational) and exponent.q == 2:
        root = arith.sqrt(base)
        return root if exponent.p == 1 else arith.power(root, int(exponent.p))
    if isinstance(exponent, sympy.Integer):
        return None
    return "general"


class IntervalFunction:
    r"""Interval evaluation of sympy expressions (an expression, a list, or a Matrix) in ``symbols``.

    Call ``f(lo, hi)`` (lo, hi: (K, d) or (d,)) → Interval (K, *shape); ``f.at(points)`` → the
    enclosure at points; ``f.enclose(lo, hi)`` → natural $\cap$ mean-value form. ``cse`` shares common
    sub-expressions (sympy.cse) before compiling: a re-association of nothing, only sharing, so
    the enclosure stays valid (every shared value is the same interval both places use).

    Args:
        exprs: A sympy expression, a (nested) list of them, or a sympy Matrix.
        symbols: The d variables, in the order of a box's columns.
        constants: Values of other symbols (by symbol or name), taken as exact doubles.
        cse: Whether to share common sub-expressions before compiling.
    """

    def __init__(self, exprs: sympy.Basic | Sequence | sympy.MatrixBase, symbols: Sequence[sympy.Symbol],
                 constants: Mapping[str | sympy.Symbol, float] | None = None, cse: bool = True):
        self.symbols = tuple(symbols)
        if isinstance(exprs, sympy.MatrixBase):
            self.exprs, self.shape = list(exprs), exprs.shape
        elif isinstance(exprs, (list, tuple)):
            matrix = sympy.Matrix(exprs)
            nested = any(isinstance(e, (list, tuple)) for e in exprs)
            self.exprs, self.shape = list(matrix), (matrix.shape if nested else (len(exprs),))
        else:
            self.exprs, self.shape = [exprs], ()
        self.exprs = [sympy.sympify(e) for e in self.exprs]
        self.cse = cse
        self.constants = {(sympy.Symbol(k, real=True) if isinstance(k, str) else k): v for k, v in (constants or {}).items()}
        self._const_names = {str(k): v for k, v in self.constants.items()}
        self._steps, self._slots = [], {}
        if cse:
            shared, reduced = sympy.cse(self.exprs, symbols=sympy.numbered_symbols("_cse_"), optimizations=None)
            for sym, e in shared:
                self._slots[sym] = self._compile(e)
        else:
            reduced = self.exprs
        self._outputs = [self._compile(e) for e in reduced]
        self._gradient = None

    # ------------------------------------------------------------ compiling
    def _compile(self, expr):
        if expr in self._slots:
            return self._slots[expr]
        if expr.is_Symbol:
            step = self._symbol(expr)
        elif expr.is_Number or expr in (sympy.pi, sympy.E):
            step = ("const", number(expr))
        elif expr.is_Pow:
            base, exponent = expr.args
            kind = _power(base, exponent)
            b = self._compile(base)
            if kind is None:
                step = ("pow", b, int(exponent))
            elif kind == "general":
                step = ("rpow", b, self._compile(exponent))
            else:
                step = ("half", b, int(exponent.p))
        elif expr.func in FUNCTIONS:
            step = ("call", FUNCTIONS[expr.func], tuple(self._compile(a) for a in expr.args))
        else:
            raise UnsupportedExpression(f"{expr.func.__name__} (in {expr}) has no interval form; supported: "
                                        "+ - * / ** sqrt sin cos tan exp log tanh atan atan2 sinh cosh abs sign min max")
        self._steps.append(step)
        self._slots[expr] = len(self._steps) - 1
        return self._slots[expr]

    def _symbol(self, sym):
        if sym in self.symbols:
            return ("input", self.symbols.index(sym))
        for cand in self.symbols:
            if str(cand) == str(sym):
                return ("input", self.symbols.index(cand))
        if sym in self.constants or str(sym) in self._const_names:
            value = self.constants.get(sym, self._const_names.get(str(sym)))
            return ("const", value if isinstance(value, Interval) else lift(float(value)))
        raise UnsupportedExpression(f"symbol {sym} is neither a variable ({', '.join(map(str, self.symbols))}) nor a constant")

    # ------------------------------------------------------------ evaluating
    def __call__(self, lo, hi):
        lo, hi = np.atleast_2d(np.asarray(lo, dtype=float)), np.atleast_2d(np.asarray(hi, dtype=float))
        if lo.shape != hi.shape or lo.shape[1] != len(self.symbols):
            raise ParameterError(f"boxes: lower and upper bounds must have shape (K, {len(self.symbols)}) "
                                 f"for {', '.join(map(str, self.symbols))}, got {lo.shape} and {hi.shape}")
        values = []
        for step in self._steps:
            kind = step[0]
            if kind == "input":
                v = Interval(lo[:, step[1]], hi[:, step[1]])
            elif kind == "const":
                v = step[1]
            elif kind == "pow":
                v = arith.power(values[step[1]], step[2])
            elif kind == "half":
                v = arith.power(arith.sqrt(values[step[1]]), step[2])
            elif kind == "rpow":
                v = elementary.exp(elementary.log(values[step[1]]) * values[step[2]])
            else:
                v = step[1](*(values[i] for i in step[2]))
            values.append(v)
        k = lo.shape[0]
        out = arith.stack([_broadcast(values[i], k) for i in self._outputs], axis=-1)
        return Interval(out.lo.reshape(k, *self.shape), out.hi.reshape(k, *self.shape))

    def at(self, points: ArrayLike) -> Interval:
        """The enclosure of f at each point: rigorous, and as narrow as rounding allows.

        Args:
            points: The points, (K, d) or (d,).

        Returns:
            The enclosures, (K, *shape).
        """
        return self(points, points)

    def gradient(self) -> IntervalFunction | None:
        r"""$\nabla f$ as an IntervalFunction of shape (*shape, d), or None when a derivative is not Lipschitz.

        Returns:
            The gradient (computed once, then kept), or None.
        """
        if self._gradient is None:
            exprs = [sympy.diff(e, s) for e in self.exprs for s in self.symbols]
            if any(e.has(sympy.DiracDelta, sympy.Derivative, sympy.Subs) for e in exprs):
                self._gradient = False
            else:
                grad = IntervalFunction(sympy.Matrix(len(self.exprs), len(self.symbols), exprs), self.symbols, self.constants,
                                        self.cse)
                grad.shape = (*self.shape, len(self.symbols))
                self._gradient = grad
        return self._gradient or None

    def mean_value(self, lo: ArrayLike, hi: ArrayLike) -> Interval | None:
        """`forms.mean_value` with this function and its sympy gradient.

        Args:
            lo: The boxes' lower ends, (K, d) or (d,).
            hi: Their upper ends, of lo's shape.

        Returns:
            The mean-value enclosure, (K, *shape); None without a gradient.
        """
        grad = self.gradient()
        return None if grad is None else forms.mean_value(self, grad, lo, hi)

    def enclose(self, lo: ArrayLike, hi: ArrayLike) -> Interval:
        r"""The natural form $\cap$ the mean-value form: both contain f(X), so their intersection does.

        Args:
            lo: The boxes' lower ends, (K, d) or (d,).
            hi: Their upper ends, of lo's shape.

        Returns:
            The enclosure, (K, *shape).
        """
        natural = self(lo, hi)
        if np.array_equal(lo, hi):              # point boxes: the mean-value form adds nothing
            return natural
        mv = self.mean_value(lo, hi)
        return natural if mv is None else forms.intersect(natural, mv)


def _broadcast(v, k):
    lo, hi = np.broadcast_to(v.lo, (k,)), np.broadcast_to(v.hi, (k,))
    return Interval(lo, hi)
