"""A co-simulation system declared once: instances of components, their connections
and parameter values. The fmpy master runs it (and, later, the SSP export and the
container FMU read the same object)."""
from __future__ import annotations

import copy
from dataclasses import dataclass, field

from .components import load
from .errors import ParameterError


@dataclass
class System:
    """``instances`` maps instance name to component name, in Gauss–Seidel order;
    ``connections`` are (``"src.output"``, ``"dst.input"``) pairs; ``parameters`` maps
    instance name to {parameter: value} (only values that differ from the start)."""

    instances: dict[str, str]
    connections: list[tuple[str, str]]
    parameters: dict[str, dict[str, float]] = field(default_factory=dict)

    def __post_init__(self):
        for src, dst in self.connections:
            s, d = self.variable(src), self.variable(dst)
            if s.causality != "output" or d.causality != "input":
                raise ParameterError(f"connection {src} -> {dst} must go from an output to an input")
        inputs = [dst for _, dst in self.connections]
        if len(inputs) != len(set(inputs)):
            raise ParameterError("an input is connected twice")
        params, self.parameters = self.parameters, {}
        for inst, values in params.items():
            for name, value in values.items():
                self.set(f"{inst}.{name}", value)

    def component(self, instance):
        try:
            return load(self.instances[instance])
        except KeyError:
            raise ParameterError(f"unknown instance {instance!r}; instances: {', '.join(self.instances)}") from None

    def variable(self, key):
        inst, _, name = key.partition(".")
        if not name:
            raise ParameterError(f"expected instance.variable, got {key!r}")
        return self.component(inst).variable(name)

    def set(self, key, value):
        """Set parameter ``instance.name`` after checking it against the declaration.
        Integer parameters with named choices also accept the name."""
        inst, _, name = key.partition(".")
        var = self.variable(key)
        if var.causality != "parameter":
            raise ParameterError(f"{key} is not a parameter (it is an {var.causality})")
        choices = self.component(inst).choices.get(name)
        if choices and isinstance(value, str) and value in choices:
            value = choices.index(value)
        elif choices and isinstance(value, str) and not _is_number(value):
            raise ParameterError(f"{key} must be one of {', '.join(choices)}, got {value!r}")
        self.parameters.setdefault(inst, {})[name] = var.check(value, where=f"{inst}.")
        return self

    def get(self, key):
        inst, _, name = key.partition(".")
        var = self.variable(key)
        return self.parameters.get(inst, {}).get(name, var.start)

    def with_parameters(self, **values):
        """A copy with parameters set: ``with_parameters(**{"controller.k": 1.0})``."""
        other = copy.deepcopy(self)
        for key, value in values.items():
            other.set(key, value)
        return other


def _is_number(text):
    try:
        float(text)
        return True
    except ValueError:
        return False


def closed_loop(controller="PSMC", parameters=None, plant="Plant"):
    """The paper's loop: reference -> controller -> plant, plant feeding back its measured
    q_meas and qd_meas (equal to q and qd bit for bit unless the plant's sensor noise is on)."""
    connections = [(f"reference.{v}", f"controller.{v}") for v in ("q_d", "qd_d", "qdd_d", "qddd_d")]
    connections += [("plant.q_meas", "controller.q"), ("plant.qd_meas", "controller.qd"), ("controller.u", "plant.u")]
    return System(instances={"reference": "Reference", "controller": controller, "plant": plant},
                  connections=connections, parameters=parameters or {})


# Monitor input: the first of these outputs the controller has (e1: a PID's is e), then the plant's.
MONITOR_INPUTS = {"e1": ("e1", "e"), "s": ("s",), "u": ("u",), "p": ("p",), "fhat1": ("fhat1",),
                  "dfhat1_dx2": ("dfhat1_dx2",), "f_smc": ("f_smc",), "pd": ("pd",)}
PLANT_INPUTS = ("q", "qd", "qdd")
# Controller parameters the Monitor's bound quantities use: the Monitor takes the controller's values.
TIED = ("c2", "m_p", "k", "lambda")


def with_monitor(system, parameters=None):
    """A copy of a closed loop with a Monitor FMU (instance ``monitor``) reading the
    controller's e1 (a PID's e), s, u, p and the PSMC's bound signals where it has them, the
    plant's true q, qd, qdd and the reference's q_d: the running metrics of every step, inside
    any master or container. The Monitor's c2, m_p, k and lambda are the controller's (TIED)."""
    controller = system.component("controller")
    names = {v.name for v in controller.of("output")}
    connections = [(f"controller.{next(n for n in sources if n in names)}", f"monitor.{port}")
                   for port, sources in MONITOR_INPUTS.items() if names & set(sources)]
    connections += [(f"plant.{name}", f"monitor.{name}") for name in PLANT_INPUTS] + [("reference.q_d", "monitor.q_d")]
    own = {v.name for v in controller.of("parameter")}
    tied = {name: system.get(f"controller.{name}") for name in TIED if name in own}
    return System(instances={**system.instances, "monitor": "Monitor"},
                  connections=[*system.connections, *connections],
                  parameters={**copy.deepcopy(system.parameters), "monitor": tied | dict(parameters or {})})
