"""The premise table of ``psmc report --plant``: the same verdicts as ``psmc check --plant``
(verdicts/premises.py) for the spec's default gains, as rows for templates/premises.html.j2. For
an n-DOF spec each condition and premise also has one row per coordinate (its verdict and value,
named by spec.coordinates), below the combined row whose detail names every coordinate."""
from __future__ import annotations

from ..plants.symbols import wording
from ..verdicts import premises

QUICK_HORIZON = 1.0  # [s] of the premise run in --quick mode (else premises.DEFAULT_HORIZON)
STEP = 1e-5          # [s]: the report's sine step
_MARK = {True: "holds", False: "fails", None: "not checked"}


def rows(spec, names, quick=False, fmu_dir=None, gains=None):
    """{"horizon", "command", "conditions": [...], "premises": [...]}: each row (name, verdict,
    detail, coordinates: [(coordinate, verdict, value)], empty for n = 1); a condition's row also
    says whether its premises held on the run."""
    horizon = QUICK_HORIZON if quick else premises.DEFAULT_HORIZON
    conditions, found, on_run = premises.verdicts(spec, names, dict(gains or {}), STEP, horizon, fmu_dir)
    return {"horizon": horizon, "command": _command(spec, names, horizon),
            "conditions": [dict(name=c.name, verdict=_MARK[c.holds], detail=c.detail, coordinates=_coordinates(c),
                                premise={True: "held", False: "FAILED", None: "not verified"}[held], why=why)
                           for c, held, why in on_run],
            "premises": [dict(name=p.name, verdict=_MARK[p.holds], detail=p.detail, coordinates=_coordinates(p))
                         for p in found]}


def _command(spec, names, horizon):
    """The `psmc check` command of the same verdicts: a scalar spec's gains c1, c2 on its command line;
    several coordinates' gains are the spec's own (its [controller] table), not repeated."""
    from ..plants.numeric import gain
    from ..verdicts.gains import declared_defaults, effective_gains

    values = effective_gains(spec, declared_defaults(names), {})
    c1, c2 = (gain(values, k, spec.n) for k in ("c1", "c2"))
    flags = wording(spec.n, f"--c1 {c1[0]:g} --c2 {c2[0]:g} ", "")
    return f"psmc check {flags}--plant {spec.path.name} --horizon {horizon:g}"


def _coordinates(check):
    """[(coordinate, verdict, detail)] of a PlantCheck's per-coordinate rows (several coordinates): the detail
    is that coordinate's part of the combined one ("q[i] (name): ...", premises._combine), else
    its value."""
    labels = [f"q[{i + 1}] ({c['coordinate']}): " for i, c in enumerate(check.coordinates)]
    parts = _split(check.detail, labels)
    return [(c["coordinate"], _MARK[c["holds"]], parts.get(i) or ("" if c["value"] is None else f"{c['value']:.4g}"))
            for i, c in enumerate(check.coordinates)]


def _split(detail, labels):
    """{i: the text after labels[i] up to the next label} of a detail joined with "; "."""
    starts = sorted((detail.find(label), i) for i, label in enumerate(labels) if label in detail)
    ends = [s for s, _ in starts[1:]] + [len(detail)]
    return {i: detail[s + len(labels[i]):e].rstrip("; ") for (s, i), e in zip(starts, ends)}
