"""The start values of a plant spec's controllers beyond the default scenario's parameters
(plants.generate, issue 29 item 6 and issue 30):

* inputs: the controllers that evaluate the spec's model (the PSMC and the SMC) start with q and
  qd at the Plant's q0 and qd0, the values their connections carry at t = 0. A master that reads
  their outputs before it sets their inputs (a Jacobi master's first exchange, a tool that runs
  one alone) then evaluates the model at the plant's initial state, not at q = 0 where a model
  may be singular outside its range. (The reference's inputs q_d .. qddd_d keep 0: the default
  surface evaluates the model at q and qd only.)
* u_max of the PSMC (unless the spec's [controller] sets it) and of the SMC:
  `starts.symmetric_limit` of the spec's [actuator] limits, max(|u_min|, |u_max|) per
  coordinate (0, no limit, where a side is infinite). Both clip to [-u_max, u_max] and then to
  the actuator's [u_min, u_max], so a run is the same as with u_max = 0; the FMU's start value
  then states the limit.
"""
from __future__ import annotations

from ..building.starts import symmetric_limit, with_input_starts, with_starts

MODEL_CONTROLLERS = ("PSMC", "SMC")
"""The roles whose inputs q, qd start at the Plant's q0, qd0 (the controllers that evaluate the model)."""


def with_loop_starts(spec, made):
    """``made`` {role: Component} (start values already the default scenario's) with the
    controllers' inputs and the PSMC's and SMC's u_max as the module docstring says."""
    plant = made["Plant"]
    inputs = {"q": [v.start for v in plant.array("q0")], "qd": [v.start for v in plant.array("qd0")]}
    out = dict(made)
    for role in MODEL_CONTROLLERS:
        if role in out:
            out[role] = with_input_starts(out[role], inputs)
    limit = {"u_max": symmetric_limit(spec.actuator_limits)}
    if "PSMC" in out and "u_max" not in spec.controller:
        out["PSMC"] = with_starts(out["PSMC"], limit)
    if "SMC" in out:
        out["SMC"] = with_starts(out["SMC"], limit)
    return out
