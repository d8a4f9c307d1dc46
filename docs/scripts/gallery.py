"""The gallery's pictures (docs/gallery.md), every one from a real run, all rebuilt by one command:

    python docs/scripts/gallery.py                   # all of them (a few minutes on 2 cores)
    python docs/scripts/gallery.py --only arm2 --only report

- ``sine``: the paper's sine, k = 1e5 and k = 1 (runs docs/scripts/make_figure.py, which writes
  docs/assets/sine_tracking.png and docs/measured/sine_tracking.md);
- ``arm2``, ``arm3``: ``psmc simulate sine --plant examples/plants/armN.toml``, q against q_d and
  the tracking error per joint;
- ``ur5``: example-robot-data's UR5 through ``psmc plant import`` (h = 1e-4 s, the model's masses 20 % high,
  as benchmarks/bench_robots.py imports it) with its default gains, the sine per joint;
- ``sweep``: ``psmc sweep examples/sweep.toml``, the heat map of max |e1| over (c1, c2);
- ``pareto``: ``psmc tune docs/scripts/gallery/pareto.toml`` (16 NSGA-II trials), the trials and
  their Pareto front;
- ``report``: ``psmc report --quick``, screenshots of the explorable report in headless chromium: its
  top (the claims table) and each figure of the paper's Figs. 2-9 once drawn (``report_fig2.png``,
  ``report_fig3.png``, ``report_fig4.png``, ``report_fig5.png``, ``report_figs6-7.png``, ``report_figs8-9.png``).

The pictures go to docs/assets/gallery/ (``sine``: docs/assets/); the runs' files to a temporary
folder (``--work DIR`` keeps them). The FMUs are built on first use, as every command does.
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "docs" / "assets" / "gallery"
ARM_STEP, ARM_STOP = 1e-5, 4.0   # h <= D/P: at 1e-4 s the arms' default gains do not track


def psmc(work, *args):
    """Run ``psmc ARGS`` from this checkout in ``work``; fails loudly on a non-zero exit."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    started = time.perf_counter()
    subprocess.run([sys.executable, "-m", "psmc_cosim.cli", *map(str, args)], cwd=work, env=env, check=True)
    print(f"  psmc {' '.join(map(str, args[:3]))} ... {time.perf_counter() - started:.0f} s", flush=True)


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"figure.dpi": 110, "font.size": 9, "axes.grid": True, "grid.alpha": 0.3})
    return plt


def sine(work):
    subprocess.run([sys.executable, str(ROOT / "docs" / "scripts" / "make_figure.py")], check=True,
                   env=dict(os.environ, PYTHONPATH=str(ROOT)))


def arm(work, name, spec=None, step=ARM_STEP, title=None):
    """The sine per joint of ``spec`` (default examples/plants/NAME.toml) at ``step``: docs/assets/gallery/NAME_tracking.png."""
    import pandas as pd

    csv = work / f"{name}.csv"
    spec = spec or ROOT / "examples" / "plants" / f"{name}.toml"
    psmc(work, "simulate", "sine", "--plant", spec, "--step", step, "--stop", ARM_STOP,
         "--record-every", max(1, round(1e-3 / step)), "--engine", "container", "--out", csv)
    df = pd.read_csv(csv, index_col=0)
    joints = sorted({c.split("[", 1)[1].rstrip("]") for c in df.columns if c.startswith("plant.q[")}, key=int)
    plt = pyplot()
    fig, axes = plt.subplots(2, len(joints), figsize=(3.6 * len(joints), 4.6), sharex=True, squeeze=False)
    t = df.index.to_numpy()
    for i, j in enumerate(joints):
        q, qd = df[f"plant.q[{j}]"].to_numpy(), df[f"reference.q_d[{j}]"].to_numpy()
        axes[0, i].plot(t, qd, color="#9ca3af", lw=3, label="q_d")
        axes[0, i].plot(t, q, color="#1d4ed8", lw=1, label="q")
        axes[0, i].set_title(f"joint {j}")
        axes[1, i].plot(t, q - qd, color="#b91c1c", lw=0.8)
        axes[1, i].set_xlabel("t [s]")
    axes[0, 0].set_ylabel("q [rad]")
    axes[1, 0].set_ylabel("e1 = q − q_d [rad]")
    axes[0, 0].legend(loc="lower right")
    fig.suptitle(title or f"examples/plants/{name}.toml: the sine per joint, h = {step:g} s")
    fig.tight_layout()
    fig.savefig(OUT / f"{name}_tracking.png")
    plt.close(fig)


def ur5(work):
    """example-robot-data's UR5 imported with its default gains at h = 1e-4 s, the model's link masses
    20 % high (as benchmarks/bench_robots.py measures it): the sine per joint."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_robots import import_spec

    spec = import_spec(work, "UR5", 1e-4)
    arm(work, "ur5", spec, 1e-4, "UR5 from its URDF, default gains of psmc plant import (h = 1e-4 s, model masses +20 %)")


def sweep(work):
    import numpy as np
    import pandas as pd

    psmc(work, "sweep", ROOT / "examples" / "sweep.toml", "--out", work / "sweep.parquet", "--workers", 2)
    rows = pd.read_parquet(work / "sweep.parquet")
    table = rows.pivot_table(index="controller.c2", columns="controller.c1", values="max_e1", aggfunc="max")
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.6, 3.4))
    image = ax.imshow(np.log10(table.to_numpy()), cmap="viridis", aspect="auto", origin="lower")
    ax.set_xticks(range(len(table.columns)), [f"{c:g}" for c in table.columns])
    ax.set_yticks(range(len(table.index)), [f"{c:g}" for c in table.index])
    ax.set_xlabel("controller.c1 [1/s²]")
    ax.set_ylabel("controller.c2 [1/s]")
    ax.grid(False)
    for (r, c), value in np.ndenumerate(table.to_numpy()):   # dark text on viridis's light end, white on its dark end
        light = image.norm(np.log10(value)) > 0.55
        ax.text(c, r, f"{value:.2g}", ha="center", va="center", color="black" if light else "white", fontsize=8)
    fig.colorbar(image, label="log10 max |e1| [m], worst of the draws")
    ax.set_title("examples/sweep.toml: max |e1| after 0.5 s")
    fig.tight_layout()
    fig.savefig(OUT / "sweep_heatmap.png")
    plt.close(fig)


def pareto(work):
    import pandas as pd

    out = work / "pareto.parquet"
    for stale in work.glob("pareto.parquet*"):
        shutil.rmtree(stale) if stale.is_dir() else stale.unlink()
    psmc(work, "tune", ROOT / "docs" / "scripts" / "gallery" / "pareto.toml", "--out", out, "--workers", 2)
    trials = pd.read_parquet(out)
    x, y = _objective_columns(trials)
    done = trials.dropna(subset=[x, y])
    front = _front(done[[x, y]].to_numpy())
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.6, 3.6))
    ax.scatter(done[x], done[y], s=14, color="#9ca3af", label="trials")
    best = done.iloc[front].sort_values(x)
    ax.plot(best[x], best[y], "o-", color="#b91c1c", ms=5, label="Pareto front")
    ax.set_yscale("log")
    ax.set_xlabel("gap: peak force after the jump [N]")
    ax.set_ylabel("sine: max |e1| after 1 s [m]")
    ax.legend()
    ax.set_title(f"docs/scripts/gallery/pareto.toml: {len(done)} trials (NSGA-II)")
    fig.tight_layout()
    fig.savefig(OUT / "tune_pareto.png")
    plt.close(fig)


def _objective_columns(trials):
    """The two objectives' columns of a tune's trials (the gap's peak force, the sine's max_e1)."""
    if not {"gap.peak_u", "sine.max_e1"} <= set(trials.columns):
        raise SystemExit(f"gallery: the trials have no gap.peak_u and sine.max_e1 columns: {list(trials.columns)}")
    return "gap.peak_u", "sine.max_e1"


def _front(points):
    """Indices of the points no other point dominates (both objectives minimized)."""
    return [i for i, p in enumerate(points)
            if not any((o <= p).all() and (o < p).any() for j, o in enumerate(points) if j != i)]


# Each figure of the report's sections on the paper's figures (their headings "Fig. 4: ...", "Figs. 6-7: ..."):
# the picture's name from the plot's own title where it names one figure ("Fig. 2: position"), else from its section.
FIGURES_JS = """
return Array.from(document.querySelectorAll('figure.psmc-figure')).map((fig, i) => {
  let h = fig.previousElementSibling;
  while (h && h.tagName !== 'H2') h = h.previousElementSibling;
  const data = fig.querySelector('script.psmc-plot-data');
  return [i, h ? h.textContent : '', data ? JSON.parse(data.textContent).title : ''];
});"""


def figure_names(figures):
    """{figure index: picture name} of the report's figures of the paper (Figs. 2-9), from
    [(index, section heading, plot title)]: ``report_fig2.png`` or ``report_figs6-7.png``."""
    import re

    names = {}
    for index, heading, title in figures:
        section = re.match(r"Figs?\. (\d+(?:-\d+)?):", heading)
        if not section:
            continue
        own = re.match(r"Fig\. (\d+):", title)
        number = own.group(1) if own else section.group(1)
        names[index] = f"report_fig{'s' if '-' in number else ''}{number}.png"
    return names


def report(work):
    """The quick report in headless chromium (selenium, as tests/test_browser.py drives it): the top of
    the page (report.png) and each figure of the paper's Figs. 2-9 once drawn (``figure_names``)."""
    page = work / "quick.html"
    psmc(work, "report", "--quick", "--no-progress", "--out", page)
    chromium, driver_path = shutil.which("chromium"), shutil.which("chromedriver")
    if chromium is None or driver_path is None:
        raise SystemExit("gallery: the report's screenshots need chromium and chromium-driver (apt-get install chromium chromium-driver)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--window-size=1280,1500"):
        options.add_argument(arg)
    driver = webdriver.Chrome(service=Service(driver_path), options=options)
    try:
        driver.get(page.as_uri())
        WebDriverWait(driver, 120).until(lambda d: d.execute_script(
            "var p = document.querySelectorAll('.psmc-plot');"
            "return p.length > 0 && Array.prototype.every.call(p, e => e.dataset.ready === 'true');"))
        driver.save_screenshot(str(OUT / "report.png"))
        names = figure_names(driver.execute_script(FIGURES_JS))
        if sorted(names.values()) != sorted(REPORT_FIGURES):
            raise SystemExit(f"gallery: the report's figures of the paper changed: {sorted(names.values())}")
        figures = driver.find_elements(By.CSS_SELECTOR, "figure.psmc-figure")
        for index, name in names.items():
            driver.execute_script("arguments[0].scrollIntoView({block: 'center'})", figures[index])
            figures[index].screenshot(str(OUT / name))
    finally:
        driver.quit()


REPORT_FIGURES = ("report_fig2.png", "report_fig3.png", "report_fig4.png", "report_fig5.png", "report_figs6-7.png",
                  "report_figs8-9.png")


JOBS = {"sine": sine, "arm2": lambda w: arm(w, "arm2"), "arm3": lambda w: arm(w, "arm3"), "sweep": sweep,
        "ur5": ur5, "pareto": pareto, "report": report}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", action="append", choices=sorted(JOBS), help="this picture only (repeatable)")
    parser.add_argument("--work", type=Path, help="keep the runs' files in this folder")
    args = parser.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    work = args.work or Path(tempfile.mkdtemp(prefix="psmc-gallery-"))
    work.mkdir(parents=True, exist_ok=True)
    for name in args.only or JOBS:
        started = time.perf_counter()
        print(f"gallery: {name}", flush=True)
        JOBS[name](work.resolve())
        print(f"gallery: {name} done in {time.perf_counter() - started:.0f} s", flush=True)
    if args.work is None:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
