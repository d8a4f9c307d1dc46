"""The paper's Section IV scenarios as data: one place for every scenario."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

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


@dataclass(frozen=True)
class Run:
    """One co-simulation of the validation report: a scenario with a controller, its
    parameter overrides, and the horizon of the full and of the ``--quick`` report."""
    key: str
    scenario: str
    stop: float
    quick_stop: float
    controller: str = "PSMC"
    overrides: dict = field(default_factory=dict)
    quick_overrides: dict = field(default_factory=dict)
    step: float = 1e-5

    def system(self, quick=False):
        over = dict(self.overrides) | (dict(self.quick_overrides) if quick else {})
        return replace(SCENARIOS[self.scenario], controller=self.controller).system(over)


# In --quick, the gap of eq. (18) is moved to 1 <= t < 1.5 so that both jumps fit a short run.
_QUICK_GAP = {"reference.gap_start": 1.0, "reference.gap_end": 1.5}
PID_SMALL = {"controller.P": 500.0, "controller.I": 0.0, "controller.D": 100.0}
SWEEP_STEPS = (1e-5, 2e-5, 5e-5)
SWEEP_GAINS = (1.0, 1e2, 1e4, 1e5)
QUICK_SWEEP_STEPS = (1e-5, 5e-5)
QUICK_SWEEP_GAINS = (1.0, 1e5)

REPORT_RUNS = (
    Run("sine", "sine", 10.0, 1.5),
    Run("sine_k1", "sine", 4.0, 1.5, overrides={"controller.k": 1.0}),
    Run("sine_large_k", "sine", 3.0, 1.0, overrides={"controller.k": 1e6}),
    Run("gap_psmc", "gap", 7.0, 2.5, quick_overrides=_QUICK_GAP),
    Run("gap_pid", "gap", 7.0, 2.5, controller="PID", quick_overrides=_QUICK_GAP),
    Run("gap_psmc_c2_200", "gap", 7.0, 2.5, overrides={"controller.c2": 200.0}, quick_overrides=_QUICK_GAP),
    Run("square_psmc", "square", 6.0, 2.5),
    Run("square_pid_large", "square", 6.0, 2.5, controller="PID"),
    Run("square_pid_small", "square", 6.0, 2.5, controller="PID", overrides=PID_SMALL),
    Run("sine_smc", "sine", 4.0, 1.5, controller="SMC"),
    Run("sine_mp_small", "sine", 2.0, 0.5, overrides={"controller.m_p": 1e-3}),
    Run("sine_mp_large", "sine", 2.0, 0.5, overrides={"controller.m_p": 1e3}),
    Run("sine_literal", "sine", 2.0, 2.0, overrides={"controller.surface": "literal"}),
)


def sweep_runs(quick=False):
    """The bound check's grid: the sine at several sample times h and switching gains k,
    and the gap and square scenarios at the coarser sample times (paper's k)."""
    steps, gains = (QUICK_SWEEP_STEPS, QUICK_SWEEP_GAINS) if quick else (SWEEP_STEPS, SWEEP_GAINS)
    sine = tuple(Run(f"sweep_h{h:g}_k{k:g}", "sine", 2.0, 1.2, overrides={"controller.k": k}, step=h)
                 for h in steps for k in gains)
    others = tuple(Run(f"sweep_{name}_h{h:g}", name, stop, 2.5, step=h,
                       quick_overrides=_QUICK_GAP if name == "gap" else {})
                   for name, stop in (("gap", 6.0), ("square", 4.0)) for h in steps[1:])
    return sine + others
