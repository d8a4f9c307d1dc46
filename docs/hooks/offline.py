"""mkdocs hook: the built site reads from disk and offline, and points into the repository.

- ``on_config``: the footer names the version (``pyproject.toml``'s ``project.version``).
- ``on_page_content``: every mention of a file or folder of the repository written as code
  (``examples/plants/arm2.toml``) becomes a link. A small text file (UTF-8, at most ``COPY_LIMIT``
  bytes: the examples, the benchmarks, the test robots, ``pyproject.toml``, ...) links to its copy
  in the built site, ``files/PATH.html`` (the text on a page that opens from disk and offline, with
  the copy of the file itself, ``files/PATH``, beside it); a folder, or a file of which no copy is
  made, links under ``repo_url`` (a link, not a request: nothing is loaded from there). Mentions
  inside a link or a code block are left as they are.
- ``on_post_build``: the copies of every file a page linked, written into the site.
- ``on_post_page``: links to a folder of the site (the logo's ``..``) name its ``index.html``, which a
  browser opens from disk (a folder would show as a file listing).
- ``on_post_template``: the 404 page, which mkdocs writes with links from the site's root
  (``/psmc-cosim/...``, right on a server, broken from disk), gets links relative to itself, and so
  does the theme's configuration on it (the search's base and worker).
"""
from __future__ import annotations

import html
import re
import shutil
import tomllib
from pathlib import Path
from urllib.parse import urlsplit

ROOT = Path(__file__).resolve().parents[2]
TOP_FILES = {"README.md", "LICENSE", "pyproject.toml", "mkdocs.yml", "CHANGELOG.md", "CITATION.cff"}
COPY_LIMIT = 256_000     # bytes: a larger file is linked in the repository, not copied
FILES = "files"          # the site's folder of the copies
COPIES: set[str] = set()  # the repository paths the pages of this build linked to a copy
SKIP_OR_CODE = re.compile(r"(<a\b.*?</a>|<pre\b.*?</pre>|<h[1-6]\b.*?</h[1-6]>)|<code>([^<\s]+?)</code>", re.S)


def version():
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["version"]


def on_config(config):
    config["copyright"] = f"psmc-cosim {version()} · MIT licence"
    return config


def repo_path(text):
    """The repository path ``text`` names (a trailing slash allowed), or None."""
    path = text.rstrip("/")
    if not path or path.startswith(("/", ".", "~")) or ".." in path or not ("/" in path or path in TOP_FILES):
        return None
    target = ROOT / path
    if not target.exists() or "site" == path.split("/")[0] or "build" == path.split("/")[0]:
        return None
    return path, target.is_dir()


def copied(path):
    """True when the site holds a copy of the repository file ``path``: a UTF-8 text of at most COPY_LIMIT bytes."""
    target = ROOT / path
    if not target.is_file() or target.stat().st_size > COPY_LIMIT:
        return False
    try:
        target.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        return False
    return True


def link_repo_files(content, repo_url, page_url="index.html", copies=None):
    """``content`` with each repository path written as code linked: to its copy in the site
    (relative to the page at ``page_url``; the path added to ``copies``) or, without a copy (or
    ``copies`` None), under ``repo_url``."""
    base = (repo_url or "").rstrip("/")
    up = "../" * page_url.count("/")

    def link(m):
        if m.group(1):
            return m.group(1)
        found = repo_path(m.group(2))
        if found is None:
            return m.group(0)
        path, is_dir = found
        if not is_dir and copies is not None and copied(path):
            copies.add(path)
            return f'<a class="psmc-repo-file" href="{up}{FILES}/{path}.html"><code>{m.group(2)}</code></a>'
        if not base:
            return m.group(0)
        return f'<a class="psmc-repo-file" href="{base}/{"tree" if is_dir else "blob"}/main/{path}"><code>{m.group(2)}</code></a>'

    return SKIP_OR_CODE.sub(link, content)


def on_pre_build(config):
    COPIES.clear()


def on_page_content(content, page, config, files):
    return link_repo_files(content, config.get("repo_url"), page.file.url, COPIES)


def file_page(path, repo_url=None):
    """The HTML page of the copy of ``path``: its text, a link to the file itself and to the site's home."""
    up = "../" * (path.count("/") + 1)
    name = path.rsplit("/", 1)[-1]
    repo = f' · <a href="{repo_url.rstrip("/")}/blob/main/{path}">in the repository</a>' if repo_url else ""
    own = f'<a href="{html.escape(name)}" download>the file</a>'
    text = html.escape((ROOT / path).read_text(encoding="utf-8"))
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1">
<title>{html.escape(path)} · psmc-cosim</title>
<style>body{{font-family:system-ui,sans-serif;margin:0;color:#222}}header,footer{{padding:.6em 1em;background:#f3f3f6}}
pre{{margin:0;padding:1em;overflow:auto;font:13px/1.45 ui-monospace,monospace}}footer{{font-size:12px;color:#555}}</style>
</head><body>
<header><a href="{up}index.html">psmc-cosim</a> / <code>{html.escape(path)}</code> · {own}{repo}</header>
<pre><code>{text}</code></pre>
<footer>A copy of the repository's <code>{html.escape(path)}</code>, made when the site was built (psmc-cosim {version()}).</footer>
</body></html>
"""


def on_post_build(config):
    """The copies of the files the pages linked: ``files/PATH`` (the file) and ``files/PATH.html`` (its page)."""
    out = Path(config["site_dir"]) / FILES
    for path in sorted(COPIES):
        target = out / path
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(ROOT / path, target)
        target.with_name(target.name + ".html").write_text(file_page(path, config.get("repo_url")), encoding="utf-8")


def relative_links(output, prefix):
    """``output`` (a page at the site's root) with ``href``/``src`` values that start with ``prefix`` made relative."""
    pattern = re.compile(r'(\s(?:href|src)=")' + re.escape(prefix) + r'([^"]*)"')
    return pattern.sub(lambda m: f'{m.group(1)}{m.group(2) or "index.html"}"', output)


FOLDER_LINK = re.compile(r'(\shref=")((?:\.\.?/)*\.\.?)/?"')


def index_links(output):
    """``output`` with every link to a folder of the site (``.``, ``..``, ``../..``) sent to its index.html."""
    return FOLDER_LINK.sub(lambda m: f'{m.group(1)}{m.group(2)}/index.html"', output)


def on_post_page(output, page, config):
    return index_links(output)


def on_post_template(output, template_name, config):
    if template_name != "404.html":
        return output
    prefix = urlsplit(config.get("site_url") or "/").path or "/"
    prefix = prefix if prefix.endswith("/") else prefix + "/"
    return index_links(relative_links(relative_config(output, prefix), prefix))


def relative_config(output, prefix):
    """The theme's ``__config`` (its ``base`` and the search worker's path) relative, as on every other page."""
    def fix(m):
        return m.group(0).replace(f'"base": "{prefix}"', '"base": "."').replace(f'": "{prefix}', '": "')

    return re.sub(r'<script id="__config"[^>]*>.*?</script>', fix, output, flags=re.S)
