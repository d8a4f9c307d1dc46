"""The overall verdict of ``psmc check``: the surface's analysis per coordinate (`surface.analyze`),
then a plant spec's conditions (`plant_conditions`) and the premises of its run (`premises`),
as one line that names what failed first and where, or says that everything checked holds."""
from __future__ import annotations

from typing import TYPE_CHECKING

from ..plants.naming import wording

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    from ..analysis.result import StabilityResult
    from .plant_conditions import PlantCheck


def proved(c: PlantCheck) -> bool:
    """A condition counts as holding: proved (a `proved` check), or holding (a sampled one)."""
    return c.status == "proved" if c.status is not None else c.holds is not False


def ok(conditions: Sequence[PlantCheck], premises: Sequence[PlantCheck]) -> bool:
    """Exit 0 material: every condition proved (a sampled one: none failed) and no premise failed.

    Args:
        conditions: The plant spec's condition checks.
        premises: The premise checks of its run.

    Returns:
        Whether ``psmc check`` may exit 0.
    """
    return all(proved(c) for c in conditions) and all(p.holds is not False for p in premises)


def overall(results: Sequence[StabilityResult], conditions: Sequence[PlantCheck] = (), premises: Sequence[PlantCheck] = (),
            label: Callable[[int], str] | None = None, horizon: float | None = None) -> tuple[bool, str]:
    """(ok, the overall verdict line). ``results``: the `StabilityResult` of each coordinate;
    ``conditions``, ``premises``: a plant spec's PlantChecks ([] without a spec; premises [] when
    not run); ``label(i)``: coordinate i's name (needed for several coordinates); ``horizon``: the premise
    run's T [s] (None: DEFAULT_HORIZON).

    The first failure decides: a surface not Hurwitz (or a failed reaching/sampling check), then a plant
    condition that fails, then the earliest failed premise, then a condition not proved.

    Args:
        results: the `StabilityResult` of each coordinate.
        conditions: a plant spec's condition PlantChecks (() without a spec).
        premises: the premise PlantChecks of the run (() when not run).
        label: ``label(i)`` gives coordinate i's name (needed for several coordinates).
        horizon: the premise run's T [s] (None: DEFAULT_HORIZON).

    Returns:
        ``(ok, line)``: whether nothing failed, and the verdict line to print.
    """
    n = len(results)
    for i, r in enumerate(results):
        if not r.ok:
            return False, wording(n, "", f"FAIL at {label and label(i)}: ") + r.verdict
    failed = next((c for c in conditions if c.holds is False or c.status == "fails"), None)
    if failed is not None:
        return False, f"FAIL: the plant condition '{failed.name}' fails: {failed.detail}"
    failing = sorted((p for p in premises if p.holds is False), key=lambda p: (p.at is None, p.at or 0.0))
    if failing:
        p = failing[0]
        when = "" if p.at is None else f" at t = {p.at:.6g} s"
        return False, f"FAIL: the {p.name}, failed{when}: {p.detail}"
    unproved = next((c for c in conditions if not proved(c)), None)
    if unproved is not None:
        return False, f"NOT PROVED: the plant condition '{unproved.name}' is not proved: {unproved.detail}"
    head = wording(n, results[0].verdict, f"OK: M is Hurwitz for each of the {n} coordinates")
    if not conditions:
        return True, head
    from .premises import DEFAULT_HORIZON      # here, not at the top: sympy stays out of a check without --plant
    unchecked = [c.key for c in (*conditions, *premises) if c.holds is None]
    run = (f"every premise held on the run (T = {horizon or DEFAULT_HORIZON:g} s)" if premises
           else "the premises not verified (--no-run)")
    tail = f"; not checked: {', '.join(unchecked)}" if unchecked else ""
    word = "is proved" if all(c.status is not None for c in conditions) else "holds"
    return True, f"{head}; every plant condition {word}, {run}{tail}"
