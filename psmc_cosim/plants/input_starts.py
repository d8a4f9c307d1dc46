"""The start values of a plant spec's controllers beyond the default scenario's parameters
(plants.generate, issue 29 item 6 and issue 30):

* inputs: the controllers that evaluate the spec's model (the PSMC and the SMC) start with q, qd
  at the Plant's q0, qd0 and q_d .. qddd_d at the Reference's outputs at t = 0, the values their
  connections carry at the start. A master that reads their outputs before it sets their inputs
  (a Jacobi master's first exchange, a tool that runs one alone) then evaluates the model at the
  plant's initial state, not at q = 0 where a model may be singular outside its range.
* the PSMC's u_max: unless the spec's [controller] sets it, `starts.symmetric_limit` of the
  spec's [actuator] limits, max(|u_min|, |u_max|) per coordinate (0, no limit, where a side is
  infinite). The PSMC clips to [-u_max, u_max] and then to the actuator's [u_min, u_max], so a
  run is the same as with u_max = 0; the FMU's start value then states the limit.

The Reference's outputs at t = 0 are its formulas (fmus/Reference/model.c) as `tube.evaluate`
computes them, with the jerk qddd_d = -A·ω³·cos θ of a sine (0 for a square and inside a gap).
"""
from __future__ import annotations

import numpy as np

from ..building.starts import symmetric_limit, with_input_starts, with_starts
from . import tube

MODEL_CONTROLLERS = ("PSMC", "SMC")
"""The roles whose inputs start at the loop's initial values (the controllers that evaluate the model)."""


def reference_at_start(reference, n):
    """{"q_d": [...], "qd_d": ..., "qdd_d": ..., "qddd_d": ...} of the Reference component
    ``reference`` (its start values) at t = 0, n values each."""
    par = tube.parameters({name: [v.start for v in reference.array(name)] for name in tube.DEFAULTS}, n)
    q, qd, qdd = (x[:, 0] for x in tube.evaluate(par, [0.0]))
    w = 2.0 * np.pi / par["period"]
    a = w * 0.0 + par["phase"]
    still = (par["shape"] == tube.SHAPES["square"]) | (
        (par["shape"] == tube.SHAPES["gap"]) & (par["gap_start"] <= 0.0) & (0.0 < par["gap_end"]))
    qddd = np.where(still, 0.0, -par["amplitude"] * w * w * w * np.cos(a))
    return {name: [float(x) for x in values] for name, values in
            (("q_d", q), ("qd_d", qd), ("qdd_d", qdd), ("qddd_d", qddd))}


def with_loop_starts(spec, made):
    """``made`` {role: Component} (start values already the default scenario's) with the
    controllers' inputs and the PSMC's u_max as the module docstring says."""
    plant = made["Plant"]
    inputs = {"q": [v.start for v in plant.array("q0")], "qd": [v.start for v in plant.array("qd0")]}
    inputs |= reference_at_start(made["Reference"], spec.n)
    out = dict(made)
    for role in MODEL_CONTROLLERS:
        if role in out:
            names = {v.base for v in out[role].of("input")}
            out[role] = with_input_starts(out[role], {k: v for k, v in inputs.items() if k in names})
    if "PSMC" in out and "u_max" not in spec.controller:
        out["PSMC"] = with_starts(out["PSMC"], {"u_max": symmetric_limit(spec.actuator_limits)})
    return out
