"""mkdocs hook: the built site reads from disk and offline, and points into the repository.

- ``on_config``: the footer names the version (``pyproject.toml``'s ``project.version``).
- ``on_page_content``: every mention of a file or folder of the repository written as code
  (``examples/plants/arm2.toml``) becomes a link to it under ``repo_url`` (a link, not a request:
  nothing is loaded from there). Mentions inside a link or a code block are left as they are.
- ``on_post_page``: links to a folder of the site (the logo's ``..``) name its ``index.html``, which a
  browser opens from disk (a folder would show as a file listing).
- ``on_post_template``: the 404 page, which mkdocs writes with links from the site's root
  (``/psmc-cosim/...``, right on a server, broken from disk), gets links relative to itself, and so
  does the theme's configuration on it (the search's base and worker).
"""
from __future__ import annotations

import re
import tomllib
from pathlib import Path
from urllib.parse import urlsplit

ROOT = Path(__file__).resolve().parents[2]
TOP_FILES = {"README.md", "LICENSE", "pyproject.toml", "mkdocs.yml", "CHANGELOG.md", "CITATION.cff"}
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


def link_repo_files(content, repo_url):
    base = repo_url.rstrip("/")

    def link(m):
        if m.group(1):
            return m.group(1)
        found = repo_path(m.group(2))
        if found is None:
            return m.group(0)
        path, is_dir = found
        return f'<a class="psmc-repo-file" href="{base}/{"tree" if is_dir else "blob"}/main/{path}"><code>{m.group(2)}</code></a>'

    return SKIP_OR_CODE.sub(link, content)


def on_page_content(content, page, config, files):
    return link_repo_files(content, config["repo_url"]) if config.get("repo_url") else content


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
