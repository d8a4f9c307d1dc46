"""The explorable pages in a real browser: Debian's chromium driven by selenium through
chromium-driver, the network off (DevTools' offline emulation) and every request recorded
(DevTools' performance log). The quick report and a sweep page load without a console error, every
interactive plot (.psmc-plot) is drawn, zooming into a full-rate window shows every step of it, and
the sweep's heatmap labels contrast with their cells by at least WCAG's 4.5:1 on the rendered pixels.
"""
import io
import json
import math
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from psmc_cosim.report import measure, plotted
from psmc_cosim.sweep import html as sweep_html
from psmc_cosim.sweep import spec

from chromium import CHROMIUM, DRIVER, offline_driver
MISSING = "Debian's chromium and chromium-driver are not installed (.ci/run installs them)"
UNDER_CI = os.environ.get("CI") == "true"
pytestmark = pytest.mark.skipif((CHROMIUM is None or DRIVER is None) and not UNDER_CI, reason=MISSING)
MAX_BYTES = 5 * 1024 * 1024
EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "sweep.toml"


@pytest.fixture(scope="session", autouse=True)
def _browser_installed():
    """A missing chromium or chromium-driver skips (pytestmark), but fails under CI=true: CI must
    run these. Session scope: this runs before the session's quick report is built."""
    if CHROMIUM is None or DRIVER is None:
        pytest.fail(f"CI must run the browser tests: {MISSING}")


@pytest.fixture(scope="module")
def browser():
    pytest.importorskip("selenium.webdriver")
    driver = offline_driver("--window-size=1250,1000", "--force-device-scale-factor=2")
    yield driver
    driver.quit()


def _open(driver, path):
    """Load ``path`` and wait until every .psmc-plot is drawn; returns (requested URLs, console messages)."""
    from selenium.webdriver.support.ui import WebDriverWait

    driver.get_log("performance")
    driver.get_log("browser")
    driver.get(path.as_uri())
    WebDriverWait(driver, 60).until(lambda d: d.execute_script(
        "var p = document.querySelectorAll('.psmc-plot');"
        "return p.length > 0 && Array.prototype.every.call(p, e => e.dataset.ready === 'true' || e.dataset.ready === 'error');"))
    events = [json.loads(e["message"])["message"] for e in driver.get_log("performance")]
    urls = [m["params"]["request"]["url"] for m in events if m["method"] == "Network.requestWillBeSent"]
    return urls, driver.get_log("browser")


def _states(driver):
    return driver.execute_script("return Array.prototype.map.call(document.querySelectorAll('.psmc-plot'), e => e.dataset.ready);")


@pytest.fixture(scope="module")
def opened_report(browser, quick_report):
    return _open(browser, quick_report)


def test_report_loads_offline_with_every_plot_drawn(browser, quick_report, opened_report):
    urls, console = opened_report
    assert console == []
    assert urls == [quick_report.as_uri()]  # the page itself, nothing else: no script, style, font or image fetched
    states = _states(browser)
    assert len(states) >= 10 and set(states) == {"true"}
    exact = browser.execute_script(
        "return Array.prototype.map.call(document.querySelectorAll('.psmc-plot'), e => e.psmc.series.map(s => s.exact)).flat();")
    assert len(exact) >= 25 and all(exact)  # every time series' overview is of every step (plotted.PLOTTED)
    assert quick_report.stat().st_size <= MAX_BYTES


def _plot_after(driver, heading):
    """The id of the first .psmc-plot after the <h2> starting with ``heading``."""
    return driver.execute_script("""
        var h = Array.prototype.find.call(document.querySelectorAll('h2'), e => e.textContent.startsWith(arguments[0]));
        var p = Array.prototype.find.call(document.querySelectorAll('.psmc-plot'),
                                          e => h.compareDocumentPosition(e) & Node.DOCUMENT_POSITION_FOLLOWING);
        return p.id;""", heading)


def _zoom(driver, plot_id, a, b):
    """Set the plot's x-range to [a, b] as a drag does (uPlot's setScale; the view is redrawn on
    the next task), then read the x-range and the points of each series inside it."""
    import time

    driver.execute_script("document.getElementById(arguments[0]).psmc.uplot.setScale('x', {min: arguments[1], max: arguments[2]});",
                          plot_id, a, b)
    time.sleep(0.2)
    return driver.execute_script("""
        var p = document.getElementById(arguments[0]).psmc;
        return {x: [p.uplot.scales.x.min, p.uplot.scales.x.max], counts: p.labels.map((_, k) => p.count(k)),
                labels: p.labels};""", plot_id)


def _marks(driver, plot_id):
    return driver.execute_script("return document.getElementById(arguments[0]).psmc.marks;", plot_id)


@pytest.mark.parametrize("heading, mark, keys", [
    ("Figs. 8-9", "steady stretch", ("sine_smc", "sine", "sine_k1")),
    ("Fig. 5", "jump: gap end", ("gap_psmc", "gap_pid", "gap_psmc_c2_200")),
])
def test_zoom_into_a_window_shows_every_step(browser, opened_report, heading, mark, keys):
    """Each series of the plot holds every step of the window: (t1 - t0) / h + 1 points, h the runs' step."""
    plot_id = _plot_after(browser, heading)
    window = next(m for m in _marks(browser, plot_id) if mark in m["label"])
    runs = {r.key: r for r in measure.all_runs(quick=True)}
    h = {runs[k].step for k in keys}
    assert len(h) == 1
    h = h.pop()
    view = _zoom(browser, plot_id, window["t0"], window["t1"])
    assert view["x"] == pytest.approx([window["t0"], window["t1"]])
    assert view["x"][1] - view["x"][0] < 0.01  # a few milliseconds
    steps = round((window["t1"] - window["t0"]) / h) + 1
    assert steps == plotted.WINDOW_STEPS + 1
    assert len(view["counts"]) >= len(keys) and set(view["counts"]) == {steps}, view


def test_overview_is_the_exact_envelope_of_every_step(browser, opened_report):
    """Figs. 8-9's overview of each run's u (the Envelope FMU's min and max per column) equals, on
    every column inside the full-rate window, the min and max of that column's recorded steps."""
    plot_id = _plot_after(browser, "Figs. 8-9")
    checked = browser.execute_script("""
        var out = [];
        document.getElementById(arguments[0]).psmc.series.forEach(function (s) {
            var e = s.env, w = s.windows.find(w => w.label.indexOf("steady") >= 0);
            for (var c = 0; c < e.lo.length; c++) {
                var ta = e.t0 + c * e.dt, tb = ta + e.dt, lo = Infinity, hi = -Infinity, n = 0;
                if (ta < w.t0 - 1e-12 || tb > w.t1 + 1e-12) continue;
                for (var i = 0; i < w.v.length; i++) {
                    var t = w.t0 + i * w.h;
                    if (t >= ta - 1e-12 && t < tb - 1e-12) { lo = Math.min(lo, w.v[i]); hi = Math.max(hi, w.v[i]); n++; }
                }
                out.push([s.label, n, e.lo[c], lo, e.hi[c], hi]);
            }
        });
        return out;""", plot_id)
    assert {label for label, *_ in checked} == {"u, SMC (c = 100, k = 1)", "u, PSMC k = 1e5", "u, PSMC k = 1"}
    for label, n, env_lo, lo, env_hi, hi in checked:
        assert n >= 100 and (env_lo, env_hi) == (lo, hi), (label, n, env_lo, lo, env_hi, hi)
    assert any(hi - lo > 1e-3 for _, _, _, lo, _, hi in checked)  # a band, not a line: the chattering


def test_double_click_resets_and_legend_toggles(browser, opened_report):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    plot_id = _plot_after(browser, "Fig. 5")
    element = browser.find_element(By.ID, plot_id)
    over = element.find_element(By.CSS_SELECTOR, ".u-over")
    full = browser.execute_script("var p = document.getElementById(arguments[0]).psmc; return [p.xmin, p.xmax];", plot_id)
    browser.execute_script("arguments[0].scrollIntoView({block: 'center'});", element)
    width = over.size["width"]
    ActionChains(browser).move_to_element_with_offset(over, -width // 4, 0).click_and_hold() \
        .move_by_offset(width // 10, 0).release().perform()  # a real drag over a tenth of the width
    zoomed = _zoom_state(browser, plot_id)
    assert zoomed[1] - zoomed[0] < 0.2 * (full[1] - full[0])
    ActionChains(browser).double_click(over).perform()
    assert _zoom_state(browser, plot_id) == pytest.approx(full)
    legend = element.find_elements(By.CSS_SELECTOR, ".u-legend .u-series")[1]
    legend.click()
    assert browser.execute_script("return document.getElementById(arguments[0]).psmc.uplot.series[1].show;", plot_id) is False
    legend.click()
    assert browser.execute_script("return document.getElementById(arguments[0]).psmc.uplot.series[1].show;", plot_id) is True


def _zoom_state(driver, plot_id):
    import time

    time.sleep(0.2)
    return driver.execute_script("var u = document.getElementById(arguments[0]).psmc.uplot; return [u.scales.x.min, u.scales.x.max];",
                                 plot_id)


@pytest.fixture(scope="module")
def sweep_page(tmp_path_factory):
    """The sweep page of examples/sweep.toml for made-up rows whose metrics span their colour
    maps (the page's rendering is under test, not the runs)."""
    sweep = spec.load(EXAMPLE)
    rng = np.random.default_rng(1)
    rows = pd.DataFrame([dict(run=i, **r) for i, r in enumerate(sweep.runs)])
    for m in sweep.metrics:
        rows[m] = rng.uniform(0.0, 1.0, len(rows)) * 10.0 ** rng.integers(-6, 2)
    rows["diverged"], rows["reason"] = False, ""
    return sweep_html.write(tmp_path_factory.mktemp("sweep") / "sweep.html", rows, sweep, "psmc sweep examples/sweep.toml")


def _luminance(rgb):
    c = np.asarray(rgb[:3], dtype=float) / 255.0
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return float(lin @ [0.2126, 0.7152, 0.0722])


def _ratio(a, b):
    la, lb = sorted((_luminance(a), _luminance(b)), reverse=True)
    return (la + 0.05) / (lb + 0.05)


def test_sweep_page_plots_and_heatmap_labels_are_readable(browser, sweep_page):
    """On the screenshot of each heatmap: a label's cell colour is the most common pixel of its box,
    its text colour the pixel that differs most from it; their contrast is >= 4.5:1 on every cell."""
    from PIL import Image
    from selenium.webdriver.common.by import By

    urls, console = _open(browser, sweep_page)
    assert console == [] and urls == [sweep_page.as_uri()]
    assert set(_states(browser)) == {"true"} and len(_states(browser)) == len(spec.load(EXAMPLE).metrics)
    assert sweep_page.stat().st_size <= MAX_BYTES
    ratios = []
    for svg in browser.find_elements(By.CSS_SELECTOR, ".plots svg"):
        labels = svg.find_elements(By.CSS_SELECTOR, "g[id^='heatmap-label-']")
        if not labels:
            continue
        browser.execute_script("arguments[0].scrollIntoView({block: 'center'});", svg)
        shot = Image.open(io.BytesIO(svg.screenshot_as_png)).convert("RGB")
        scale = shot.width / svg.rect["width"]
        for label in labels:
            x, y = label.rect["x"] - svg.rect["x"], label.rect["y"] - svg.rect["y"]
            box = [round(v * scale) for v in (x - 1, y - 1, x + label.rect["width"] + 1, y + label.rect["height"] + 1)]
            pixels = np.asarray(shot.crop(box)).reshape(-1, 3)
            colours, counts = np.unique(pixels, axis=0, return_counts=True)
            cell = colours[np.argmax(counts)]
            text = max(colours, key=lambda c: _ratio(c, cell))
            ratios.append(_ratio(text, cell))
    assert len(ratios) == 6 * len(spec.load(EXAMPLE).metrics)  # 3 x 2 grid cells per heatmap
    assert min(ratios) >= 4.5, sorted(ratios)[:5]
    assert not math.isnan(min(ratios))


def test_ndof_report_draws_every_joints_plots_offline(browser, arm2_report):
    """The arm2 plant report (tests/conftest.py's short one): no request but the page, no console
    error, every plot drawn; each joint's plots are there by name and every series is exact (its
    Envelope2 channel, plotted.PLANT_PLOTTED)."""
    urls, console = _open(browser, arm2_report)
    assert console == [] and urls == [arm2_report.as_uri()]
    states = _states(browser)
    assert len(states) == 10 and set(states) == {"true"}
    titles = browser.execute_script("return Array.prototype.map.call(document.querySelectorAll('.psmc-plot'), "
                                    "e => e.psmc.title || e.getAttribute('aria-label') || '');")
    exact = browser.execute_script(
        "return Array.prototype.map.call(document.querySelectorAll('.psmc-plot'), e => e.psmc.series.map(s => s.exact)).flat();")
    assert len(exact) >= 12 and all(exact)
    text = browser.execute_script("return document.body.innerText;")
    for joint in ("shoulder", "elbow"):
        assert all(f"{joint}: {t}" in text + " ".join(titles) for t in ("position", "tracking error", "sliding variable s", "input u"))
