"""The source view the site carries (used by docs/hooks/offline.py, not a hook itself): the checkout's
files as pages of the site, so that a page's mention of ``examples/plants/arm2.toml`` or of
``psmc_cosim/intervals/`` opens from disk and offline. The project has no public address to link to.

Under ``files/`` in the built site:

- ``files/index.html`` and ``files/FOLDER/index.html``: a folder's listing, its subfolders and files
  with their sizes, each linked (a file to its page; a file of which no copy is made is named, with
  why);
- ``files/PATH.html``: a file's text, with the copy of the file itself, ``files/PATH``, beside it,
  for a UTF-8 text of at most ``COPY_LIMIT`` bytes outside ``NOT_COPIED`` (the fuzzer's inputs).

The files are those git tracks in the checkout (``git ls-files``; without git, the files under the
checkout less the hidden, generated and built ones), plus any the pages name.
"""
from __future__ import annotations

import html
import shutil
import subprocess
from pathlib import Path
from urllib.parse import quote

ROOT = Path(__file__).resolve().parents[2]
FILES = "files"                      # the site's folder of the source view
COPY_LIMIT = 256_000                 # bytes: a larger file is listed, not copied
NOT_COPIED = ("tests/fuzz/corpus/",)  # listed only: thousands of fuzzer inputs
NEVER = {"site", "build", ".git", "__pycache__", "node_modules"}   # never in the view (built or generated)
STYLE = ("body{font-family:system-ui,sans-serif;margin:0;color:#222}header,footer{padding:.6em 1em;background:#f3f3f6}"
         "pre{margin:0;padding:1em;overflow:auto;font:13px/1.45 ui-monospace,monospace}footer{font-size:12px;color:#555}"
         "table{border-collapse:collapse;margin:1em}td{padding:.15em 1em .15em 0;font:14px ui-monospace,monospace}"
         "td.size{text-align:right;color:#555}td.note{font-family:system-ui,sans-serif;color:#555}")


def in_view(path):
    """True when the repository path ``path`` may be part of the view (not built, generated or hidden)."""
    parts = path.split("/")
    return not (set(parts) & NEVER) and not any(p.endswith(".egg-info") for p in parts) and \
        not any(p.startswith(".") and p not in (".ci", ".gitignore") for p in parts)


def tracked_files(root=ROOT):
    """The repository paths of the checkout's files: git's tracked files, or without git every file not hidden or built."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=root, capture_output=True, check=True, timeout=60).stdout
        paths = [p for p in out.decode("utf-8", "surrogateescape").split("\0") if p]
    except (OSError, subprocess.SubprocessError):
        paths = [p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()]
    return sorted(p for p in paths if in_view(p) and (root / p).is_file())


def copied(path):
    """True when the view holds a copy of the repository file ``path``: a UTF-8 text of at most COPY_LIMIT bytes."""
    target = ROOT / path
    if path.startswith(NOT_COPIED) or not target.is_file() or target.stat().st_size > COPY_LIMIT:
        return False
    try:
        target.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        return False
    return True


def href(path, is_dir):
    """The site-relative address of the view of the repository path ``path`` (a file or a folder)."""
    if is_dir:
        return f"{FILES}/{quote(path)}/index.html" if path else f"{FILES}/index.html"
    if copied(path):
        return f"{FILES}/{quote(path)}.html"
    folder, _, name = path.rpartition("/")
    return f"{href(folder, True)}#{quote(name)}"


def _page(title, up, crumbs, body, version):
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1">
<title>{html.escape(title)} · psmc-cosim</title>
<style>{STYLE}</style>
</head><body>
<header><a href="{up}index.html">psmc-cosim</a> · {crumbs}</header>
{body}
<footer>The repository's <code>{html.escape(title)}</code> as it was when the site was built (psmc-cosim {version}).</footer>
</body></html>
"""


def _crumbs(path, up):
    """The links of ``path``'s folders, from the view's top (``up`` leads to the site's root)."""
    parts = path.split("/") if path else []
    links = [f'<a href="{up}{FILES}/index.html">files</a>']
    for i, part in enumerate(parts[:-1]):
        links.append(f'<a href="{up}{href("/".join(parts[:i + 1]), True)}">{html.escape(part)}</a>')
    if parts:
        links.append(f"<code>{html.escape(parts[-1])}</code>")
    return " / ".join(links)


def file_page(path, version):
    """The HTML page of the copy of ``path``: its text, a link to the file itself, its folders and the site's home."""
    up = "../" * (path.count("/") + 1)
    name = path.rsplit("/", 1)[-1]
    own = f' · <a href="{quote(name)}" download>the file</a>'
    text = html.escape((ROOT / path).read_text(encoding="utf-8"))
    return _page(path, up, _crumbs(path, up) + own, f"<pre><code>{text}</code></pre>", version)


def folder_page(folder, folders, files, version):
    """The HTML listing of ``folder`` ("" the top): its subfolders' and files' names (and sizes), linked."""
    up = "../" * (folder.count("/") + 2 if folder else 1)
    rows = [f'<tr><td><a href="{quote(name)}/index.html">{html.escape(name)}/</a></td><td></td><td></td></tr>'
            for name in folders]
    for name in files:
        path = f"{folder}/{name}" if folder else name
        size = f"{(ROOT / path).stat().st_size:,} B"
        if copied(path):
            rows.append(f'<tr id="{html.escape(name)}"><td><a href="{quote(name)}.html">{html.escape(name)}</a></td>'
                        f'<td class="size">{size}</td><td></td></tr>')
        else:
            why = "the fuzzer's input" if path.startswith(NOT_COPIED) else \
                f"binary or over {COPY_LIMIT // 1000} kB: not copied into the site"
            rows.append(f'<tr id="{html.escape(name)}"><td>{html.escape(name)}</td><td class="size">{size}</td>'
                        f'<td class="note">{why}</td></tr>')
    empty = "" if rows else "<p>No file of this folder is tracked (its content is generated).</p>"
    body = f"<table>{''.join(rows)}</table>{empty}"
    return _page(folder + "/" if folder else "the checkout", up, _crumbs(folder, up), body, version)


def write_view(site_dir, version, files=(), folders=()):
    """Write the view into ``site_dir``: the tracked files plus ``files`` and ``folders`` (the pages' mentions).

    Returns the number of file pages written."""
    every = sorted(set(tracked_files()) | {f for f in files if (ROOT / f).is_file()})
    listing = {"": (set(), set())}
    for folder in folders:
        listing.setdefault(folder.rstrip("/"), (set(), set()))
    for path in every:
        parts = path.split("/")
        for i in range(len(parts)):
            parent = "/".join(parts[:i])
            listing.setdefault(parent, (set(), set()))
            (listing[parent][0] if i < len(parts) - 1 else listing[parent][1]).add(parts[i])
    for folder in list(listing):   # a mentioned folder's own parents
        parts = folder.split("/") if folder else []
        for i in range(len(parts)):
            listing.setdefault("/".join(parts[:i]), (set(), set()))[0].add(parts[i])
    out = Path(site_dir) / FILES
    for folder, (subfolders, names) in listing.items():
        target = out / folder / "index.html"
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(folder_page(folder, sorted(subfolders), sorted(names), version), encoding="utf-8")
    written = 0
    for path in every:
        if not copied(path):
            continue
        target = out / path
        target.parent.mkdir(parents=True, exist_ok=True)
        if target.name != "index.html":            # the folder's listing keeps that name
            shutil.copyfile(ROOT / path, target)
        target.with_name(target.name + ".html").write_text(file_page(path, version), encoding="utf-8")
        written += 1
    return written

