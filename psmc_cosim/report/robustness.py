"""The report's robustness section: small sweeps, the specs in psmc_cosim/sweeps/ (the same
files ``psmc sweep`` runs), on the report's path (container FMU and Monitor, every step):

* gains_tracking.toml, gains_gap.toml: max |q - q_d| on the sine and the overshoot after the
  jumps of eq. (18)'s gap over the surface gains (c1, c2);
* uncertainty.toml: Monte Carlo of the plant against the controller's fixed model (m0 +-30 %,
  c0 +-50 %, disturbance amplitude 0 to 5 times), each run checked against the sampled bound
  B on s and the bound kappa ||g||_1 on e1;
* and sup |s| against B over (k, h), from the bound check's own grid (scenarios.sweep_runs).

``runs`` turns the specs into report runs; ``section`` draws what the report measured.
"""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from .. import figures
from ..cosim import scenarios
from ..sweep import html as plots
from ..sweep import spec

SPECS = ("gains_tracking", "gains_gap", "uncertainty")
QUICK_RUNS = 4          # of each spec, in --quick
PREFIX = "robust_"


def spec_path(name):
    return Path(__file__).resolve().parents[1] / "sweeps" / f"{name}.toml"


def runs(quick=False):
    """The specs' runs as report runs, keys ``robust_<spec>_<i>``; their parameters in ``overrides``."""
    out = []
    for name in SPECS:
        sweep = spec.load(spec_path(name))
        for i, params in enumerate(sweep.runs[:QUICK_RUNS] if quick else sweep.runs):
            out.append(scenarios.Run(f"{PREFIX}{name}_{i}", sweep.scenario, sweep.stop, sweep.stop,
                                     overrides=sweep.parameters | params, monitor=sweep.monitor,
                                     monitor_groups=spec.monitor_groups(sweep.metrics), traced=False))
    return tuple(out)


def is_robustness(key):
    return key.startswith(PREFIX)


def of_spec(res, name):
    """{key: Outcome} of one spec's runs."""
    return {k: o for k, o in res.items() if k.startswith(f"{PREFIX}{name}_")}


def gain_frame(res, name, metric):
    """(c1, c2, metric) of one gains spec's runs, from their Monitors."""
    rows = [dict(c1=o.run.overrides["controller.c1"], c2=o.run.overrides["controller.c2"], **{metric: o.monitor[metric]})
            for o in of_spec(res, name).values() if o.diverged_at is None]
    return pd.DataFrame(rows, columns=["c1", "c2", metric])


def kh_frame(s_rows):
    """(k, h, sup |s| / B) of the bound check's sine grid (scenarios.sweep_runs)."""
    rows = [dict(k=r["k"], h=r["h"], ratio=r["sup_s"] / r["sampled"]) for r in s_rows if r["key"].startswith("sweep_h")]
    return pd.DataFrame(rows, columns=["k", "h", "ratio"])


def _map(frame, x, y, value):
    if frame.empty or frame[x].nunique() < 2 or frame[y].nunique() < 2:
        return ""
    return figures.draw(plots.heatmap, frame, x, y, value)


def section_svgs(res, s_rows, mc_rows):
    """The section's plots: the two gain heatmaps, sup |s| / B over (k, h), and the Monte Carlo's
    distribution of sup |s| / B."""
    mc = pd.DataFrame([dict(ratio=r["sup_s"] / r["sampled"]) for r in mc_rows], columns=["ratio"])
    return (_map(gain_frame(res, "gains_tracking", "max_error"), "c1", "c2", "max_error") +
            _map(gain_frame(res, "gains_gap", "overshoot"), "c1", "c2", "overshoot") +
            _map(kh_frame(s_rows), "k", "h", "ratio") + (figures.draw(plots.histogram, mc, "ratio") if len(mc) else ""))


def uncertainty_ranges():
    """The Monte Carlo's parameter table, as written in its spec."""
    import tomllib

    table = tomllib.loads(spec_path("uncertainty").read_text(encoding="utf-8"))["monte_carlo"]
    return [(k, f"{next(iter(v))} {next(iter(v.values()))}") for k, v in table.items() if isinstance(v, dict)]
