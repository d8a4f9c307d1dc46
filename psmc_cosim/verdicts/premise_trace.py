"""The premise run of ``psmc check --plant`` with its samples: what the import's own premise run reads
(`design.premise_margins`).

`premises.verify` runs a spec's reference loop and returns the premise checks; the import also needs how far
each coordinate went outside its slices' boxes, which takes the run's samples. `traced_premises` makes the same
run (`premises.loop_system` with the spec's own gains, `sweep.runner.make_loop` with `premises.NEEDED`, traced
at every step by `slice_premises.traced`, with u's switching set where the spec states one), the same checks
(`premises.premise_checks`) and, per signal, `slice_premises.beyond` (u's boxes widened by the switching step's
reach there: the hull of the set).
"""
from __future__ import annotations

from ..plants.generate import from_file
from ..plants.slices import slices_of
from ..sweep import runner
from . import premises, slice_premises


def traced_premises(path, horizon=premises.DEFAULT_HORIZON, fmu_dir=None):
    """The premise run of ``psmc check --plant PATH`` (the spec's loop, gains and sample time; ``horizon`` [s]),
    traced at every step.

    Args:
        path: The plant spec (a TOML file with ``[operating_range] slices``).
        horizon: The run's length T [s].
        fmu_dir: The folder the FMUs are built into (None: the default build folder).

    Returns:
        (the premise checks in `premises.PREMISES` order, {signal: `slice_premises.beyond` of the run}, {"q", "qd":
        its signed amounts, ``signed=True``}).
    """
    spec, names = from_file(path)
    slices = slices_of(spec)
    system, psmc = premises.loop_system(spec, names, {})
    loop = runner.make_loop(system, horizon, spec.sample_time, (), premises.NEEDED, fmu_dir)
    switching = slice_premises.switching_of(spec, psmc, spec.sample_time)
    row, samples, times = slice_premises.traced(loop, slices, switching)
    reach = {}
    if switching is not None:       # u's set is U_j + M̂(q)·Z: the hull of the set for the excursion
        reach["u"] = slice_premises.switching_reach(switching, samples["q"])
    checks = premises.premise_checks(spec, row, psmc, spec.sample_time, slices)
    signed = {key: slice_premises.beyond(slices, key, times, samples[key], signed=True) for key in ("q", "qd")}
    found = {key: slice_premises.clipped(signed[key]) if key in signed else
             slice_premises.beyond(slices, key, times, samples[key], reach.get(key)) for key in slice_premises.SIGNALS}
    return checks, found, signed
