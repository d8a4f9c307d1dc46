"""The premise table of ``psmc report --plant``: the same verdicts as ``psmc check --plant``
(plants/premises.py) for the spec's default gains, as rows for templates/premises.html.j2."""
from __future__ import annotations

from ..plants import premises

QUICK_HORIZON = 1.0  # [s] of the premise run in --quick mode (else premises.DEFAULT_HORIZON)
STEP = 1e-5          # [s]: the report's sine step
_MARK = {True: "holds", False: "fails", None: "not checked"}


def rows(spec, names, quick=False, fmu_dir=None, gains=None):
    """{"horizon", "command", "conditions": [...], "premises": [...]}: each row (name, verdict,
    detail); a condition's row also says whether its premises held on the run."""
    horizon = QUICK_HORIZON if quick else premises.DEFAULT_HORIZON
    conditions, found, on_run = premises.verdicts(spec, names, dict(gains or {}), STEP, horizon, fmu_dir)
    c1, c2 = (premises_gain(names, spec, k) for k in ("c1", "c2"))
    return {"horizon": horizon,
            "command": f"psmc check --c1 {c1:g} --c2 {c2:g} --plant {spec.path.name} --horizon {horizon:g}",
            "conditions": [dict(name=c.name, verdict=_MARK[c.holds], detail=c.detail,
                                premise={True: "held", False: "FAILED", None: "not verified"}[held], why=why)
                           for c, held, why in on_run],
            "premises": [dict(name=p.name, verdict=_MARK[p.holds], detail=p.detail) for p in found]}


def premises_gain(names, spec, name):
    """The PSMC's value of ``name`` for the spec (its [controller] table, else the FMU's start)."""
    from ..building.components import load

    return float(spec.controller.get(name, load(names["PSMC"]).variable(name).start))
