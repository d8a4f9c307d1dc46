"""The documentation site in a real browser, opened from disk as a reader without a network would:
Debian's chromium driven by selenium through chromium-driver, the network off (DevTools' offline
emulation) and every request recorded (DevTools' performance log). The maths of the concepts pages
and of the claims table is typeset (MathML elements that the browser lays out), the search finds a
page from ``file://``, no page asks for anything outside the site, the API reference is there, the
404 page's links resolve, and the gallery's pictures load.

The site is built here with ``mkdocs build --strict`` (the docs packages, as tests/test_docs.py).
"""
from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest
from chromium import CHROMIUM, DRIVER, offline_driver

ROOT = Path(__file__).resolve().parents[1]
UNDER_CI = os.environ.get("CI") == "true"
MISSING = [m for m in ("mkdocs", "material", "mkdocstrings", "selenium") if importlib.util.find_spec(m) is None]
if CHROMIUM is None or DRIVER is None:
    MISSING.append("Debian's chromium and chromium-driver")
if MISSING and not UNDER_CI:
    pytest.skip(f"not installed: {', '.join(MISSING)} (.ci/run installs them)", allow_module_level=True)

PAGES = ("index.html", "concepts/controller.html", "concepts/bounds.html", "guides/claims.html",
         "reference/api/index.html", "reference/api/cosim.html", "gallery.html", "404.html")


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    assert not MISSING, f"CI must run the site tests: {', '.join(MISSING)} missing"
    out = tmp_path_factory.mktemp("site")
    env = dict(os.environ, PYTHONPATH=str(ROOT), NO_MKDOCS_2_WARNING="1")
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    return out


@pytest.fixture(scope="module")
def browser():
    driver = offline_driver("--window-size=1280,1000")
    yield driver
    driver.quit()


def _open(driver, path):
    """Load ``path`` (a file of the site) and wait for the theme's script; returns the URLs it requested."""
    from selenium.webdriver.support.ui import WebDriverWait

    driver.get_log("performance")
    driver.get_log("browser")
    driver.get(path.as_uri())
    WebDriverWait(driver, 30).until(lambda d: d.execute_script("return document.readyState === 'complete'"))
    events = [json.loads(e["message"])["message"] for e in driver.get_log("performance")]
    return [m["params"]["request"]["url"] for m in events if m["method"] == "Network.requestWillBeSent"]


def test_no_page_requests_anything_outside_the_site(site, browser):
    outside = {}
    for page in PAGES:
        urls = _open(browser, site / page)
        assert any(u.endswith(".js") for u in urls), (page, urls)   # the log did record this page's requests
        leaving = [u for u in urls if not (u.startswith("file://") or u.startswith(("data:", "blob:", "about:")))]
        # every script, stylesheet, image and icon named on the page is a relative path into the site
        named = browser.execute_script(
            "return Array.from(document.querySelectorAll('[src], link[rel~=stylesheet], link[rel~=icon]'))"
            ".map(e => e.getAttribute('src') || e.getAttribute('href'))")
        leaving += [n for n in named if urlsplit(n).scheme or n.startswith("/")]
        if leaving:
            outside[page] = leaving
    assert not outside, outside


def test_maths_is_typeset_on_the_concepts_pages_and_the_claims_table(site, browser):
    for page, at_least in (("concepts/controller.html", 20), ("concepts/bounds.html", 10), ("concepts/ndof.html", 8)):
        _open(browser, site / page)
        # MathML the browser lays out: a <math> element with a real box, and no LaTeX left as text
        sizes = browser.execute_script(
            "return Array.from(document.querySelectorAll('article math')).map(m => m.getBoundingClientRect().width)")
        assert len(sizes) >= at_least and all(w > 0 for w in sizes), (page, len(sizes))
        text = browser.execute_script("return document.querySelector('article').innerText")
        assert "\\frac" not in text and "\\(" not in text and "$$" not in text, page
    _open(browser, site / "guides/claims.html")
    rows = browser.execute_script("""
        const table = Array.from(document.querySelectorAll('article table')).find(t => t.innerText.includes('how it is measured'));
        const col = Array.from(table.querySelectorAll('th')).findIndex(th => th.innerText.trim() === 'how it is measured');
        return Array.from(table.querySelectorAll('tbody tr'))
            .map(tr => [tr.cells[0].innerText, tr.cells[col].querySelectorAll('math').length]);
    """)
    typeset = {claim: n for claim, n in rows if n}
    assert len(rows) >= 10 and len(typeset) >= 8, rows
    for claim in ("PSMC tracks the sine closely (error too small to see)", "s is uniformly ultimately bounded"):
        assert any(c.startswith(claim) for c in typeset), (claim, rows)


def test_search_finds_a_page_from_disk(site, browser):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    _open(browser, site / "index.html")
    box = WebDriverWait(browser, 10).until(lambda d: d.find_element(By.CSS_SELECTOR, "input.md-search__input"))
    WebDriverWait(browser, 20).until(lambda d: box.is_displayed() and box.is_enabled())
    box.click()   # on a wide window the header's search box is shown: focusing it opens the search
    box.send_keys("sliding surface")
    WebDriverWait(browser, 20).until(lambda d: d.find_elements(By.CSS_SELECTOR, ".md-search-result__item"))
    links = [a.get_attribute("href") for a in browser.find_elements(By.CSS_SELECTOR, ".md-search-result__item a")]
    assert any("concepts/controller.html" in link for link in links), links
    errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, errors


def test_the_404_page_keeps_the_site_relative(site, browser):
    """mkdocs gives the 404 page root-absolute addresses (site_url's path); from disk they must be relative."""
    _open(browser, site / "404.html")
    config = browser.execute_script("return JSON.parse(document.getElementById('__config').textContent)")
    assert config["base"] == "." and not config["search"].startswith("/"), config
    errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, errors


def test_api_reference_is_there(site, browser):
    _open(browser, site / "reference/api/cosim.html")
    title = browser.execute_script("return document.querySelector('article h1').innerText")
    objects = browser.execute_script("return document.querySelectorAll('article .doc-object, article .doc-heading').length")
    assert title.strip() and objects >= 10, (title, objects)
    nav = browser.execute_script("return Array.from(document.querySelectorAll('.md-nav__link')).map(a => a.innerText.trim())")
    for section in ("Getting started", "Guides", "Concepts", "Reference"):
        assert section in nav, (section, nav)


@pytest.mark.parametrize("area", ["cosim", "plants", "robots", "analysis", "sweep", "tune", "report", "errors"])
def test_api_area_page_opens_with_its_summary_table(site, browser, area):
    """Each area of the API reference: its title, a summary table whose every link lands on an entry
    of the page, the entries' signatures, and the page in the Reference part of the navigation."""
    _open(browser, site / f"reference/api/{area}.html")
    title = browser.execute_script("return document.querySelector('article h1').innerText").replace("¶", "").strip()
    assert title.endswith("API"), title
    links = browser.execute_script(
        "return Array.from(document.querySelectorAll('article table')[0].querySelectorAll('a[href^=\"#\"]'))"
        ".map(a => a.getAttribute('href').slice(1))")
    assert len(links) >= 2, links
    missing = browser.execute_script("return arguments[0].filter(id => !document.getElementById(id))", links)
    assert not missing, missing
    signatures = browser.execute_script("return document.querySelectorAll('article .doc-signature').length")
    assert signatures >= 2, signatures
    nav = browser.execute_script("return Array.from(document.querySelectorAll('.md-nav__link')).map(a => a.innerText.trim())")
    assert title in nav, (title, nav)


@pytest.mark.parametrize("page", ["404.html", "index.html", "concepts/loop.html", "guides/ndof.html"])
def test_links_resolve_to_pages_from_disk(site, browser, page):
    """The 404 page (mkdocs writes it with links from the server's root) and two pages: every link
    into the site opens a file, never a folder listing (the logo's link) or nothing."""
    _open(browser, site / page)
    hrefs = browser.execute_script("return Array.from(document.querySelectorAll('a[href]')).map(a => a.href)")
    local = [h for h in hrefs if h.startswith("file://")]
    assert len(local) >= 20, hrefs
    missing = [h for h in local if not Path(unquote(urlsplit(h).path)).is_file()]
    assert not missing, missing


def test_a_linked_file_opens_from_the_site_folder(site, browser):
    """The n-DOF guide's mention of examples/plants/arm2.toml opens, from disk with the network off, a
    page of the site that shows the file's text, and its link to the file itself is a file there."""
    _open(browser, site / "guides" / "ndof.html")
    href = browser.execute_script(
        "return Array.from(document.querySelectorAll('a.psmc-repo-file'))"
        ".find(a => a.innerText.trim() === 'examples/plants/arm2.toml').href")
    assert href.startswith("file://") and href.endswith("/files/examples/plants/arm2.toml.html"), href
    urls = _open(browser, Path(unquote(urlsplit(href).path)))
    assert all(u.startswith("file://") for u in urls), urls
    shown = browser.execute_script("return document.querySelector('pre').innerText")
    source = (ROOT / "examples" / "plants" / "arm2.toml").read_text(encoding="utf-8")
    assert shown.strip() == source.strip()
    own = browser.execute_script("return document.querySelector('header a[download]').href")
    assert Path(unquote(urlsplit(own).path)).read_text(encoding="utf-8") == source


def test_gallery_pictures_load_and_name_their_script(site, browser):
    _open(browser, site / "gallery.html")
    images = browser.execute_script(
        "return Array.from(document.querySelectorAll('article img')).map(i => [i.getAttribute('src'), i.naturalWidth])")
    assert len(images) >= 6 and all(width > 100 for _, width in images), images
    captions = browser.execute_script("return document.querySelector('article').innerText")
    assert captions.count("docs/scripts/") >= len(images), captions
    footer = browser.execute_script("return document.querySelector('.md-copyright').innerText")
    import tomllib

    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert f"psmc-cosim {version}" in footer, footer


def test_the_source_view_opens_from_disk(site, browser):
    """The header's repository link opens the site's own source view (the project has no public
    address), a folder's mention opens its listing, and the listing's row opens the file's text."""
    _open(browser, site / "guides" / "contributing.html")
    header = browser.execute_script("return document.querySelector('a.md-source').href")
    assert header.startswith("file://") and header.endswith("/files/index.html"), header
    folder = browser.execute_script(
        "return Array.from(document.querySelectorAll('a.psmc-repo-file'))"
        ".find(a => a.innerText.trim().replace(/\\/$/, '') === 'docs/hooks').href")
    urls = _open(browser, Path(unquote(urlsplit(folder).path)))
    assert all(u.startswith("file://") for u in urls), urls
    rows = browser.execute_script("return Array.from(document.querySelectorAll('td a')).map(a => [a.innerText, a.href])")
    hook = dict(rows)["offline.py"]
    _open(browser, Path(unquote(urlsplit(hook).path)))
    shown = browser.execute_script("return document.querySelector('pre').innerText")
    assert shown.strip() == (ROOT / "docs" / "hooks" / "offline.py").read_text(encoding="utf-8").strip()
    crumbs = browser.execute_script("return Array.from(document.querySelectorAll('header a')).map(a => a.href)")
    missing = [c for c in crumbs if not Path(unquote(urlsplit(c).path)).is_file()]
    assert len(crumbs) >= 4 and not missing, crumbs
    _open(browser, Path(unquote(urlsplit(header).path)))
    top = browser.execute_script("return Array.from(document.querySelectorAll('td a')).map(a => a.innerText)")
    assert {"psmc_cosim/", "examples/", "README.md", "pyproject.toml"} <= set(top), top
