"""The paper's Section IV scenarios as data: one place for every scenario."""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

from ..building.components import load
from ..errors import ParameterError
from .system import closed_loop

if TYPE_CHECKING:
    from .system import System


@dataclass(frozen=True)
class Scenario:
    """One scenario of the paper's Section IV (or a fault of Section I): the loop's components and parameters and its horizon.

    Attributes:
        name: the scenario's key in `SCENARIOS`.
        description: one line saying what it is (the paper's figure, the fault).
        stop: the horizon [s].
        parameters: {"instance": {"param": value}} set on the loop.
        controller: the controller component.
        plant: the plant component.
        reference: the Reference component (None: the one of the controller's number of coordinates).
    """
    name: str
    description: str
    stop: float
    parameters: dict = field(default_factory=dict)
    controller: str = "PSMC"
    plant: str = "Plant"
    reference: str | None = None

    def system(self, overrides: Mapping[str, Any] | None = None) -> System:
        """The scenario's closed loop, with ``overrides`` applied.

        Args:
            overrides: {"instance.param": value} set on the loop after the scenario's parameters.

        Returns:
            The loop as a `System`, ready for `master.simulate`.
        """
        system = closed_loop(self.controller, {k: dict(v) for k, v in self.parameters.items()}, plant=self.plant,
                             reference=self.reference)
        for key, value in (overrides or {}).items():
            system.set(key, value)
        return system


# The fault scenarios of the paper's motivation (Section I), on the sine; the faults are
# parameters of the Plant FMU (every default disables its fault), so other tools run them too.
LOSS = {"loss_start": 2.0, "loss_end": 2.5}
WALL = {"q_wall": 0.025, "wall_stiffness": 1e5, "wall_damping": 100.0}
NOISE = {"noise_q_std": 1e-5, "noise_qd_std": 1e-3, "noise_seed": 1}
FAULTS = ("actuator_loss", "contact", "sensor_noise")
PAPER_STEP = 1e-5   # [s]: the paper's h, every run's unless it says otherwise
"""The paper's communication step $h = 10^{-5}$ s, every report run's unless it says otherwise."""

SCENARIOS = {s.name: s for s in (
    Scenario("sine", "Figs. 2-3: sinusoidal tracking q_d = 0.015 sin(0.5 pi (t - 1)) + 0.015", 10.0),
    Scenario("gap", "Fig. 5: eq. (18), the sine with q_d = 0 for 3 <= t < 5", 10.0,
             {"reference": {"shape": "gap"}}),
    Scenario("square", "Figs. 6-7: square wave, 4 m steps, period 4 s", 10.0,
             {"reference": {"shape": "square", "amplitude": 2.0, "offset": 2.0, "period": 4.0,
                            "phase": -math.pi / 2}}),
    Scenario("actuator_loss", "Fault on the sine: the actuator delivers no force for 2 <= t < 2.5 s, then recovers", 4.0,
             {"plant": LOSS}),
    Scenario("contact", "Fault on the sine: a stiff one-sided wall at q = 0.025 m (1e5 N/m, 100 N s/m); "
             "q_d is beyond it for 1.46 < t < 2.54 s", 4.0, {"plant": WALL}),
    Scenario("sensor_noise", "Fault on the sine: white Gaussian noise on the measured q (std 1e-5 m) and qd "
             "(std 1e-3 m/s), seed 1", 4.0, {"plant": NOISE}),
)}
"""Every scenario by name: the paper's sine, gap (eq. (18)) and square, and the faults actuator_loss, contact, sensor_noise."""


REFERENCE_SHAPES = ("sine", "gap", "square")
"""The scenarios that are a shape of the Reference (the others are faults on the sine)."""


def for_plant(name: str, spec: Any, components: Mapping[str, str], controller: str | None = None) -> Scenario:
    """Scenario ``name`` on a plant spec's FMUs (``components`` from plants.generate.names):
    the reference of the spec's [reference] table (its shape replaced by ``name`` when that is
    sine, gap or square), its initial state (a proxy starts at the plant, $p_0 = q_0$) and
    controller defaults, and the scenario's fault parameters. The controller is ``controller``
    (default the scenario's); ``PSMC`` and ``SMC`` mean the spec's own. The spec's FMUs carry
    the sine's values as their start values (`defaults`): a run sets only what differs.

    Args:
        name: a scenario of `SCENARIOS`.
        spec: the loaded plant spec (`plants.load.load`).
        components: {role: component name} of the spec's FMUs, from `plants.generate.names`.
        controller: the controller component or role (None: the scenario's; ``PSMC``/``SMC`` are the spec's own).

    Returns:
        The scenario on the spec's FMUs.
    """
    base = get(name)
    controller = controller or base.controller
    controller = components.get(controller, controller)
    reference, plant = _reference_and_plant(name, spec)
    gains = dict(spec.controller)
    if any(v.base == "p0" for v in load(controller).variables):  # an n-DOF PSMC: p0[1] .. p0[n]
        gains = {"p0": plant.get("q0", 0.0)} | gains
    return replace(base, description=f"{base.description} (plant {spec.name})", plant=components["Plant"],
                   controller=controller, reference=components.get("Reference"),
                   parameters={"reference": reference, "plant": plant, "controller": gains})


DEFAULT_SCENARIO = "sine"   # the scenario a plant spec's FMUs carry as start values


def _reference_and_plant(name, spec):
    """The Reference's and the Plant's parameters of scenario ``name`` on ``spec``."""
    reference = dict(spec.reference) | ({"shape": name} if name in REFERENCE_SHAPES else {})
    plant = dict(get(name).parameters.get("plant", {})) | spec.initial
    return reference, plant


def defaults(spec, has_parameter):
    """{role: {parameter: value}}: what `for_plant` sets for DEFAULT_SCENARIO on ``spec``, per
    component of the loop ("Reference", "Plant", "PSMC", "SMC", "PID"), for the spec's components
    to carry as start values. ``has_parameter(role, name)`` tells whether a role's component has a
    parameter: a controller takes the spec's gains it has (the SMC its k and lambda, the PID none),
    and $p_0 = q_0$ where it has p0. (The Monitor's are the loop's ties, system.TIED.)"""
    reference, plant = _reference_and_plant(DEFAULT_SCENARIO, spec)
    out = {"Reference": reference, "Plant": plant}
    for role in ("PSMC", "SMC", "PID"):
        gains = {k: v for k, v in spec.controller.items() if has_parameter(role, k)} if role != "PID" else {}
        out[role] = ({"p0": plant.get("q0", 0.0)} if has_parameter(role, "p0") else {}) | gains
    return out


def get(name: str) -> Scenario:
    """The scenario called ``name`` (a key of `SCENARIOS`).

    Args:
        name: sine, gap, square, actuator_loss, contact or sensor_noise.

    Returns:
        The scenario.

    Raises:
        ParameterError: no scenario has that name (the message names the choices).
    """
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ParameterError(f"unknown scenario {name!r}; choose one of: {', '.join(SCENARIOS)}") from None


@dataclass(frozen=True)
class Run:
    """One co-simulation of the validation report: a scenario with a controller, its
    parameter overrides, and the horizon of the full and of the ``--quick`` report."""
    key: str
    """The run's name in the report (its results and plots are filed under it)."""
    scenario: str
    """The scenario of `SCENARIOS` it runs."""
    stop: float
    """The horizon of the full report (s)."""
    quick_stop: float
    """The horizon of ``psmc report --quick`` (s)."""
    controller: str = "PSMC"
    """The controller component (PSMC, SMC or PID)."""
    overrides: dict = field(default_factory=dict)
    """{"instance.param": value} set on the scenario's loop."""
    quick_overrides: dict = field(default_factory=dict)
    """Overrides added in ``--quick`` (e.g. a gap moved so that it fits the short run)."""
    step: float = PAPER_STEP
    """The communication step h (s)."""
    monitor: dict = field(default_factory=dict)
    """Monitor parameters beyond the report's own."""
    monitor_groups: tuple | None = None
    """The Monitor's input groups (None: the report's choice)."""
    traced: bool = True
    """The report plots it: record a trace."""

    def system(self, quick: bool = False) -> System:
        """The run's loop: its scenario with its controller and overrides.

        Args:
            quick: Add the ``quick_overrides`` (the ``--quick`` report's run).

        Returns:
            The loop as a `System`.
        """
        over = dict(self.overrides) | (dict(self.quick_overrides) if quick else {})
        return replace(SCENARIOS[self.scenario], controller=self.controller).system(over)


# In --quick, the gap of eq. (18) is moved to 1 <= t < 1.5 so that both jumps fit a short run.
_QUICK_GAP = {"reference.gap_start": 1.0, "reference.gap_end": 1.5}
# In --quick, the actuator loss is moved to 0.4 <= t < 0.55 s and the sine's period made 1 s for the
# contact (q_d beyond the wall for 0.37 < t < 0.63 s), so that each fault and its end fit 0.8 s.
_QUICK_LOSS = {"plant.loss_start": 0.4, "plant.loss_end": 0.55}
_QUICK_CONTACT = {"reference.period": 1.0}
PID_SMALL = {"controller.P": 500.0, "controller.I": 0.0, "controller.D": 100.0}
SWEEP_STEPS = (1e-5, 2e-5, 5e-5)
SWEEP_GAINS = (1.0, 1e2, 1e4, 1e5)
QUICK_SWEEP_STEPS = (1e-5, 5e-5)
QUICK_SWEEP_GAINS = (1.0, 1e5)

C2_200 = {"controller.c2": 200.0}
# The report's Faults section: PSMC vs PID on each fault, and the PSMC with c2 = 200; each run
# ends once its recovery has settled (the paper-gain PSMC settles ~1 s after the actuator loss).
FAULT_RUNS = (
    Run("actuator_loss_psmc", "actuator_loss", 4.0, 0.8, quick_overrides=_QUICK_LOSS),
    Run("actuator_loss_pid", "actuator_loss", 3.0, 0.8, controller="PID", quick_overrides=_QUICK_LOSS),
    Run("actuator_loss_psmc_c2_200", "actuator_loss", 3.0, 0.8, overrides=C2_200, quick_overrides=_QUICK_LOSS),
    Run("contact_psmc", "contact", 3.0, 0.8, quick_overrides=_QUICK_CONTACT),
    Run("contact_pid", "contact", 3.0, 0.8, controller="PID", quick_overrides=_QUICK_CONTACT),
    Run("sensor_noise_psmc", "sensor_noise", 1.5, 0.3),
    Run("sensor_noise_pid", "sensor_noise", 1.5, 0.3, controller="PID"),
)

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
    *FAULT_RUNS,
)
"""The runs of the validation report (``psmc report``): the paper's figures, the ablations and the fault runs."""


def sweep_runs(quick: bool = False) -> tuple[Run, ...]:
    """The bound check's grid: the sine at several sample times h and switching gains k,
    and the gap and square scenarios at the coarser sample times (paper's k).

    Args:
        quick: The ``--quick`` report's smaller grid.

    Returns:
        The runs, untraced.
    """
    steps, gains = (QUICK_SWEEP_STEPS, QUICK_SWEEP_GAINS) if quick else (SWEEP_STEPS, SWEEP_GAINS)
    sine = tuple(Run(f"sweep_h{h:g}_k{k:g}", "sine", 2.0, 1.2, overrides={"controller.k": k}, step=h, traced=False)
                 for h in steps for k in gains)
    others = tuple(Run(f"sweep_{name}_h{h:g}", name, stop, 2.5, step=h, traced=False,
                       quick_overrides=_QUICK_GAP if name == "gap" else {})
                   for name, stop in (("gap", 6.0), ("square", 4.0)) for h in steps[1:])
    return sine + others


@dataclass(frozen=True)
class PlantRun(Run):
    """A report run on a plant spec's FMUs: ``base`` is its scenario from `for_plant`."""
    base: Scenario | None = None
    """The scenario on the spec's FMUs (`for_plant`)."""

    def system(self, quick: bool = False) -> System:
        """The run's loop: ``base`` with the overrides.

        Args:
            quick: Add the ``quick_overrides`` (the ``--quick`` report's run).

        Returns:
            The loop as a `System`.
        """
        return self.base.system(dict(self.overrides) | (dict(self.quick_overrides) if quick else {}))


def plant_report_runs(spec: Any, components: Mapping[str, str]) -> tuple[PlantRun, ...]:
    """The runs of ``psmc report --plant``: the sine on the spec's FMUs with the paper's $k = 10^5$ and
    with $k = 1$, the proxy mass varied, and the paper's literal surface (the keys of REPORT_RUNS).
    A spec whose gains are for a sample time (``[controller] sample_time``, a URDF spec's) runs
    at that step with its own k in place of the paper's $h = 10^{-5}$ and $k = 10^5$.

    Args:
        spec: The loaded plant spec (`plants.load.load`).
        components: {role: component name} of the spec's FMUs, from `plants.generate.names`.

    Returns:
        The five runs: sine, sine_k1, sine_mp_small, sine_mp_large, sine_literal.
    """
    sine = for_plant("sine", spec, components)
    step = spec.sample_time
    paper = {} if step else {"controller.k": 1e5}

    def run(key, stop, quick_stop, **over):
        return PlantRun(key, "sine", stop, quick_stop, controller=sine.controller, base=sine, step=step or Run.step,
                        overrides=paper | {f"controller.{k}": v for k, v in over.items()})

    return (run("sine", 10.0, 1.5), run("sine_k1", 4.0, 1.5, k=1.0), run("sine_mp_small", 2.0, 0.5, m_p=1e-3),
            run("sine_mp_large", 2.0, 0.5, m_p=1e3), run("sine_literal", 2.0, 1.0, surface="literal"))
