"""A co-simulation system declared once: instances of components, their connections
and parameter values. The fmpy master runs it (and, later, the SSP export and the
container FMU read the same object)."""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from ..building.components import load
from ..building.sizing import sized_name
from ..errors import ParameterError

if TYPE_CHECKING:
    from ..building.declared import Component, Variable


@dataclass
class System:
    """``instances`` maps instance name to component name, in Gauss–Seidel order;
    ``connections`` are (``"src.output"``, ``"dst.input"``) pairs; ``parameters`` maps
    instance name to {parameter: value} (only values that differ from the start)."""

    instances: dict[str, str]
    """``{instance name: component name}``, in Gauss–Seidel order."""
    connections: list[tuple[str, str]]
    """``("src.output", "dst.input")`` pairs, arrays expanded element by element."""
    parameters: dict[str, dict[str, float]] = field(default_factory=dict)
    """``{instance: {parameter: value}}``, the values set (checked against the declarations)."""

    def __post_init__(self):
        self.connections = [pair for src, dst in self.connections for pair in self._expand(src, dst)]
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

    def component(self, instance: str) -> Component:
        """The Component (its model description) of an instance.

        Args:
            instance: The instance's name.

        Returns:
            Its component's declaration.

        Raises:
            ParameterError: No such instance (the error names the instances).
        """
        try:
            return load(self.instances[instance])
        except KeyError:
            raise ParameterError(f"unknown instance {instance!r}; instances: {', '.join(self.instances)}") from None

    def variable(self, key: str) -> Variable:
        """The Variable ``instance.name`` (a scalar, or an element ``q[2]``).

        Args:
            key: ``"instance.name"`` or ``"instance.name[i]"``.

        Returns:
            The declared variable.

        Raises:
            ParameterError: A malformed key, an unknown instance or an element that is not there
                (naming the allowed indices).
        """
        inst, _, name = key.partition(".")
        if not name:
            raise ParameterError(f"expected instance.variable, got {key!r}")
        comp = self.component(inst)
        base, bracket, _ = name.partition("[")
        if bracket and name not in {v.name for v in comp.variables}:
            elements = comp.array(base)
            allowed = (f"allowed: {elements[0].base}[1] .. {elements[-1].name}" if elements[0].index
                       else f"{base} is a scalar (no index)")
            raise ParameterError(f"{key}: no such element of {inst}.{base}; {allowed}")
        return comp.variable(name)

    def elements(self, key: str) -> list[str]:
        """The keys of the elements of ``instance.name``.

        Args:
            key: ``"instance.name"`` (an array, a scalar or one element).

        Returns:
            An array's ``instance.q[1]``, ...; a scalar's or an element's own key.

        Raises:
            ParameterError: A malformed key or an unknown instance or variable.
        """
        inst, _, name = key.partition(".")
        if not name:
            raise ParameterError(f"expected instance.variable, got {key!r}")
        comp = self.component(inst)
        if name in {v.name for v in comp.variables} or "[" in name:
            self.variable(key)
            return [key]
        return [f"{inst}.{v.name}" for v in comp.array(name)]

    def _expand(self, src, dst):
        """A connection as element connections: two arrays of equal size element by element."""
        sources, targets = self.elements(src), self.elements(dst)
        if len(sources) != len(targets):
            raise ParameterError(f"connection {src} -> {dst}: {len(sources)} element(s) to {len(targets)}; "
                                 f"connect arrays of equal size, or single elements such as {targets[0]}")
        return list(zip(sources, targets))

    def set(self, key: str, value: Any) -> System:
        """Set parameter ``instance.name`` after checking it against the declaration.

        Args:
            key: The parameter; on an array (``controller.c1`` of an n-DOF controller) every
                element, ``controller.c1[2]`` one.
            value: A number (on an array: every element), a list of n (one each), or for an
                Integer parameter with named choices the name.

        Returns:
            This system (changed in place).

        Raises:
            ParameterError: Not a parameter, a wrong count of values, an unknown choice or a value
                outside the declared range.
        """
        keys = self.elements(key)
        if len(keys) > 1 or keys[0] != key:
            values = list(value) if isinstance(value, list | tuple) else [value] * len(keys)
            if len(values) != len(keys):
                raise ParameterError(f"{key} takes one value or {len(keys)} (one per element), got {len(values)}")
            for k, x in zip(keys, values):
                self.set(k, x)
            return self
        inst, _, name = key.partition(".")
        var = self.variable(key)
        if var.causality != "parameter":
            raise ParameterError(f"{key} is not a parameter (it is an {var.causality})")
        choices = self.component(inst).choices.get(var.base)
        if choices and isinstance(value, str) and value in choices:
            value = choices.index(value)
        elif choices and isinstance(value, str) and not _is_number(value):
            raise ParameterError(f"{key} must be one of {', '.join(choices)}, got {value!r}")
        self.parameters.setdefault(inst, {})[name] = var.check(value, where=f"{inst}.")
        return self

    def get(self, key: str) -> Any:
        """A parameter's value (its start unless set).

        Args:
            key: ``"instance.name"`` (an array or a scalar) or one element.

        Returns:
            The value; an array's as a list of its elements'.
        """
        keys = self.elements(key)
        if len(keys) > 1 or keys[0] != key:
            return [self.get(k) for k in keys]
        inst, _, name = key.partition(".")
        var = self.variable(key)
        return self.parameters.get(inst, {}).get(name, var.start)

    def changed(self) -> dict[str, dict[str, float]]:
        """The parameters whose value differs from the FMU's start value: all that a master needs
        to set (the others are the FMU's own already).

        Returns:
            ``{instance: {parameter: value}}``.
        """
        out = {}
        for inst, values in self.parameters.items():
            comp = self.component(inst)
            kept = {name: value for name, value in values.items() if value != comp.variable(name).start}
            if kept:
                out[inst] = kept
        return out

    def describe_changes(self) -> str:
        """One line naming what a run sets (`changed`), for the log.

        Returns:
            ``"sets controller.k = ..., ..."``, or a line saying nothing is set.
        """
        changed = self.changed()
        if not changed:
            return "sets no parameter: every FMU runs at its start values"
        return "sets " + ", ".join(f"{inst}.{name} = {value:.17g}" for inst, values in changed.items()
                                   for name, value in values.items())

    def outputs(self) -> list[str]:
        """Every instance's outputs, in instance order (the recorded columns).

        Returns:
            ``["instance.output", ...]``.
        """
        return [f"{inst}.{v.name}" for inst in self.instances for v in self.component(inst).of("output")]

    def with_parameters(self, **values: Any) -> System:
        """A copy with parameters set: ``with_parameters(**{"controller.k": 1.0})``.

        Args:
            **values: ``{"instance.name": value}``, each as `set` takes it.

        Returns:
            The new System; this one is not changed.

        Raises:
            ParameterError: A value `set` refuses.
        """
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


def closed_loop(controller: str = "PSMC", parameters: dict[str, dict[str, Any]] | None = None,
                plant: str = "Plant", reference: str | None = None) -> System:
    """The paper's loop: reference -> controller -> plant, plant feeding back its measured
    q_meas and qd_meas (equal to q and qd bit for bit unless the plant's sensor noise is on).
    Components by name, connections by base name: for an n-DOF loop (e.g. "PID2" and a 2-DOF
    plant) every connection joins whole arrays. ``reference``: the Reference of the
    controller's n ("Reference", "Reference2", ...) unless given.

    Args:
        controller: the controller component ("PSMC", "SMC", "PID", an n-DOF "PSMC2", ...).
        parameters: {"instance": {"param": value}} for the instances reference, controller, plant.
        plant: the plant component.
        reference: the Reference component (None: the one of the controller's n).

    Returns:
        The System of instances ``reference``, ``controller`` and ``plant``.
    """
    if reference is None:
        reference = sized_name("Reference", load(controller).n)
    connections = [(f"reference.{v}", f"controller.{v}") for v in ("q_d", "qd_d", "qdd_d", "qddd_d")]
    connections += [("plant.q_meas", "controller.q"), ("plant.qd_meas", "controller.qd"), ("controller.u", "plant.u")]
    return System(instances={"reference": reference, "controller": controller, "plant": plant},
                  connections=connections, parameters=parameters or {})


# The Monitor's inputs by group: each is (Monitor input, the loop's outputs it may come from, the
# first one the loop has; e1: a PID's is e). Every connection costs a get and a set per step, so a
# loop connects only the groups its metrics need.
MONITOR_GROUPS = {
    "tracking": {"e1": ("controller.e1", "controller.e"), "s": ("controller.s",), "u": ("controller.u",),
                 "p": ("controller.p",), "q": ("plant.q",), "q_d": ("reference.q_d",)},
    "bound": {"qdd": ("plant.qdd",), "qd": ("plant.qd",), "fhat1": ("controller.fhat1",),
              "dfhat1_dx2": ("controller.dfhat1_dx2",), "f_smc": ("controller.f_smc",), "pd": ("controller.pd",)},
    "fault": {"f_contact": ("plant.f_contact",), "u_applied": ("plant.u_applied",), "q_meas": ("plant.q_meas",),
              "qd_meas": ("plant.qd_meas",), "qd": ("plant.qd",)},
    "range": {"qd": ("plant.qd",)},  # with tracking's q and u: the box of the operating range
}
"""The Monitor's inputs by group (tracking, bound, fault, range): {Monitor input: the loop outputs it may come from, first found wins}."""
# Parameters the Monitor takes from the loop: the controller's for its bound quantities, the
# plant's actuator-loss window as its known fault window.
TIED = {"controller.c2": "monitor.c2", "controller.m_p": "monitor.m_p", "controller.k": "monitor.k",
        "controller.lambda": "monitor.lambda", "plant.loss_start": "monitor.fault_start",
        "plant.loss_end": "monitor.fault_end"}


def _base(key):
    return key.partition("[")[0]


def monitor_for(system: System) -> str:
    """The Monitor component of a loop.

    Args:
        system: A closed loop (`closed_loop`).

    Returns:
        ``"Monitor"`` for one coordinate, ``f"Monitor{n}"`` for the n of its controller.
    """
    return sized_name("Monitor", system.component("controller").n)


def with_monitor(system: System, parameters: dict[str, Any] | None = None,
                 groups: tuple[str, ...] = tuple(MONITOR_GROUPS)) -> System:
    r"""A copy of a closed loop with a Monitor FMU (instance ``monitor``, sized to the loop's n)
    fed by the loop's outputs of MONITOR_GROUPS ``groups`` (tracking: e1, s, u, p, q, q_d; bound:
    the PSMC's sampled-bound signals; fault: the plant's fault and measured outputs; range: $\dot q$ for
    the range of $q$, $\dot q$, $u$) where the loop has them: the running metrics of every step, inside any
    master or container. For several coordinates each connection joins whole arrays (element i to element i;
    dfhat1_dx2 the $n \times n$ matrix). Inputs left unconnected stay 0. Parameters in TIED are copied
    from the loop (per element for arrays).

    Args:
        system: a closed loop (`closed_loop`).
        parameters: the Monitor's parameters beyond those tied to the loop; they win over the tied ones.
        groups: the names of MONITOR_GROUPS to connect (tracking always is).

    Returns:
        A new System with the instance ``monitor``; ``system`` is not changed.
    """
    outputs = {_base(o) for o in system.outputs()}
    ports = {port: sources for g in ("tracking", *groups) for port, sources in MONITOR_GROUPS[g].items()}
    connections = [(next(s for s in sources if s in outputs), f"monitor.{port}")
                   for port, sources in ports.items() if outputs & set(sources)]
    own = {f"{i}.{v.base or v.name}" for i in ("controller", "plant") for v in system.component(i).of("parameter")}
    tied = {target.partition(".")[2]: system.get(source) for source, target in TIED.items() if source in own}
    return System(instances={**system.instances, "monitor": monitor_for(system)},
                  connections=[*system.connections, *connections],
                  parameters={**copy.deepcopy(system.parameters), "monitor": tied | dict(parameters or {})})
