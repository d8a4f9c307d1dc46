"""Expressions of a plant spec, parsed without executing anything.

A spec is something users share, so opening one must never run code: sympy's ``sympify``
and ``parse_expr`` call ``eval``. Here the text goes through Python's own parser
(``ast.parse``, which only builds a syntax tree) and every node is checked against a short
list, numbers, declared symbols, ``+ - * / **``, unary minus and calls of listed functions,
before the tree is turned into a sympy expression node by node. Anything else (attribute
access, subscripts, lambdas, comprehensions, strings, keywords, unknown names, exponents
beyond a bound) is refused with a message naming what was found.
"""
from __future__ import annotations

import ast
import math
from typing import TYPE_CHECKING

import sympy

from ..errors import PsmcError

if TYPE_CHECKING:
    from collections.abc import Mapping

MAX_EXPONENT = 64          # |constant exponent| of a power
MAX_LENGTH = 2000          # characters of one expression
"""The most characters one expression may have."""
MAX_NODES = 500            # syntax-tree nodes of one expression
"""The most syntax-tree nodes one expression may have."""

FUNCTIONS = {
    "sin": sympy.sin, "cos": sympy.cos, "tan": sympy.tan, "exp": sympy.exp, "log": sympy.log,
    "sqrt": sympy.sqrt, "abs": sympy.Abs, "sign": sympy.sign, "tanh": sympy.tanh, "atan": sympy.atan,
    "atan2": sympy.atan2, "sinh": sympy.sinh, "cosh": sympy.cosh, "min": sympy.Min, "max": sympy.Max,
}
"""The functions an expression may call, by name, with the sympy function each becomes."""
_ARITY = {"atan2": (2, 2), "min": (2, 8), "max": (2, 8)}
_BINARY = {ast.Add: sympy.Add, ast.Sub: lambda a, b: a - b, ast.Mult: sympy.Mul, ast.Div: lambda a, b: a / b,
           ast.Pow: sympy.Pow}


class ExpressionError(PsmcError):
    """An expression of a spec was refused; the message names what and why."""


def parse(text: str, symbols: Mapping[str, sympy.Symbol]) -> sympy.Expr:
    r"""The sympy expression of a spec's expression, checked node by node before it is built.

    Args:
        text: The expression, at most MAX_LENGTH characters and MAX_NODES syntax nodes.
        symbols: {name: sympy.Symbol} of the names it may use.

    Returns:
        The expression over ``symbols``.

    Raises:
        ExpressionError: A syntax error, an unknown name, a disallowed construct or function, a
            non-finite constant, or a constant exponent beyond $\pm$ MAX_EXPONENT.
    """
    if not isinstance(text, str):
        raise ExpressionError(f"expected an expression as a string, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"expression longer than {MAX_LENGTH} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(f"syntax error at column {exc.offset}: {exc.msg}") from None
    nodes = list(ast.walk(tree))
    if len(nodes) > MAX_NODES:
        raise ExpressionError(f"expression of more than {MAX_NODES} syntax nodes")
    for node in nodes:
        _check(node, symbols)
    return _build(tree.body, symbols)


_ALLOWED = (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Constant, ast.Name, ast.Call, ast.Load,
            ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow, ast.USub, ast.UAdd)


def _describe(node):
    return {ast.Attribute: "attribute access", ast.Subscript: "subscript", ast.Lambda: "lambda",
            ast.Compare: "comparison", ast.BoolOp: "boolean operator", ast.IfExp: "conditional expression",
            ast.ListComp: "comprehension", ast.GeneratorExp: "comprehension", ast.Starred: "star argument",
            ast.keyword: "keyword argument", ast.NamedExpr: "assignment expression"}.get(type(node), type(node).__name__)


def _check(node, symbols):
    if not isinstance(node, _ALLOWED):
        raise ExpressionError(f"{_describe(node)} is not allowed (only numbers, names, + - * / ** and "
                              f"the functions {', '.join(sorted(FUNCTIONS))})")
    if isinstance(node, ast.Constant) and (isinstance(node.value, bool) or not isinstance(node.value, (int, float))):
        raise ExpressionError(f"constant {node.value!r} is not a real number")
    if isinstance(node, ast.Constant) and not (abs(node.value) < 1e300 and math.isfinite(node.value)):
        raise ExpressionError(f"constant {str(node.value)[:20]} is not a finite number below 1e300")
    if isinstance(node, ast.Name) and node.id not in symbols and node.id not in FUNCTIONS:
        raise ExpressionError(f"unknown symbol {node.id!r}; declared: {', '.join(sorted(symbols)) or 'none'}")
    if isinstance(node, ast.Call):
        _check_call(node)
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
        _check_power(node)


def _check_call(node):
    if not isinstance(node.func, ast.Name):
        raise ExpressionError(f"calling {_describe(node.func)} is not allowed (only the listed functions by name)")
    if node.func.id not in FUNCTIONS:
        raise ExpressionError(f"function {node.func.id!r} is not allowed; allowed: {', '.join(sorted(FUNCTIONS))}")
    if node.keywords:
        raise ExpressionError(f"{node.func.id}(): keyword arguments are not allowed")
    lo, hi = _ARITY.get(node.func.id, (1, 1))
    if not lo <= len(node.args) <= hi:
        raise ExpressionError(f"{node.func.id}() takes {lo if lo == hi else f'{lo} to {hi}'} argument(s), "
                              f"got {len(node.args)}")


def _is_power(node):
    node = node.operand if isinstance(node, ast.UnaryOp) else node
    return isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow)


def _check_power(node):
    """A constant exponent within ±MAX_EXPONENT, and no power of a power (a**b**c, (a**b)**c),
    whose exact integer value can need more memory than the machine has."""
    if _is_power(node.left) or _is_power(node.right):
        raise ExpressionError("a power of a power (a**b**c or (a**b)**c) is not allowed; write a**(b*c)")
    exponent = node.right.operand if isinstance(node.right, ast.UnaryOp) else node.right
    if isinstance(exponent, ast.Constant) and abs(exponent.value) > MAX_EXPONENT:
        raise ExpressionError(f"exponent {exponent.value!r} is beyond ±{MAX_EXPONENT}")


def _build(node, symbols):
    if isinstance(node, ast.Constant):
        return sympy.Integer(node.value) if isinstance(node.value, int) else sympy.Float(repr(node.value), 17)
    if isinstance(node, ast.Name):
        if node.id not in symbols:
            raise ExpressionError(f"function {node.id!r} used without arguments")
        return symbols[node.id]
    if isinstance(node, ast.UnaryOp):
        operand = _build(node.operand, symbols)
        return -operand if isinstance(node.op, ast.USub) else operand
    if isinstance(node, ast.BinOp):
        return _BINARY[type(node.op)](_build(node.left, symbols), _build(node.right, symbols))
    return FUNCTIONS[node.func.id](*(_build(a, symbols) for a in node.args))
