"""``psmc report --quick``: a self-contained HTML file whose numbers come from the co-simulation."""
import re
import shutil
import subprocess

import pytest

from psmc_cosim import report, scenarios
from psmc_cosim.cli import main

CHROMIUM = shutil.which("chromium")
# Chromium's own background services (time sync, updates, accounts): not requests of the page.
BROWSER_SERVICES = re.compile(r"^https?://[^/]*(google\.com|googleapis\.com|gstatic\.com)/")


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory, fmu_dir):
    out = tmp_path_factory.mktemp("report") / "validation.html"
    with pytest.MonkeyPatch.context() as mp:  # the session's FMUs, not the repo's build/
        mp.setattr(report, "DEFAULT_BUILD_DIR", fmu_dir)
        assert main(["report", "--quick", "--no-progress", "--out", str(out)]) == 0
    return out


def test_report_contains_the_claims_table_and_every_figure(quick_report):
    html = quick_report.read_text()
    assert 'id="claims-table"' in html
    for fig in ("Figs. 2-3", "Fig. 4", "Fig. 5", "Figs. 6-7", "Figs. 8-9"):
        assert f"<h2>{fig}" in html
    assert html.count("<svg") >= 6
    assert "sha-256" in html.lower() and "Quick mode" in html
    assert re.search(r'(src|href)\s*=\s*"(https?:)?//', html) is None  # nothing to fetch


@pytest.mark.skipif(CHROMIUM is None, reason="Debian chromium is not installed (.ci/run installs it)")
def test_chromium_opens_the_report_offline(quick_report, tmp_path):
    shot, netlog = tmp_path / "shot.png", tmp_path / "net.json"
    proc = subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         f"--user-data-dir={tmp_path / 'profile'}", "--enable-logging=stderr", "--v=0",
         f"--log-net-log={netlog}", f"--screenshot={shot}", "--window-size=1200,1600",
         quick_report.as_uri()], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    console = [line for line in proc.stderr.splitlines() if "CONSOLE" in line or "Uncaught" in line]
    assert console == []
    urls = set(re.findall(r'"url":"([^"]+)"', netlog.read_text()))
    page_requests = {u for u in urls if not u.startswith("file://") and not BROWSER_SERVICES.match(u)
                     and not u.startswith(("data:", "chrome:", "about:"))}
    assert page_requests == set()
    from PIL import Image
    img = Image.open(shot).convert("L")
    lo, hi = img.getextrema()
    assert hi - lo > 100  # not blank: dark text on a light page
    assert sum(1 for n in img.histogram() if n) > 20  # many grey levels: text and plots


def test_report_numbers_come_from_the_cosimulation(fmu_dir):
    """Changing the switching gain changes the measured sup |s| in the bound table."""
    rows = {}
    for k in (1.0, 1e5):
        run = scenarios.Run(f"k{k:g}", "sine", 0.3, 0.3, overrides={"controller.k": k})
        outcome = report.run_one(run, quick=True, fmu_dir=fmu_dir)
        rows[k] = report.s_bound_rows(outcome, quick=True)
    assert rows[1e5]["sup_s"] > 1e3 * rows[1.0]["sup_s"]
    assert rows[1e5]["sup_s"] == pytest.approx(1e5 * 1e-5, rel=0.2)  # order k h after reaching
    assert all(r["holds"] for r in rows.values())


def test_bound_check_marks_a_violated_bound(fmu_dir):
    """With the sampled bound computed for a smaller k than the run used, the run exceeds B."""
    run = scenarios.Run("k1e5", "sine", 0.3, 0.3)
    outcome = report.run_one(run, quick=True, fmu_dir=fmu_dir)
    row = report.s_bound_rows(outcome, quick=True)
    assert row["holds"]
    from psmc_cosim import bounds
    wrong_B = bounds.sampled_bound(run.step, 1e3, 1.0, row["W"] / 100)  # the figures of a k = 1e3 design
    assert row["sup_s"] > wrong_B
