"""``psmc report --quick``: a self-contained HTML file whose numbers come from the co-simulation."""
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from psmc_cosim.analysis import metrics
from psmc_cosim.report import bound_claims, faults, measure, paper_claims, plant_claims, records, render, shared_claims
from psmc_cosim.report.format import FORMULAS_TEX
from psmc_cosim.cosim import scenarios
from psmc_cosim.cli import main

CHROMIUM = shutil.which("chromium")
# Chromium's own background services (time sync, updates, accounts): not requests of the page.
BROWSER_SERVICES = re.compile(r"^https?://[^/]*(google\.com|googleapis\.com|gstatic\.com)/")
DUFFING = Path(__file__).parents[1] / "examples" / "plants" / "duffing.toml"


def _claim_rows(html):
    """[(claim, where, how, number, verdict)] of the claims table (cells as HTML)."""
    table = html[html.index('id="claims-table"'):]
    table = table[:table.index("</table>")]
    rows = re.findall(r"<tr>(.*?)</tr>", table, flags=re.S)[1:]
    return [tuple(re.findall(r"<td[^>]*>(.*?)</td>", r, flags=re.S)) for r in rows]


def test_report_contains_the_claims_table_and_every_figure(quick_report):
    html = quick_report.read_text()
    assert 'id="claims-table"' in html
    for fig in ("Figs. 2-3", "Fig. 4", "Fig. 5", "Figs. 6-7", "Figs. 8-9"):
        assert f"<h2>{fig}" in html
    assert html.count("<svg") >= 6
    assert "sha-256" in html.lower() and "Quick mode" in html
    assert re.search(r'(src|href)\s*=\s*"(https?:)?//', html) is None  # nothing to fetch


def test_report_has_the_robustness_section_from_the_sweep_specs(quick_report):
    """--quick: the first runs of each spec in psmc_cosim/sweeps/, two gain heatmaps, (k, h), the Monte Carlo."""
    from psmc_cosim.report import robustness

    html = quick_report.read_text()
    section = html[html.index('id="robustness"'):html.index('id="faults"')]
    assert section.count("<svg") == 4  # the (c1, c2) maps of both gain specs, (k, h), the Monte Carlo histogram
    n = robustness.QUICK_RUNS
    rows = dict(re.findall(r"<tr><td>(.*?)</td><td>(.*?)</td></tr>", section))
    assert rows["Monte Carlo runs"] == str(n) and rows["within B"].endswith(f"of {n}")
    assert all(robustness.spec_path(name).exists() for name in robustness.SPECS)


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
        outcome = measure.outcome(run, quick=True, fmu_dir=fmu_dir)
        rows[k] = bound_claims.s_bound_rows(outcome, quick=True)
    assert rows[1e5]["sup_s"] > 1e3 * rows[1.0]["sup_s"]
    assert rows[1e5]["sup_s"] == pytest.approx(1e5 * 1e-5, rel=0.2)  # order k h after reaching
    assert all(r["holds"] for r in rows.values())


def test_bound_check_marks_a_violated_bound(fmu_dir):
    """With the sampled bound computed for a smaller k than the run used, the run exceeds B."""
    run = scenarios.Run("k1e5", "sine", 0.3, 0.3)
    outcome = measure.outcome(run, quick=True, fmu_dir=fmu_dir)
    row = bound_claims.s_bound_rows(outcome, quick=True)
    assert row["holds"]
    from psmc_cosim.analysis import bounds
    wrong_B = bounds.sampled_bound(run.step, 1e3, 1.0, row["W"] / 100)  # the figures of a k = 1e3 design
    assert row["sup_s"] > wrong_B


def test_report_writes_its_formulas_as_mathml(quick_report):
    """Every formula cell (how measured, metrics, the bound's derivation) is MathML, none is left as ASCII."""
    html = quick_report.read_text()
    rows = _claim_rows(html)
    assert len(rows) == len(paper_claims.PAPER_CHECKS)  # one claim per check, the faults included
    assert all("<math" in how for _, _, how, _, _ in rows)
    metrics_table = html[html.index('id="metrics-table"'):]
    cells = re.findall(r'<td class="formula">(.*?)</td>', metrics_table[:metrics_table.index("</table>")], flags=re.S)
    assert len(cells) == len(metrics.FORMULAS) and all(c.startswith("<math") for c in cells)
    assert set(FORMULAS_TEX) == set(metrics.FORMULAS)
    derivation = html[html.index('id="derivation"'):html.index('id="s-bounds"')]
    assert derivation.count("<math") > 20 and "<pre>" not in derivation
    ascii_formulas = [*metrics.FORMULAS.values(), faults.RECOVERY_FORMULA, "B = max(k h + W, (W - k h)/(lambda h))",
                      "kappa ||g||_1", "sup |d|, vs", "ds/dt = -k sgn(s)", "(P/m_hat) dx4/dt"]
    from markupsafe import escape
    assert [f for f in ascii_formulas if str(escape(f)) in html] == []


def test_checks_are_two_lists_of_small_functions():
    assert paper_claims.PAPER_CHECKS[0] is plant_claims.GENERIC_CHECKS[0] is shared_claims.hurwitz_m
    assert bound_claims.bound_e1 in set(paper_claims.PAPER_CHECKS) & set(plant_claims.GENERIC_CHECKS)
    # the same claim on s in both; the plant report's check adds its section of s and u
    assert bound_claims.sampled_bound_s in paper_claims.PAPER_CHECKS
    assert plant_claims.sampled_bound_s_and_surface in plant_claims.GENERIC_CHECKS
    assert not any(c.__name__.startswith("fig") for c in plant_claims.GENERIC_CHECKS)
    assert [c.__name__ for c in paper_claims.PAPER_CHECKS if c.__name__.startswith("fig")] == [
        "fig_2_3_tracking", "fig_4_chattering", "fig_5_gap", "fig_6_square_overshoot", "fig_7_square_settling",
        "fig_8_9_control_chattering"]


def test_the_package_exports_write_report_and_its_modules_stay_modules():
    """``report.measure`` and ``report.faults`` are the modules, not functions of theirs re-exported over them."""
    import types

    import psmc_cosim.report as package
    assert package.__all__ == ["write_report"] and package.write_report is render.write_report
    assert isinstance(package.measure, types.ModuleType) and package.measure is measure
    assert isinstance(package.faults, types.ModuleType) and package.faults is faults


def test_plant_report_has_the_generic_claims_only(tmp_path, fmu_dir, capsys):
    """``report --plant duffing.toml --quick``: the generic checks on the spec's FMUs, no Fig. claims."""
    out = tmp_path / "duffing.html"
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(render, "DEFAULT_BUILD_DIR", fmu_dir)
        assert main(["report", "--plant", str(DUFFING), "--quick", "--no-progress", "--out", str(out)]) == 0
    html = out.read_text()
    rows = _claim_rows(html)
    assert len(rows) == len(plant_claims.GENERIC_CHECKS)
    assert all(v in (records.HOLDS, records.CHANGED, records.FAILS) for *_, v in rows)
    assert all("<math" in how for _, _, how, _, _ in rows)
    assert not any("Fig." in where or "Fig." in claim for claim, where, *_ in rows)
    assert "<h2>Fig" not in html and "Duffing" in html[:html.index('id="claims"')]
    assert "no paper figure claims" in html
    assert "DuffingPSMC" in html and re.search(r'(src|href)\s*=\s*"(https?:)?//', html) is None
    printed = capsys.readouterr().out
    assert printed.count("\n") == len(rows) + 1 and "Fig." not in printed


def test_the_report_imports_neither_python_control_nor_matplotlib_before_its_runs():
    """They take about a second to import: measure._warm_up imports them while the workers run
    (a plant spec's premise table imports plants.premises, and so python-control, only then)."""
    code = "import sys, psmc_cosim.report; print(sorted({'control', 'matplotlib'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
