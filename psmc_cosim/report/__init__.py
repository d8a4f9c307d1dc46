"""The validation report: every claim of the paper checked against the co-simulation.

``write_report`` (render.py) runs every ``scenarios.REPORT_RUNS`` entry, the bound grid and the
robustness sweeps on the sweep's path (the FMUs in one fmpy container FMU per run, with the
Monitor FMU measuring every step; never a Python model: measure.py), measures each claim from
the Monitor's numbers with ``bounds`` / ``stability`` (paper_claims.py, shared_claims.py,
bound_claims.py, faults.py; plant_claims.py for ``--plant``), and renders one self-contained
HTML file. The package exports ``write_report`` only: every other name is its module's
(``report.measure`` is the module of the runs).
"""
from __future__ import annotations

from .render import write_report

__all__ = ["write_report"]
