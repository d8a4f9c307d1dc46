"""What a check reads (``Context``: the outcomes, quick mode, the plant spec) and ``evaluate``,
which runs a list of checks into the report's claims, sections and bound tables."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..building.components import load
from . import coords
from .bound_claims import bound_rows
from .paper_claims import PAPER_CHECKS
from .records import run_param


@dataclass
class Context:
    """What a check reads: the outcomes ``res`` ({key: Outcome}), quick mode, and the plant spec
    with its component names (``spec`` None: the built-in underwater vehicle)."""
    res: dict
    quick: bool
    spec: object = None
    names: dict = field(default_factory=lambda: {"Plant": "Plant", "PSMC": "PSMC", "SMC": "SMC"})
    cache: dict = field(default_factory=dict)

    def memo(self, fn):
        """fn(self), computed once per report (checks share e.g. the bound rows)."""
        if fn not in self.cache:
            self.cache[fn] = fn(self)
        return self.cache[fn]

    def default(self, name):
        """The PSMC's default value of parameter ``name`` (the spec's [controller] table first)."""
        value = load(self.names["PSMC"]).variable(name).start
        return self.spec.controller.get(name, value) if self.spec is not None else value

    def gains(self, name):
        """The PSMC's ``name`` in effect per coordinate (`verdicts.gains.effective_gains`: the FMU's
        defaults, then the spec's gains): a list of n."""
        from ..plants.numeric import gain  # here: sympy stays out of the report's import
        from ..verdicts.gains import declared_defaults, effective_gains

        values = effective_gains(self.spec, declared_defaults(self.names), {})
        return [float(x) for x in gain(values, name, coords.n_of(self))]

    def b_hat(self, o, i=0):
        """sup |b̂| over the run's states: 1/m_hat for the built-in plant, else the spec's b̂(q, qd);
        for several coordinates coordinate i's sup Σ_j |B̂_ij| over the box of (q, q̇) the run visited (as the
        premise of verdicts/premises.py)."""
        if self.spec is None:
            return 1.0 / run_param(o.run, self.quick, "controller.m_hat")
        if coords.n_of(self) > 1:
            from ..verdicts.premises import sup_b_hat

            return sup_b_hat(self.spec, {}, o.monitor, i=i)
        from ..plants import spec as plant_spec

        values = {sym: run_param(o.run, self.quick, f"controller.{sym.name}") for sym in self.spec.values("model")}
        b = plant_spec.evaluate(self.spec.b_hat, values, o.col("plant.q"), o.col("plant.qd"))
        return float(np.max(np.abs(b)))


def evaluate(res, quick, checks=PAPER_CHECKS, ctx=None):
    """Claims, sections and the bound tables: every check's (claim, section), in order."""
    ctx = ctx or Context(res, quick)
    claims, sections = [], []
    for check in checks:
        claim, section = check(ctx)
        claims += [claim] if claim else []
        sections += [section] if section else []
    s_rows, e_rows = ctx.memo(bound_rows)
    return claims, sections, s_rows, e_rows
