"""The API reference's entries are complete: every function and method the pages of
docs/reference/api/ show has type hints on its signature and Google-style Args/Returns (and
Raises where it raises a PsmcError itself), and every dataclass field has a description.

The sources are read by griffe and ast (nothing imported), so this runs in a second and needs no
site build. Run as a script it prints the gaps and their count per kind and per module:

    python tests/test_api_docstrings.py [--all]
"""
from __future__ import annotations

import ast
import collections
import functools
import logging
import re
import sys
import textwrap
import unicodedata
from pathlib import Path

import pytest

griffe = pytest.importorskip("griffe")

ROOT = Path(__file__).resolve().parents[1]
API = ROOT / "docs" / "reference" / "api"
sys.path.insert(0, str(ROOT / "docs" / "hooks"))
import api  # noqa: E402  (docs/hooks/api.py: the pages' ::: blocks)
from ascii_maths import ascii_maths as ascii_maths_in  # noqa: E402

# Modules whose entries may still have gaps: empty (every page's entries are complete); a module
# listed here whose gaps are all filled makes the test fail, so the list only shrinks.
GAPS_ALLOWED: set[str] = set()
# Entries that cannot take their sections without breaking tests/test_layout.py's limits (a module at
# 400 lines, a function at 60 counting its docstring): their prose says what the sections would. Empty
# now (the modules at 400 lines were split); a new entry names the limit it meets.
NO_ROOM: set[str] = set()
SKIP_PARAMS = {"self", "cls"}


@functools.cache
def package():
    logging.getLogger("griffe").setLevel(logging.ERROR)     # its notes on missing annotations: this test's job
    return griffe.load("psmc_cosim", search_paths=[str(ROOT)], resolve_aliases=True, resolve_external=False)


def listed():
    """[(module path, object)] of every name the API pages list, in page order."""
    found = []
    for page in sorted(API.glob("*.md")):
        for ident, members in api.blocks(page.read_text(encoding="utf-8")):
            module = package()[ident.split(".", 1)[1]] if "." in ident else package()
            for name in members:
                obj = module[name]
                found.append((ident, obj.final_target if obj.is_alias else obj))
    return found


@functools.cache
def psmc_errors():
    """The names of every PsmcError subclass in the package (by class name)."""
    bases = {}

    def walk(obj):
        for member in obj.members.values():
            if member.is_alias:
                continue
            if member.is_class:
                bases[member.name] = {str(b).rsplit(".", 1)[-1] for b in member.bases}
            if member.is_module or member.is_class:
                walk(member)
    walk(package())
    errors, grew = {"PsmcError"}, True
    while grew:
        new = {name for name, b in bases.items() if b & errors} - errors
        errors |= new
        grew = bool(new)
    return errors


def sections(obj):
    """{kind: [names]} of the Google sections of obj's docstring."""
    if not obj.docstring:
        return {}
    found = collections.defaultdict(list)
    for section in obj.docstring.parse("google", warn_unknown_params=False):
        kind = section.kind.value
        value = section.value
        found[kind] += [getattr(item, "name", "") for item in value] if isinstance(value, list) else [""]
    return found


def body_of(obj):
    """The function's ast node, or None."""
    lines = Path(obj.filepath).read_text(encoding="utf-8").splitlines()[obj.lineno - 1:obj.endlineno]
    try:
        tree = ast.parse(textwrap.dedent("\n".join(lines)))
    except SyntaxError:
        return None
    nodes = [n for n in tree.body if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)]
    return nodes[0] if nodes else None


def own_nodes(node):
    """ast nodes of the function's own body (not of functions or classes nested in it)."""
    stack = list(node.body)
    while stack:
        n = stack.pop()
        yield n
        if not isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda | ast.ClassDef):
            stack.extend(ast.iter_child_nodes(n))


def function_gaps(obj, where=None):
    """[(path, gap)] of a function or method."""
    path, gaps = where or obj.path, []
    if not obj.docstring:
        return [(path, "docstring")]
    if "property" in obj.labels:
        return [(path, "hints")] if obj.returns is None else []
    params = [p for p in obj.parameters if p.name not in SKIP_PARAMS]
    have = sections(obj)
    documented = set(have.get("parameters", [])) | set(have.get("other parameters", []))
    if any(p.name not in documented and f"*{p.name}" not in documented and f"**{p.name}" not in documented
           for p in params):
        gaps.append((path, "args"))
    if any(p.annotation is None for p in params) or (obj.returns is None and obj.name != "__init__"):
        gaps.append((path, "hints"))
    node = body_of(obj)
    if node is None:
        return gaps
    mine = list(own_nodes(node))
    returns = any(isinstance(n, ast.Return) and n.value is not None
                  and not (isinstance(n.value, ast.Constant) and n.value.value is None) for n in mine)
    yields = any(isinstance(n, ast.Yield | ast.YieldFrom) for n in mine)
    if (returns or yields) and not ({"returns", "yields"} & set(have)) and obj.name != "__init__":
        gaps.append((path, "returns"))
    raised = {n.exc.func.id if isinstance(n.exc, ast.Call) and isinstance(n.exc.func, ast.Name) else None
              for n in mine if isinstance(n, ast.Raise) and n.exc is not None}
    if raised & psmc_errors() and "raises" not in have:
        gaps.append((path, "raises"))
    return gaps


def is_dataclass(obj):
    return any("dataclass" in str(d.value) for d in obj.decorators) or \
        any(str(b).rsplit(".", 1)[-1] == "NamedTuple" for b in obj.bases)


def class_gaps(obj):
    if not obj.docstring:
        return [(obj.path, "docstring")]
    gaps = []
    attributes = set(sections(obj).get("attributes", []))
    if is_dataclass(obj):
        for name, member in obj.members.items():
            if member.is_attribute and not name.startswith("_") and "ClassVar" not in str(member.annotation) \
                    and member.annotation is not None and not member.docstring and name not in attributes:
                gaps.append((member.path, "field"))
    for name, member in obj.members.items():
        if member.is_alias or not member.is_function:
            continue
        if name == "__init__" and is_dataclass(obj):   # griffe's own, made of the fields (described above)
            continue
        if name == "__init__":   # merged into the class: its Args in the class docstring
            init = function_gaps(member, obj.path)
            merged = set(sections(obj).get("parameters", []))
            params = [p.name for p in member.parameters if p.name not in SKIP_PARAMS]
            init = [g for g in init if g[1] != "docstring"]
            if not member.docstring:
                if any(p not in merged for p in params):
                    init.append((obj.path, "args"))
                if any(p.annotation is None for p in member.parameters if p.name not in SKIP_PARAMS):
                    init.append((obj.path, "hints"))
            gaps += init
        elif not name.startswith("_"):
            gaps += function_gaps(member)
    return gaps


def gaps():
    """[(module, path, gap)] of every listed function, method and dataclass field."""
    found = []
    for module, obj in listed():
        if obj.is_function:
            found += [(module, *g) for g in function_gaps(obj)]
        elif obj.is_class:
            found += [(module, *g) for g in class_gaps(obj)]
    return found


def test_listed_functions_have_hints_args_returns_and_fields_descriptions():
    found = [(m, p, g) for m, p, g in gaps() if p not in NO_ROOM]
    modules = {module for module, _, _ in found}
    assert modules <= GAPS_ALLOWED, "\n".join(f"{p}: {g}" for m, p, g in found if m not in GAPS_ALLOWED)
    done = GAPS_ALLOWED - modules
    assert not done, f"no gaps left, drop from GAPS_ALLOWED: {sorted(done)}"
    stale = NO_ROOM - {p for _, p, _ in gaps()}
    assert not stale, f"complete now, drop from NO_ROOM: {sorted(stale)}"


def shown_docstrings():
    """{object path: (file relative to the checkout, docstring)} of every docstring the API pages show:
    each listed module's, each listed name's and, for a class, its public members'."""
    found = {}

    def add(obj):
        obj = obj.final_target if obj.is_alias else obj
        if obj.path in found:
            return
        if obj.docstring:
            found[obj.path] = (Path(obj.filepath).relative_to(ROOT).as_posix(), obj.docstring.value)
        if obj.is_class:
            for name, member in obj.members.items():
                if not name.startswith("_"):
                    add(member)

    for page in sorted(API.glob("*.md")):
        for ident, members in api.blocks(page.read_text(encoding="utf-8")):
            module = package()[ident.split(".", 1)[1]] if "." in ident else package()
            add(module)
            for name in members:
                add(module[name])
    return found


# Maths, outside $...$, $$...$$, code spans and fenced blocks: Greek letters, combining accents (q̇, M̂) and
# the letters with them (ĝ, ẋ), the mathematical operators (≤ ≥ ≻ ∂ ∞ − √ ∑), · × ± ‖, fractions, super-
# and subscripts (², ₁, ᵀ, ⁻¹). Dashes, ellipses and arrows are prose.
NOT_MATHS = re.compile(r"```.*?```|\$\$.*?\$\$|\$[^$]*\$|``.*?``|`[^`]*`", re.S)
MATHS_CHAR = re.compile("[\u0370-\u03ff\u0300-\u036f\u2200-\u22ff\u00b7\u00d7\u00b1\u00b2\u00b3\u00b9\u00bc-\u00be"
                        "\u2070-\u209f\u1d2c-\u1d6a\u2016\u2150-\u215e]")


def unicode_maths(text):
    """The maths characters of ``text`` outside LaTeX and code (a letter with an accent counts by its accent)."""
    prose = unicodedata.normalize("NFD", NOT_MATHS.sub(" ", text))
    return MATHS_CHAR.findall(prose)


def test_api_docstrings_write_maths_as_latex():
    """docs/hooks/maths.py typesets $...$ as MathML; maths written in Unicode shows as plain text."""
    found = collections.defaultdict(list)
    for path, (filename, text) in shown_docstrings().items():
        if unicode_maths(text):
            found[filename].append(f"{path}: {''.join(sorted(set(unicode_maths(text))))}")
    assert not found, "maths in Unicode outside $...$ (write LaTeX):\n" + "\n".join(x for v in found.values() for x in v)


def test_the_maths_finder_sees_unicode_outside_latex_and_code():
    assert unicode_maths("W_i = sup |((C2 + J2)·d)_i| and q̇, λ_min ≤ 0, M̂ ≻ 0, x²") == \
        ["\u00b7", "\u0307", "\u03bb", "\u2264", "\u0302", "\u227b", "\u00b2"]
    assert unicode_maths(r"$\dot q \le 0$, `λ ≤ 1`, ``M̂``, $$\sum$$ and Gauss–Seidel… (a → b)") == []
    assert unicode_maths("```text\nλ ≤ 0\n```\nafter") == []
    assert unicode_maths("ĝ") == ["\u0302"]


# Maths in ASCII (tests/ascii_maths.py's rules) in the prose of a docstring: its text and its sections'
# descriptions, outside $...$, code spans, fenced and indented code blocks and doctest examples.
# Files whose shown docstrings still hold ASCII maths, for their owners to convert (the helpers of this
# round do not edit them): a file listed here whose ASCII maths is gone makes the test fail, so the list
# only shrinks. `python tests/test_api_docstrings.py --ascii` prints what is left.
ASCII_PENDING: set[str] = set()


def prose_of(docstring):
    """The prose of a docstring: its text sections and its items' descriptions, without code."""
    parts = []
    for section in griffe.Docstring(docstring).parse("google", warn_unknown_params=False):
        value = section.value
        if section.kind.value == "examples":
            continue
        if section.kind.value == "text":
            parts.append(value)
        elif isinstance(value, list):
            parts += [getattr(item, "description", "") or "" for item in value]
        else:
            parts.append(getattr(value, "description", "") or "")
    return "\n".join(NOT_MATHS.sub(" ", part) for part in parts)


def ascii_maths(docstring):
    """[(kind, text)] of the ASCII maths in the prose of ``docstring``."""
    return ascii_maths_in(prose_of(docstring))


def ascii_findings():
    """{file: [entry: found]} of the shown docstrings with ASCII maths."""
    found = collections.defaultdict(list)
    for path, (filename, text) in shown_docstrings().items():
        if hits := ascii_maths(text):
            found[filename].append(f"{path}: {', '.join(repr(h) for _, h in hits)}")
    return found


def test_api_docstrings_write_no_ascii_maths():
    """A formula in ASCII (``t >= t0``, ``n x n``) shows as plain text; as $...$ it is typeset."""
    found = ascii_findings()
    new = {f: v for f, v in found.items() if f not in ASCII_PENDING}
    assert not new, "maths in ASCII outside $...$ (write LaTeX):\n" + "\n".join(x for v in new.values() for x in v)
    done = ASCII_PENDING - set(found)
    assert not done, f"no ASCII maths left, drop from ASCII_PENDING: {sorted(done)}"


def test_the_ascii_maths_finder_sees_formulas_and_spares_prose():
    doc = """At each point t_k = t0 + k h, with 0 <= p < n, lo > hi and an n x n matrix (4.4x the error, x^2, |q|),
    A sin(2 pi f t) with f >> 1/window.

    Args:
        x: The value, >= 1.

    Examples:
        >>> a == b
    """
    kinds = [k for k, _ in ascii_maths(textwrap.dedent(doc))]
    assert kinds.count("comparison") == 3 and kinds.count("relation") >= 3, kinds
    assert {"product", "factor", "power", "function", "absolute value"} <= set(kinds), kinds
    prose = """Reference -> PSMC -> Plant, a <- b, in rad/s, $t \\ge t_0$, ``lo <= hi``, `n = 1`.

    A TOML example:

        stop = 2.0   # s
        "plant.m0" = {scale = [0.7, 1.3]}

    Gauss–Seidel (default); 1e-5 s; Fig. 2; ``k = 1`` as code.
    """
    assert ascii_maths(textwrap.dedent(prose)) == []
    assert ascii_maths("Fig. 2 with k = 1.") == [("relation", "k = 1")]


def test_the_gap_finder_finds_gaps(tmp_path):
    """A function without Args, hints or Returns, and a dataclass field without a description."""
    source = '''
import dataclasses
from psmc_cosim.errors import ParameterError


def bare(x, y: int = 1):
    """Sum.

    Args:
        y: One.
    """
    if x < 0:
        raise ParameterError("x")
    return x + y


def full(x: float) -> float:
    """Twice.

    Args:
        x: A number.

    Returns:
        2 x.
    """
    return 2 * x


@dataclasses.dataclass
class Pair:
    """A pair.

    Attributes:
        a: The first.
    """

    a: int
    b: int
    c: int = 0
    """The third."""
'''
    (tmp_path / "sample.py").write_text(source, encoding="utf-8")
    module = griffe.visit("sample", filepath=tmp_path / "sample.py", code=source)
    assert sorted(g for _, g in function_gaps(module["bare"])) == ["args", "hints", "raises", "returns"]
    assert function_gaps(module["full"]) == []
    assert class_gaps(module["Pair"]) == [("sample.Pair.b", "field")]


if __name__ == "__main__" and "--ascii" in sys.argv:
    for filename, entries in sorted(ascii_findings().items()):
        print(filename, *entries, sep="\n  ")
elif __name__ == "__main__":
    found = gaps()
    mine = [g for g in found if "--all" in sys.argv or (g[0] not in GAPS_ALLOWED and g[1] not in NO_ROOM)]
    for _, path, gap in mine:
        print(f"{gap:9s} {path}")
    print("by kind:", dict(collections.Counter(g for _, _, g in mine)))
    print("by module:", dict(collections.Counter(m for m, _, _ in mine)))
    print("functions/classes with a gap:", len({p for _, p, _ in mine}), "gaps:", len(mine))
