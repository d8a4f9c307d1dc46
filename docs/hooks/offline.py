"""mkdocs hook: the built site reads from disk and offline, and its mentions of files open there.

The project has no public address (no ``site_url``, no ``repo_url`` in mkdocs.yml); the site carries
its own source view instead (docs/hooks/source_view.py: ``files/``, every tracked file of the
checkout it was built from, a listing per folder and the text of each small text file).

- ``on_config``: the footer names the version (``pyproject.toml``'s ``project.version``), and the
  header's repository link (``repo_url``, ``repo_name``) names the source view, ``files/index.html``.
- ``on_page_content``: every mention of a file or folder of the repository written as code
  (``examples/plants/arm2.toml``) becomes a link into the source view, relative to the page: a small
  text file to its page ``files/PATH.html``, a folder to its listing, any other file to its row in
  its folder's listing. Mentions inside a link, a heading or a code block are left as they are.
- ``on_post_build``: the source view written into the site.
- ``on_post_page``: links to a folder of the site (the logo's ``..``) name its ``index.html``, which a
  browser opens from disk (a folder would show as a file listing).
- ``on_post_template``: the 404 page, which mkdocs writes with links from the site's root (``/...``,
  right on a server, broken from disk), gets links relative to itself, and so does the theme's
  configuration on it (the search's base and worker).
"""
from __future__ import annotations

import re
import tomllib
from pathlib import Path
from urllib.parse import urlsplit

import source_view
from source_view import FILES, href

ROOT = Path(__file__).resolve().parents[2]
TOP_FILES = {"README.md", "LICENSE", "pyproject.toml", "mkdocs.yml", "CHANGELOG.md", "CITATION.cff"}
MENTIONED: dict[str, bool] = {}  # the repository paths the pages of this build named: {path: is a folder}
SKIP_OR_CODE = re.compile(r"(<a\b.*?</a>|<pre\b.*?</pre>|<h[1-6]\b.*?</h[1-6]>)|<code>([^<\s]+?)</code>", re.S)


def version():
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["version"]


def on_config(config):
    config["copyright"] = f"psmc-cosim {version()} · MIT licence"
    # Set here, after mkdocs has validated its config (which takes only an absolute address there): the
    # header's link to the source view, relative to each page (docs/overrides/partials/source.html).
    config["repo_url"] = f"{FILES}/index.html"
    config["repo_name"] = "psmc-cosim: the source files"
    return config


def repo_path(text):
    """(The repository path ``text`` names, whether it is a folder), or None (a trailing slash allowed)."""
    path = text.rstrip("/")
    if not path or path.startswith(("/", ".", "~")) or ".." in path or not ("/" in path or path in TOP_FILES):
        return None
    target = ROOT / path
    if not target.exists() or not source_view.in_view(path):
        return None
    return path, target.is_dir()


def link_repo_files(content, page_url="index.html", mentioned=None):
    """``content`` with each repository path written as code linked into the source view, relative to
    the page at ``page_url``; each path linked is added to ``mentioned`` ({path: is a folder})."""
    up = "../" * page_url.count("/")

    def link(m):
        if m.group(1):
            return m.group(1)
        found = repo_path(m.group(2))
        if found is None:
            return m.group(0)
        path, is_dir = found
        if mentioned is not None:
            mentioned[path] = is_dir
        return f'<a class="psmc-repo-file" href="{up}{href(path, is_dir)}"><code>{m.group(2)}</code></a>'

    return SKIP_OR_CODE.sub(link, content)


def on_pre_build(config):
    MENTIONED.clear()


def on_page_content(content, page, config, files):
    return link_repo_files(content, page.file.url, MENTIONED)


def on_post_build(config):
    """The source view: every tracked file, and every file and folder a page named."""
    source_view.write_view(config["site_dir"], version(), files=[p for p, d in MENTIONED.items() if not d],
                           folders=[p for p, d in MENTIONED.items() if d])


def relative_links(output, prefix):
    """``output`` (a page at the site's root) with ``href``/``src`` values that start with ``prefix`` made relative."""
    pattern = re.compile(r'(\s(?:href|src)=")' + re.escape(prefix) + r'(?!/)([^"]*)"')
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
