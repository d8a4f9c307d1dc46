"""A namespace of interval operations, for replaying a recorded tape (RNEA/CRBA) on boxes.

A replayer that walks its statements ``tK = a op b`` / ``tK = fn(a)`` can take ``ops`` and call
``ops.add(a, b)``, ``ops.mul(a, b)``, ``ops.sin(a)``, … (or ``ops.binary("+", a, b)`` and
``ops.call("sin", a)`` with the tape's own op names); inputs are ``ops.input(lo, hi)`` and
constants ``ops.const(c)`` (an exact double). robots.tape's ``replay(recording, inputs, ops=ops)``
takes it as is (it calls ``ops.const``, ``ops.sin``, ``ops.cos`` and the operators). Every result is an `Interval` holding all values
of the recorded straight-line program over the boxes, with outward rounding; `Interval`
also overloads + − × /, so code written for floats runs on it unchanged.
"""
from __future__ import annotations

from . import arith, elementary
from .arith import Interval, lift


class IntervalOps:
    """The interval versions of the tape's operations (see the module docstring).

    ``const(c)`` is the exact double c (what the generated C computes with); with
    ``widen_constants=True`` it is [pred c, succ c], which holds the decimal c was rounded from
    (a URDF's "0.1"), for a verdict about the real-number model rather than its doubles.
    """

    Interval = Interval

    def __init__(self, widen_constants=False):
        self.widen_constants = widen_constants

    @staticmethod
    def input(lo, hi):
        return Interval(lo, hi)

    def const(self, c):
        c = float(c)
        return Interval(arith.down(c), arith.up(c)) if self.widen_constants else lift(c)

    @staticmethod
    def add(a, b):
        return lift(a) + b

    @staticmethod
    def sub(a, b):
        return lift(a) - b

    @staticmethod
    def mul(a, b):
        return lift(a) * b

    @staticmethod
    def div(a, b):
        return lift(a) / b

    @staticmethod
    def neg(a):
        return -lift(a)

    sin = staticmethod(elementary.sin)
    cos = staticmethod(elementary.cos)
    exp = staticmethod(elementary.exp)
    log = staticmethod(elementary.log)
    tanh = staticmethod(elementary.tanh)
    atan = staticmethod(elementary.atan)
    sqrt = staticmethod(arith.sqrt)
    abs = staticmethod(arith.absolute)
    sign = staticmethod(arith.sign)
    minimum = staticmethod(arith.minimum)
    maximum = staticmethod(arith.maximum)
    power = staticmethod(elementary.power)

    BINARY = {"+": "add", "-": "sub", "*": "mul", "/": "div"}

    def binary(self, op, a, b):
        """``a op b`` for the tape's op symbols + − * /."""
        return getattr(self, self.BINARY[op])(a, b)

    def call(self, name, a):
        """``name(a)`` for a tape's function name (sin, cos, exp, log, tanh, atan, sqrt, abs)."""
        return getattr(self, name)(a)


ops = IntervalOps()
"""The one IntervalOps: what `robots.tape.replay` computes with to replay a tape on boxes."""
