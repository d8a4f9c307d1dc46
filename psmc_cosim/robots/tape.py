"""Straight-line C from running an algorithm on recorded scalars (operator overloading).

A `Tape` records every arithmetic operation on its `Var`s as one SSA statement
``const double tK = a op b;``, with
- constant folding: an operation on two constants is a constant (the same IEEE operation C
  would perform), x·0 = 0, x·1 = x, x ± 0 = x, 0 − x = −x;
- hash-consing: the same operation on the same operands is the same statement (so the values
  that several derivative passes share are computed once);
- dead-code removal at emission: only statements that an output needs are printed.
`Dual` (value + ε·tangent, ε² = 0) runs on top of Vars for forward-mode derivatives. The cost
of the emitted code is the number of non-trivial operations of the algorithm with the chain's
constants in place: zero entries of axes and rotations disappear.
"""
from __future__ import annotations

import math


class Var:
    """A recorded scalar: a constant (``const`` is a float) or a statement of ``tape``."""
    __slots__ = ("tape", "index", "const")

    def __init__(self, tape, index=None, const=None):
        self.tape, self.index, self.const = tape, index, const

    def _op(self, op, other):
        if isinstance(other, Dual):
            return NotImplemented
        return self.tape.op(op, self, self.tape.lift(other))

    def key(self):
        return ("c", self.const) if self.const is not None else ("v", self.index)

    def __add__(self, other):
        return self._op("+", other)

    def __radd__(self, other):
        return self.tape.op("+", self.tape.lift(other), self)

    def __sub__(self, other):
        return self._op("-", other)

    def __rsub__(self, other):
        return self.tape.op("-", self.tape.lift(other), self)

    def __mul__(self, other):
        return self._op("*", other)

    def __rmul__(self, other):
        return self.tape.op("*", self.tape.lift(other), self)

    def __neg__(self):
        return self.tape.op("-", self.tape.lift(0.0), self)

    def code(self):
        if self.const is not None:
            return repr(self.const) if self.const >= 0 else f"({self.const!r})"
        return self.tape.names[self.index]


class Tape:
    """The recorded statements; ``input(name)`` makes a Var read from a C expression."""

    def __init__(self):
        self.statements = []      # (op, a, b) with a, b Vars, or ("in", text, None)
        self.names = []
        self.seen = {}

    def lift(self, x):
        return x if isinstance(x, Var) else Var(self, const=float(x))

    def _new(self, key):
        if key in self.seen:
            return Var(self, self.seen[key])
        self.statements.append(key)
        self.names.append(f"t{len(self.names)}")
        self.seen[key] = len(self.statements) - 1
        return Var(self, self.seen[key])

    def input(self, text):
        return self._new(("in", text, None))

    def op(self, op, a, b):
        if a.const is not None and b.const is not None:
            x, y = a.const, b.const
            return self.lift(x + y if op == "+" else x - y if op == "-" else x * y)
        if op == "*":
            for u, w in ((a, b), (b, a)):
                if u.const == 0.0:
                    return self.lift(0.0)
                if u.const == 1.0:
                    return w
        if op in "+-" and b.const == 0.0:
            return a
        if op == "+" and a.const == 0.0:
            return b
        if op in "+*" and a.const is None and b.const is None and a.index > b.index:
            a, b = b, a           # commutative: one order only (hash-consing)
        return self._new((op, a.key(), b.key()))

    def call(self, name, a):
        """``name(a)`` for a function of <math.h> (sin, cos); folded on a constant."""
        if a.const is not None:
            return self.lift(getattr(math, name)(a.const))
        return self._new((name, a.key(), None))

    def emit(self, outputs, indent="    "):
        """C statements for {C lvalue: Var or number}: the live SSA statements, then the outputs."""
        outputs = {k: self.lift(v) for k, v in outputs.items()}
        live = [False] * len(self.statements)
        stack = [v.index for v in outputs.values() if v.const is None]
        while stack:
            i = stack.pop()
            if live[i]:
                continue
            live[i] = True
            op, a, b = self.statements[i]
            for key in (a, b) if op != "in" else ():
                if key is not None and key[0] == "v":
                    stack.append(key[1])
        lines = []
        for i, (op, a, b) in enumerate(self.statements):
            if not live[i]:
                continue
            if op == "in":
                expr = a
            elif b is None:
                expr = f"{op}({self._text(a)})"
            else:
                expr = f"{self._text(a)} {op} {self._text(b)}"
            lines.append(f"{indent}const double {self.names[i]} = {expr};")
        lines += [f"{indent}{target} = {value.code()};" for target, value in outputs.items()]
        return lines, sum(live)

    def _text(self, key):
        kind, value = key
        return self.names[value] if kind == "v" else (repr(value) if value >= 0 else f"({value!r})")


class Dual:
    """value + ε·tangent over any scalar type (floats or Vars)."""
    __slots__ = ("v", "d")

    def __init__(self, v, d=0.0):
        self.v, self.d = v, d

    def __add__(self, o):
        return Dual(self.v + o.v, self.d + o.d) if isinstance(o, Dual) else Dual(self.v + o, self.d)

    __radd__ = __add__

    def __sub__(self, o):
        return Dual(self.v - o.v, self.d - o.d) if isinstance(o, Dual) else Dual(self.v - o, self.d)

    def __rsub__(self, o):
        return Dual(o - self.v, -self.d)

    def __mul__(self, o):
        return Dual(self.v * o.v, self.v * o.d + self.d * o.v) if isinstance(o, Dual) else Dual(self.v * o, self.d * o)

    __rmul__ = __mul__

    def __neg__(self):
        return Dual(-self.v, -self.d)


def sin(x):
    """sin of a float, a Var (recorded) or a Dual."""
    if isinstance(x, Dual):
        return Dual(sin(x.v), cos(x.v) * x.d)
    return x.tape.call("sin", x) if isinstance(x, Var) else math.sin(x)


def cos(x):
    if isinstance(x, Dual):
        return Dual(cos(x.v), -(sin(x.v) * x.d))
    return x.tape.call("cos", x) if isinstance(x, Var) else math.cos(x)
