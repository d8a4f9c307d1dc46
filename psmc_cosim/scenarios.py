"""The paper's Section IV scenarios as data: one place for every scenario."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .errors import ParameterError
from .system import closed_loop


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    stop: float
    parameters: dict = field(default_factory=dict)  # {"instance": {"param": value}}
    controller: str = "PSMC"

    def system(self, overrides=None):
        """The scenario's System, with ``overrides`` {"instance.param": value} applied."""
        system = closed_loop(self.controller, {k: dict(v) for k, v in self.parameters.items()})
        for key, value in (overrides or {}).items():
            system.set(key, value)
        return system


SCENARIOS = {s.name: s for s in (
    Scenario("sine", "Figs. 2-3: sinusoidal tracking q_d = 0.015 sin(0.5 pi (t - 1)) + 0.015", 10.0),
    Scenario("gap", "Fig. 5: eq. (18), the sine with q_d = 0 for 3 <= t < 5", 10.0,
             {"reference": {"shape": "gap"}}),
    Scenario("square", "Figs. 6-7: square wave, 4 m steps, period 4 s", 10.0,
             {"reference": {"shape": "square", "amplitude": 2.0, "offset": 2.0, "period": 4.0,
                            "phase": -math.pi / 2}}),
)}


def get(name) -> Scenario:
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ParameterError(f"unknown scenario {name!r}; choose one of: {', '.join(SCENARIOS)}") from None
