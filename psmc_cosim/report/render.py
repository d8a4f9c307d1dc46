"""The report as one self-contained HTML file: ``write_report`` measures (measure.py), evaluates
the checks (context.evaluate: paper_claims.PAPER_CHECKS, or plant_claims.GENERIC_CHECKS for a
plant spec) and ``render`` fills templates/report.html.j2, its figures drawn at the end in parallel."""
from __future__ import annotations

import datetime
import hashlib
import os
import platform
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import __version__, figures, interactive
from ..analysis import bounds
from ..cosim import scenarios
from ..building.build import DEFAULT_BUILD_DIR, ensure_fmu
from ..building.components import load
from ..plants.symbols import wording
from .context import Context, evaluate
from .format import FORMULAS_TEX, fmt, mathml
from .measure import BUILTIN, RECORD_EVERY, all_runs, measure, register_plant
from .paper_claims import PAPER_CHECKS
from .plant_claims import GENERIC_CHECKS
from .records import CHANGED, FAILS, HOLDS

if TYPE_CHECKING:
    from collections.abc import Sequence

    from .records import Claim, Section


def _sha256(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _versions():
    import control
    import fmpy
    import pandas
    return {"psmc-cosim": __version__, "python": platform.python_version(), "fmpy": fmpy.__version__,
            "python-control": control.__version__, "numpy": np.__version__, "pandas": pandas.__version__}


def _run_rows(runs, quick):
    return [dict(key=r.key, scenario=r.scenario, controller=r.controller, step=r.step,
                 stop=r.quick_stop if quick else r.stop,
                 overrides=", ".join(f"{k}={v}" for k, v in (r.overrides | (r.quick_overrides if quick else {})).items()))
            for r in runs]


def render(claims: list[Claim], sections: list[Section], s_rows: list, e_rows: list, quick: bool, fmu_dir: str | os.PathLike,
           command: str, ctx: Context | None = None, runs: Sequence[scenarios.Run] | None = None,
           premise_table: list | None = None) -> str:
    """The HTML report; ``ctx`` with a plant spec titles it for that plant, ``runs`` lists its runs.

    Args:
        claims: The claims table's rows (`context.evaluate`).
        sections: The report's sections.
        s_rows: The bound table's rows on s.
        e_rows: The bound table's rows on the tracking error.
        quick: The ``--quick`` report (said on the page).
        fmu_dir: The FMUs' folder (their checksums are listed).
        command: The command line that made it (printed on the page).
        ctx: The context; with a plant spec, the page is that plant's.
        runs: The runs listed (None: the paper report's).
        premise_table: A plant report's premise rows, or None.

    Returns:
        The self-contained HTML page.
    """
    import jinja2

    env = jinja2.Environment(loader=jinja2.PackageLoader("psmc_cosim", "templates"), autoescape=True)
    env.filters["g"] = lambda x: fmt(float(x)) if x is not None else "n/a"
    env.filters["math"] = mathml
    spec = ctx.spec if ctx is not None else None
    names = BUILTIN if spec is None else _plant_components(spec, ctx.names)
    fmus = [(f"fmi{v}/{name}.fmu", _sha256(ensure_fmu(name, v, fmu_dir))) for name, v in listed_fmus(names)]
    params = {name: [(v.name, v.start, v.unit or "") for v in load(name).of("parameter")]
              for name in (("PSMC", "Plant", "PID", "SMC", "Reference") if spec is None else (*ctx.names.values(), names[0]))}
    runs = all_runs(quick) if runs is None else runs
    return env.get_template("report.html.j2").render(
        claims=claims, sections=sections, s_rows=s_rows, e_rows=e_rows, quick=quick, versions=_versions(),
        fmus=fmus, params=params, runs=_run_rows(runs, quick), command=command, formulas=FORMULAS_TEX,
        derivation=bounds.DERIVATION, date=datetime.datetime.now().isoformat(timespec="seconds"),
        verdicts=(HOLDS, CHANGED, FAILS), spec=spec, components=names, record_every=RECORD_EVERY,
        premise_table=premise_table, plot_assets=interactive.assets())


def _plant_components(spec, names):
    """The FMUs of a plant report: the spec's own and the generic ones sized to its n."""
    n = spec.n
    return (wording(n, "Reference", f"Reference{n}"), *names.values(), *(wording(n, c, f"{c}{n}") for c in ("Monitor", "Envelope")))


def listed_fmus(names):
    """[(name, FMI version)]: the FMUs the report lists with their checksums (FMI 3, then 2)."""
    return [(n, v) for v in (3, 2) for n in names]


def _premise_rows(spec, names, quick, fmu_dir):
    """The premise table of a plant report; imported here, since verdicts.premises imports
    python-control (about a second), which the built-in report imports only while its runs go."""
    from . import premise_table

    return premise_table.rows(spec, names, quick, fmu_dir)


def write_report(out: str | os.PathLike, quick: bool = False, fmu_dir: str | os.PathLike | None = None,
                 progress: bool = True, command: str | None = None,
                 plant: str | os.PathLike | None = None) -> tuple[Path, list[Claim]]:
    """Measure, evaluate and write the report: the paper's (PAPER_CHECKS), or with ``plant`` (a
    spec's path) the generic checks (GENERIC_CHECKS) on that plant's FMUs; a bad spec is refused
    before any run.

    Args:
        out: The HTML file to write (its folder is made).
        quick: Shorter runs (``psmc report --quick``).
        fmu_dir: The FMUs' folder (None: the default build folder).
        progress: Show the progress bars on stderr.
        command: The command line printed on the page (None: this process's).
        plant: A plant spec's path, or None for the paper's plant.

    Returns:
        (the page's path, the claims).
    """
    fmu_dir = Path(fmu_dir or DEFAULT_BUILD_DIR)
    spec, names = register_plant(plant) if plant is not None else (None, None)
    runs = None if spec is None else scenarios.plant_report_runs(spec, names)
    listed = listed_fmus(BUILTIN if spec is None else _plant_components(spec, names))   # built in measure's build phase
    res = measure(quick=quick, fmu_dir=fmu_dir, progress=progress, runs=runs, plant=plant, components=names, fmus=listed)
    ctx = Context(res, quick) if spec is None else Context(res, quick, spec, names)
    with figures.deferring() as calls:  # the figures are drawn at the end, in parallel
        claims, sections, s_rows, e_rows = evaluate(res, quick, PAPER_CHECKS if spec is None else GENERIC_CHECKS, ctx)
        table = None if spec is None else _premise_rows(spec, names, quick, fmu_dir)
        html = render(claims, sections, s_rows, e_rows, quick, fmu_dir, command or " ".join(sys.argv), ctx, runs, table)
    html = figures.fill(html, calls, os.cpu_count() or 1)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(html)
    return out, claims
