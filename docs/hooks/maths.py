"""mkdocs hook: the site's maths typeset at build time as MathML, so no page loads a script or a font
to draw an equation and every formula reads offline.

- The pages write LaTeX between ``$ $`` (inline) or ``$$ $$`` (a block); pymdownx.arithmatex in
  generic mode leaves it in ``<span class="arithmatex">\\( \\)</span>`` and
  ``<div class="arithmatex">\\[ \\]</div>``; ``on_page_content`` replaces each with the MathML that
  latex2mathml writes (the library the report uses for its own formulas).
- The claims tables (``docs/measured/claims*.md``, written by ``psmc report``) hold their formulas as
  plain text. ``on_page_markdown`` includes those files itself and rewrites the "how it is measured"
  column as LaTeX: the metric definitions by the report's own pairs (``analysis.metrics.FORMULAS``,
  plain, and the report's ``FORMULAS_TEX``, LaTeX), the other formulas by ``PLAIN_TO_TEX`` below.
  The files stay as the command wrote them.
"""
from __future__ import annotations

import html
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

INLINE = re.compile(r'<span class="arithmatex">\\\((.*?)\\\)</span>', re.S)
BLOCK = re.compile(r'<div class="arithmatex">\\\[(.*?)\\\]</div>', re.S)
TAG = re.compile(r"\\tag\{([^}]*)\}")
CLAIMS_INCLUDE = re.compile(r'^(?P<indent>[ \t]*)--8<-- "(?P<path>docs/measured/claims[\w-]*\.md)"[ \t]*$', re.M)

# The plain-text formulas of the claims tables that are not metric definitions, as LaTeX. Applied
# in this order to the "how it is measured" cell, the text as the table holds it (``\|`` is a pipe).
PLAIN_TO_TEX = (
    (r"max \|q(m_p) - q(m_p = 1)\| / max \|q\|", r"$\max |q(m_p) - q(m_p{=}1)| / \max |q|$"),
    (r"B = max(k h + W, (W - k h)/(lambda h))", r"$B = \max\left(k h + W, \frac{W - k h}{\lambda h}\right)$"),
    (r"kappa \|\|g\|\|_1, kappa = sup \|s + d\|", r"$\kappa \|g\|_1$, $\kappa = \sup |s + d|$"),
    (r"kappa \|\|g\|\|_1", r"$\kappa \|g\|_1$"),
    (r"sup \|s\|", r"$\sup |s|$"),
    (r"sup \|e1\|", r"$\sup |e_1|$"),
    (r"sup \|d\|", r"$\sup |d|$"),
    (r"max \|e1\|", r"$\max |e_1|$"),
    (r"C(p) > 10 C(q)", r"$C(p) > 10\, C(q)$"),
    (r"[t_s, t_f): E = the error q - q_d of largest \|.\| on [t_s, t_f)",
     r"$[t_s, t_f)$: $E$ = the error $q - q_d$ of largest $|\cdot|$ on $[t_s, t_f)$"),
    ("a jump dq_d = -E at t_j = t_f", r"a jump $\Delta q_d = -E$ at $t_j = t_f$"),
    ("for m_p = 1e-3 and 1e3", r"for $m_p = 10^{-3}$ and $10^{3}$"),
    (" of u", " of $u$"),
)


def _table_tex(tex):
    """LaTeX for inside a Markdown table cell: no bare pipe (it would split the cell), and no space
    before a closing $ (arithmatex would not see the formula's end)."""
    tex = tex.replace(r"\|", r"\Vert ").replace("|", r"\vert ")
    return re.sub(r"\$([^$]+)\$", lambda m: f"${m.group(1).strip()}$", tex)


def _tex_number(text):
    """1e+06 as 10^{6}, 2.5e-3 as 2.5 \\cdot 10^{-3}; other numbers as they are."""
    mantissa, _, exponent = text.lower().partition("e")
    if not exponent:
        return text
    power = f"10^{{{int(exponent)}}}"
    return power if float(mantissa) == 1 else f"{mantissa} \\cdot {power}"


def _pairs():
    """(plain text as a table cell holds it, LaTeX for a table cell), longest plain text first."""
    from psmc_cosim.analysis.metrics import FORMULAS

    FORMULAS_TEX = _report_formulas()

    pairs = [(FORMULAS[k].replace("|", r"\|"), FORMULAS_TEX[k]) for k in FORMULAS if k in FORMULAS_TEX]
    pairs.sort(key=lambda p: -len(p[0]))
    return [(plain, _table_tex(tex)) for plain, tex in [*pairs, *PLAIN_TO_TEX]]


def _report_formulas():
    """The report's FORMULAS_TEX, from the module that holds it (report/format.py; report/common.py before
    the package's layout changed)."""
    import importlib

    for name in ("psmc_cosim.report.format", "psmc_cosim.report.common"):
        try:
            return importlib.import_module(name).FORMULAS_TEX
        except (ImportError, AttributeError):
            continue
    raise ImportError("docs/hooks/maths.py: no psmc_cosim.report module holds FORMULAS_TEX")


def _cells(row):
    return re.split(r"(?<!\\)\|", row)


def typeset_claims(text, pairs=None):
    """A claims table (Markdown, as ``psmc report`` writes it) with its "how it is measured" column in LaTeX."""
    pairs = pairs or _pairs()
    lines = text.splitlines()
    if not lines or "how it is measured" not in lines[0]:
        return text
    column = [c.strip() for c in _cells(lines[0])].index("how it is measured")
    out = lines[:2]
    for line in lines[2:]:
        if not line.startswith("|"):
            out.append(line)
            continue
        cells = _cells(line)
        how = cells[column]
        for plain, tex in pairs:
            how = _replace_outside_maths(how, plain, tex)
        how = _replace_outside_maths(how, " <= ", " ≤ ")
        how = _replace_outside_maths(how, "≤ B and", "≤ $B$ and")
        how = _replace_outside_maths(how, "≤", r"$\le$")
        how = re.sub(r"(?<![\w$])t0 = ([\d.]+)", r"$t_0 = \1$", how)
        how = re.sub(r"(?<![\w$\\])k = (\d+(?:\.\d+)?(?:e[-+]?\d+)?)", lambda m: f"$k = {_tex_number(m.group(1))}$", how)
        cells[column] = how
        out.append("|".join(cells))
    return "\n".join(out)


def _replace_outside_maths(text, plain, tex):
    """``text`` with ``plain`` replaced by ``tex`` wherever it is not already inside $ $."""
    parts = re.split(r"(\$[^$]*\$)", text)
    return "".join(p if p.startswith("$") and p.endswith("$") and len(p) > 1 else p.replace(plain, tex) for p in parts)


def on_page_markdown(markdown, page, config, files):
    def include(m):
        text = typeset_claims((ROOT / m["path"]).read_text(encoding="utf-8").strip())
        return "\n".join(m["indent"] + line if line else line for line in text.splitlines())

    return CLAIMS_INCLUDE.sub(include, markdown)


def mathml(tex, display):
    from latex2mathml.converter import convert

    tex = TAG.sub(r"\\qquad (\1)", html.unescape(tex).strip())   # a \tag's number, set apart from the formula
    return convert(tex, display="block" if display else "inline")


TOC_INLINE = re.compile(r"\\\((.*?)\\\)", re.S)


def _typeset_toc(items):
    """A heading's $...$ reaches the table of contents as ``\\( \\)`` text: typeset it there too."""
    for item in items:
        item.title = TOC_INLINE.sub(lambda m: mathml(m.group(1), False), item.title)
        _typeset_toc(item.children)


def on_page_content(content, page, config, files):
    _typeset_toc(page.toc or [])
    content = BLOCK.sub(lambda m: f'<div class="psmc-math">{mathml(m.group(1), True)}</div>', content)
    return INLINE.sub(lambda m: mathml(m.group(1), False), content)
