"""Straight-line programs from running an algorithm on recorded scalars (operator overloading),
and their replay on any scalar type.

Recording. A `Tape` records every arithmetic operation on its `Var`s as one SSA statement
``tK = a op b`` (op one of +, -, *, or sin, cos of one operand), with
- constant folding: an operation on two constants is a constant (the same IEEE operation C
  would perform), x·0 = 0, x·1 = x, x ± 0 = x, 0 − x = −x;
- hash-consing: the same operation on the same operands is the same statement (so the values
  that several derivative passes share are computed once);
- dead-code removal: only statements that an output needs are emitted or replayed.
`Dual` (value + ε·tangent, ε² = 0) runs on top of Vars (or floats) for forward-mode derivatives.
A `Recording` is a tape with its named outputs ({C lvalue: Var}).

Emission. ``Recording.emit()`` prints the live statements as C (``const double tK = a op b;``),
then one assignment per output. The cost of the emitted code is the number of non-trivial
operations of the algorithm with the constants in place: zero entries of axes and rotations
disappear.

Replay. ``replay(recording, inputs, ops=FLOAT_OPS)`` runs the same live statements, in the same
order, on values of any type: ``inputs`` maps each input's text (``"q[0]"``) to a value, and the
result maps each output's name to its value. A scalar type plugs in through an `Ops` namespace:
- its values support ``a + b``, ``a - b`` and ``a * b`` (the tape records no division and no
  square root; negation is recorded as 0 − x);
- ``ops.sin(x)``, ``ops.cos(x)``;
- ``ops.const(c)``: the value of a recorded constant ``c``, a float (the double the C holds; an
  interval type may widen it to enclose the decimal the constant came from). Every operand
  reaches the type through ``const`` or ``inputs``, so it never has to mix with floats.
`FLOAT_OPS` (math: the same IEEE operations as the emitted C, so a float replay gives the C's
numbers), `NUMPY_OPS` (arrays: many states in one replay) and `DUAL_OPS` (`Dual`s over floats or
arrays: forward derivatives of a recording without them) are given; an interval type brings its
own, e.g. ``Ops(sin=iv.sin, cos=iv.cos, const=iv.point)``.
"""
from __future__ import annotations

import math
import operator
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np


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

    def live(self, outputs):
        """[bool] per statement: whether one of ``outputs`` (Vars) needs it."""
        live = [False] * len(self.statements)
        stack = [v.index for v in outputs if v.const is None]
        while stack:
            i = stack.pop()
            if live[i]:
                continue
            live[i] = True
            op, a, b = self.statements[i]
            for key in (a, b) if op != "in" else ():
                if key is not None and key[0] == "v":
                    stack.append(key[1])
        return live

    def emit(self, outputs, indent="    "):
        """C statements for {C lvalue: Var or number}: the live SSA statements, then the outputs."""
        outputs = {k: self.lift(v) for k, v in outputs.items()}
        live = self.live(outputs.values())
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
    """sin of a float (math's), a Var (recorded), a Dual or a numpy array."""
    if isinstance(x, Dual):
        return Dual(sin(x.v), cos(x.v) * x.d)
    if isinstance(x, Var):
        return x.tape.call("sin", x)
    return math.sin(x) if isinstance(x, float | int) else np.sin(x)


def cos(x):
    """cos of a float (math's), a Var (recorded), a Dual or a numpy array."""
    if isinstance(x, Dual):
        return Dual(cos(x.v), -(sin(x.v) * x.d))
    if isinstance(x, Var):
        return x.tape.call("cos", x)
    return math.cos(x) if isinstance(x, float | int) else np.cos(x)


@dataclass(frozen=True)
class Ops:
    """How a replay computes on one scalar type (module docstring): ``sin`` and ``cos`` of a
    value, and ``const``, the value of a recorded constant (a float); ``enter`` and ``leave`` (None: as they are)
    convert the inputs and the outputs (to and from the type the steps compute on)."""
    sin: Callable
    cos: Callable
    const: Callable = float
    enter: Callable | None = None
    leave: Callable | None = None


FLOAT_OPS = Ops(math.sin, math.cos)
NUMPY_OPS = Ops(np.sin, np.cos)
DUAL_OPS = Ops(sin, cos)

_CODES = {"+": 0, "-": 1, "*": 2, "sin": 3, "cos": 4}


@dataclass(frozen=True)
class Program:
    """The live statements of some outputs, numbered for a replay: slots 0.. hold the constants,
    then the inputs, then one slot per step (code of `_CODES`, operand slots), in order."""
    constants: tuple        # floats
    inputs: tuple           # input texts
    steps: tuple            # (code, a, b); b is None for sin, cos
    outputs: tuple          # (name, slot)


@dataclass
class Recording:
    """A tape and its named outputs {name: Var or number}: the C it emits and what a replay runs."""
    tape: Tape
    outputs: dict
    programs: dict = field(default_factory=dict, repr=False)

    def emit(self, indent="    "):
        """The C statements and the statement count (`Tape.emit`)."""
        return self.tape.emit(self.outputs, indent)

    def program(self, names=None):
        """The `Program` of the outputs ``names`` (default: all), made once."""
        names = tuple(self.outputs) if names is None else tuple(names)
        if names not in self.programs:
            self.programs[names] = _program(self.tape, {k: self.tape.lift(self.outputs[k]) for k in names})
        return self.programs[names]


def _program(tape, outputs):
    live = tape.live(outputs.values())
    constants = {}            # (value, sign) -> slot: 0.0 and -0.0 kept apart
    for i, (op, a, b) in enumerate(tape.statements):
        for key in (a, b) if live[i] and op != "in" else ():
            if key is not None and key[0] == "c":
                constants.setdefault(_exact(key[1]), len(constants))
    for v in outputs.values():
        if v.const is not None:
            constants.setdefault(_exact(v.const), len(constants))
    inputs = [i for i, (op, _, _) in enumerate(tape.statements) if live[i] and op == "in"]
    slot_of = {i: len(constants) + k for k, i in enumerate(inputs)}

    def slot(key):
        return constants[_exact(key[1])] if key[0] == "c" else slot_of[key[1]]

    steps = []
    for i, (op, a, b) in enumerate(tape.statements):
        if live[i] and op != "in":
            steps.append((_CODES[op], slot(a), None if b is None else slot(b)))
            slot_of[i] = len(constants) + len(inputs) + len(steps) - 1
    return Program(constants=tuple(c for c, _ in constants), inputs=tuple(tape.statements[i][1] for i in inputs),
                   steps=tuple(steps), outputs=tuple((name, constants[_exact(v.const)] if v.const is not None
                                                      else slot_of[v.index]) for name, v in outputs.items()))


def _exact(c):
    return c, math.copysign(1.0, c)


def replay(recording, inputs, ops=FLOAT_OPS, names=None):
    """{output name: value} of ``recording`` (or of its outputs ``names``) run on ``inputs``
    ({input text: value}) with the scalar type of ``ops`` (module docstring)."""
    program = recording.program(names)
    enter = ops.enter or (lambda v: v)
    values = [ops.const(c) for c in program.constants] + [enter(inputs[text]) for text in program.inputs]
    binary = (operator.add, operator.sub, operator.mul)
    unary = (None, None, None, ops.sin, ops.cos)
    append = values.append
    for code, a, b in program.steps:
        append(binary[code](values[a], values[b]) if b is not None else unary[code](values[a]))
    leave = ops.leave or (lambda v: v)
    return {name: leave(values[slot]) for name, slot in program.outputs}
