"""mkdocs hook: the summary table at the top of each API reference page (docs/reference/api/).

A page lists its modules as mkdocstrings blocks, each with the public names it documents::

    ::: psmc_cosim.cosim.master
        options:
          members: [simulate, simulate_to_file]

and holds the marker ``<!-- api-summary -->``. on_page_markdown replaces the marker
with one table: each listed name (linked to its entry below), its kind, and the first sentence
of its docstring, read by griffe from this checkout (nothing imported). The table and the
entries come from the same ``members`` lists, so they cannot disagree; a name without a
docstring shows "(no docstring)" rather than disappearing.
"""
from __future__ import annotations

import functools
import re
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
MARKER = "<!-- api-summary -->"
BLOCK = re.compile(r"^::: (?P<ident>[\w.]+)\n(?P<options>(?:[ ]{4}.*\n|\n(?=[ ]{4}))*)", re.M)


@functools.cache
def _package():
    import griffe

    return griffe.load("psmc_cosim", search_paths=[str(ROOT)], resolve_aliases=False)


def _first_sentence(doc):
    """The docstring's first sentence, on one line (at most about 200 characters)."""
    paragraph = " ".join(doc.strip().split("\n\n", 1)[0].split())
    match = re.search(r"(?<=[.?!])\s+(?=[A-Z`(])", paragraph)
    text = paragraph[:match.start()] if match else paragraph
    if len(text) > 200:
        text = text[:197].rsplit(" ", 1)[0] + " …"
    # A pipe is escaped outside code spans only: inside them the table extension keeps it (and the backslash).
    parts = re.split(r"(`+[^`]*`+)", text)
    return "".join(part if part.startswith("`") else part.replace("|", "\\|") for part in parts)


def _kind(obj):
    if obj.is_class:
        return "exception" if any(str(b).endswith(("Error", "Exception", "Interrupted", "Stopped"))
                                  for b in obj.bases) else "class"
    if obj.is_function:
        return "function"
    return "constant" if obj.name.isupper() else "attribute"


def blocks(markdown):
    """[(module path, [member names])] of a page's ::: blocks, in page order."""
    found = []
    for m in BLOCK.finditer(markdown):
        options = yaml.safe_load(m["options"]) if m["options"].strip() else None
        members = ((options or {}).get("options") or {}).get("members")
        found.append((m["ident"], list(members) if members else []))
    return found


def summary(markdown):
    """The Markdown table of every name the page's blocks list."""
    package = _package()
    rows = ["| Name | Kind | Summary |", "| --- | --- | --- |"]
    for ident, members in blocks(markdown):
        module = package[ident.split(".", 1)[1]] if "." in ident else package
        for name in members:
            obj = module[name]
            doc = obj.docstring.value if obj.docstring else ""
            text = _first_sentence(doc) if doc else "(no docstring)"
            rows.append(f"| [`{name}`][{ident}.{name}] | {_kind(obj)} | {text} |")
    return "\n".join(rows)


def on_page_markdown(markdown, page, **kwargs):
    if MARKER not in markdown:
        return markdown
    return markdown.replace(MARKER, summary(markdown))
