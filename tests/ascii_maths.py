"""Maths written in ASCII, which shows as plain text where LaTeX ($...$) would be typeset: the rules that
tests/test_api_docstrings.py (the API pages' docstrings) and tests/test_docs.py (the pages' prose) apply
to prose, after they have taken out LaTeX, code and what else is not prose.

A comparison (``<=``, ``>=``, ``==``, ``!=``, ``>>``, ``<<``); a short symbol or number related to
another by ``=``, ``<`` or ``>`` (``n = 1``, ``lo > hi``; never the arrows ``->`` and ``<-``); a
product ``n x n``; a factor ``4.4x``; a power ``x^2``; a function's value ``sin(2 pi f t)``; an
absolute value ``|x|``. Words, units (rad/s), names and numbers stay prose.
"""
from __future__ import annotations

import re

RULES = {
    "comparison": re.compile(r"<=|>=|==|!=|(?<![<>])(?:>>|<<)(?![<>])"),
    "relation": re.compile(r"(?<![\w.'\"/-])[\w.]{1,8} ?(?<![-<>=!])[=<>](?![-<>=]) ?[-+(]?[\w.]"),
    "product": re.compile(r"\b(?:\d+|[A-Za-z]) x (?:\d+|[A-Za-z])\b"),
    "factor": re.compile(r"\b\d+(?:\.\d+)?x\b"),
    "power": re.compile(r"\w\^[\w({-]"),
    "function": re.compile(r"\b(?:sin|cos|tan|exp|log|sqrt|tanh)\((?=[^)]*\w)"),
    "absolute value": re.compile(r"\|[^|\s][^|\n]{0,30}\|"),
}
# A Markdown code block by indentation: lines indented 4 spaces or more after a blank line.
INDENTED_CODE = re.compile(r"(?:^|\n)[ \t]*\n((?:(?: {4,}.*)?\n)*(?: {4,}.*))")


def ascii_maths(prose):
    """[(rule, text)] of the ASCII maths in ``prose`` (LaTeX and code already taken out), in rule order."""
    prose = INDENTED_CODE.sub("\n", prose)
    return [(kind, m.group(0)) for kind, rule in RULES.items() for m in rule.finditer(prose)]
