"""What a check reads (``Context``: the outcomes, quick mode, the plant spec) and ``evaluate``,
which runs a list of checks into the report's claims, sections and bound tables."""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..building.components import load
from . import coords
from .bound_claims import bound_rows
from .paper_claims import PAPER_CHECKS
from .records import run_param

if TYPE_CHECKING:
    from .records import Claim, Outcome, Section


@dataclass
class Context:
    """What a check reads: the outcomes ``res`` ({key: Outcome}), quick mode, and the plant spec
    with its component names (``spec`` None: the built-in underwater vehicle)."""
    res: dict
    """{run key: `Outcome`} of every report run."""
    quick: bool
    """``psmc report --quick``: the short runs."""
    spec: object = None
    """The plant spec (`plants.spec.PlantSpec`); None: the built-in underwater vehicle."""
    names: dict = field(default_factory=lambda: {"Plant": "Plant", "PSMC": "PSMC", "SMC": "SMC"})
    """{role: component name} of the loop's FMUs."""
    cache: dict = field(default_factory=dict)
    """What `memo` computed."""

    def memo(self, fn: Callable[[Context], Any]) -> Any:
        """fn(self), computed once per report (checks share e.g. the bound rows).

        Args:
            fn: A function of the context.

        Returns:
            Its value.
        """
        if fn not in self.cache:
            self.cache[fn] = fn(self)
        return self.cache[fn]

    def default(self, name: str) -> Any:
        """The PSMC's default value of a parameter (the spec's [controller] table first).

        Args:
            name: The PSMC's parameter.

        Returns:
            Its value.
        """
        value = load(self.names["PSMC"]).variable(name).start
        return self.spec.controller.get(name, value) if self.spec is not None else value

    def gains(self, name: str) -> list[float]:
        """The PSMC's ``name`` in effect per coordinate (`verdicts.gains.effective_gains`: the FMU's
        defaults, then the spec's gains).

        Args:
            name: A gain (e.g. ``"k"``).

        Returns:
            Its n values.
        """
        from ..plants.numeric import gain  # here: sympy stays out of the report's import
        from ..verdicts.gains import declared_defaults, effective_gains

        values = effective_gains(self.spec, declared_defaults(self.names), {})
        return [float(x) for x in gain(values, name, coords.n_of(self))]

    def b_hat(self, o: Outcome, i: int = 0) -> float:
        r"""$\sup \lvert \hat b \rvert$ over the run's states: $1/\hat m$ for the built-in plant, else the spec's
        $\hat b(q, \dot q)$; for several coordinates coordinate $i$'s $\sup \sum_j \lvert \hat B_{ij} \rvert$ over
        the box of $(q, \dot q)$ the run visited (as the premise of verdicts/premises.py).

        Args:
            o: The run's outcome.
            i: The coordinate (0-based).

        Returns:
            The supremum.
        """
        if self.spec is None:
            return 1.0 / run_param(o.run, self.quick, "controller.m_hat")
        if coords.n_of(self) > 1:
            from ..verdicts.visited import sup_b_hat

            return sup_b_hat(self.spec, {}, o.monitor, i=i)
        from ..plants import spec as plant_spec

        values = {sym: run_param(o.run, self.quick, f"controller.{sym.name}") for sym in self.spec.values("model")}
        b = plant_spec.evaluate(self.spec.b_hat, values, o.col("plant.q"), o.col("plant.qd"))
        return float(np.max(np.abs(b)))

    def b_hat_abs(self, o: Outcome) -> np.ndarray:
        r"""$\bar B_{lj} = \sup \lvert \hat B_{lj} \rvert$, entry by entry, over the box of $(q, \dot q)$ the run visited
        (its min..max of each, the points of `b_hat`), for the coupled $W_i$ of several coordinates
        (`analysis.bounds.coupled_step_perturbation`).

        Args:
            o: The run's outcome.

        Returns:
            The (n, n) suprema.
        """
        from ..plants.numeric import box_points, view  # here: sympy stays out of the report's import

        nv, n = view(self.spec, {}), coords.n_of(self)
        lo = np.array([(o.monitor[coords.name("min_q", i, n)], o.monitor[coords.name("min_qd", i, n)]) for i in range(n)])
        hi = np.array([(o.monitor[coords.name("max_q", i, n)], o.monitor[coords.name("max_qd", i, n)]) for i in range(n)])
        q, qd = box_points(nv, lo, hi, 21)
        B_hat = np.abs(nv.model(q, qd)[1])
        return B_hat.reshape(n, n, -1).max(axis=2)


def evaluate(res: dict[str, Outcome], quick: bool, checks: Sequence[Callable] = PAPER_CHECKS,
             ctx: Context | None = None) -> tuple[list[Claim], list[Section], list, list]:
    """Claims, sections and the bound tables: every check's (claim, section), in order.

    Args:
        res: {run key: `Outcome`} of every report run.
        quick: The ``--quick`` report.
        checks: The checks, each a function of the `Context` to (claim or None, section or None).
        ctx: The context (None: one of ``res`` and ``quick``).

    Returns:
        (claims, sections, the s-bound rows, the e-bound rows).
    """
    ctx = ctx or Context(res, quick)
    claims, sections = [], []
    for check in checks:
        claim, section = check(ctx)
        claims += [claim] if claim else []
        sections += [section] if section else []
    s_rows, e_rows = ctx.memo(bound_rows)
    return claims, sections, s_rows, e_rows
