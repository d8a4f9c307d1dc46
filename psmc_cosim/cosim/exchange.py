r"""The Plant as a Model Exchange FMU inside the co-simulation loop, integrated by the master.

`psmc simulate --plant-interface model-exchange` instantiates the Plant's Model Exchange
interface (the same FMU) and replaces its doStep by `Stepper`, which advances the continuous
states $x = (q, \dot q)$ from $t_k$ to $t_k + h$ with $u$ held:

* ``rk4`` (default): $n_{sub}$ classical RK4 sub-steps of $\Delta t = h / n_{sub}$, each
  $K_1 = f(t, X)$, $K_2 = f(t + \Delta t/2, X + (\Delta t/2) K_1)$, $K_3 = f(t + \Delta t/2, X + (\Delta t/2) K_2)$,
  $K_4 = f(t + \Delta t, X + \Delta t\, K_3)$, $X \leftarrow X + \frac{\Delta t}{6} (K_1 + 2 K_2 + 2 K_3 + K_4)$, with
  $f$ from fmi2GetDerivatives after fmi2SetTime / fmi2SetContinuousStates; the same operations in the
  same order as the Plant's doStep, so the loop's numbers equal the co-simulation's bit for bit.
  A time event (the actuator-loss window's edges) falling on or before a sub-step's start is
  handled in Event Mode there, which is where doStep decides the loss.
* ``cvode``: fmpy's CVode (BDF, Newton) with relative tolerance ``rtol`` (absolute: rtol times
  the nominals, 1), stopping at time events and at roots of the event indicators.

After each step the Plant goes through Event Mode at $t_k + h$ (its discrete states: the loss
mode and the sensor-noise sample), so that the exchange at $t_k + h$ reads the outputs doStep
would give.
"""
from __future__ import annotations

import ctypes
import math

import numpy as np

from ..errors import ParameterError

INTERFACES = ("co-simulation", "model-exchange")
SOLVERS = ("rk4", "cvode")
"""The integrators of a Model Exchange plant: fixed-step RK4 or CVode (variable step, ``rtol``)."""


class Options:
    """How the master integrates a Model Exchange plant: ``solver`` (SOLVERS) and CVode's ``rtol``.

    Args:
        solver: ``"rk4"`` (fixed step, the master's step divided into substeps) or ``"cvode"``.
        rtol: CVode's relative tolerance, in (0, 1).

    Raises:
        ParameterError: an unknown solver, or rtol outside (0, 1).
    """

    def __init__(self, solver: str = "rk4", rtol: float = 1e-12):
        if solver not in SOLVERS:
            raise ParameterError(f"solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
        if not (isinstance(rtol, float | int) and 0 < rtol < 1):
            raise ParameterError(f"rtol (CVode's relative tolerance) must be in (0, 1), got {rtol!r}")
        self.solver, self.rtol = solver, float(rtol)


def options(plant_interface: str = "co-simulation", solver: str = "rk4", rtol: float = 1e-12) -> Options | None:
    """Options for a Model Exchange plant, or None for the co-simulation one.

    Args:
        plant_interface: ``"co-simulation"`` or ``"model-exchange"``.
        solver: The Model Exchange plant's integrator (SOLVERS).
        rtol: CVode's relative tolerance, in (0, 1).

    Returns:
        The options, or None for a co-simulation plant.

    Raises:
        ParameterError: an unknown interface or solver, or rtol out of range.
    """
    if plant_interface not in INTERFACES:
        raise ParameterError(f"plant_interface must be one of {', '.join(INTERFACES)}, got {plant_interface!r}")
    return Options(solver, rtol) if plant_interface == "model-exchange" else None


class _NoInput:
    def apply(self, *args, **kwargs):  # the master sets u itself, before each step
        pass


class Stepper:
    """The doStep of a Model Exchange plant: ``stepper(t, h)`` (ctypes doubles) returns an FMI
    status (0 OK, 3 Error, the FMU's message in the slave's log)."""

    def __init__(self, slave, component, n_sub, opts):
        self.fmu, self.version, self.opts = slave.fmu, slave.version, opts
        self.nx, self.nz = component.n_states, component.n_event_indicators
        self.n_sub = int(n_sub)
        self.x = np.zeros(self.nx)
        self.dx = np.zeros(self.nx)
        self.next_event = math.inf
        self.solver = None

    def _derivatives(self, t, x):
        self.fmu.setTime(t)
        self.fmu.setContinuousStates(x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), self.nx)
        if self.version == 2:
            self.fmu.getDerivatives(self.dx.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), self.nx)
        else:
            self.fmu.getContinuousStateDerivatives(self.dx.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), self.nx)
        return self.dx.copy()

    def event(self, t):
        """Event Mode at t: the discrete states, the next time event; back to Continuous-Time Mode."""
        if self.started:  # else: just out of Initialization Mode, in Event Mode already
            self.fmu.enterEventMode()
        self.fmu.setTime(t)
        update = self.fmu.newDiscreteStates if self.version == 2 else self.fmu.updateDiscreteStates
        *_, defined, nxt = update()
        self.next_event = nxt if defined else math.inf
        self.fmu.enterContinuousTimeMode()
        self.started = True

    def start(self, t0):
        """After exitInitializationMode (the FMU in Event Mode): the first event, the states."""
        self.started = False
        self.event(t0)
        self.fmu.getContinuousStates(self.x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), self.nx)

    def __call__(self, t_c, h_c):
        try:
            t, h = t_c.value, h_c.value
            (self._rk4 if self.opts.solver == "rk4" else self._cvode)(t, h)
            self.fmu.setTime(t + h)
            self.fmu.setContinuousStates(self.x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), self.nx)
            self.event(t + h)
        except Exception:  # fmpy raised on an error status: the FMU logged why
            return 3
        return 0 if np.isfinite(self.x).all() else 3

    def _rk4(self, t, h):
        dt = h / self.n_sub
        c, d6 = 0.5 * dt, dt / 6.0
        x = self.x
        for k in range(self.n_sub):
            ts = t + k * dt
            if k and ts >= self.next_event:
                self.fmu.setTime(ts)
                self.fmu.setContinuousStates(x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), self.nx)
                self.event(ts)
            k1 = self._derivatives(ts, x)
            k2 = self._derivatives(ts + c, x + c * k1)
            k3 = self._derivatives(ts + c, x + c * k2)
            k4 = self._derivatives(ts + dt, x + dt * k3)
            x = x + d6 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        self.x = x

    def _cvode(self, t, h):
        from fmpy.sundials import CVodeSolver

        fmu, nx = self.fmu, self.nx
        get_dx = fmu.getDerivatives if self.version == 2 else fmu.getContinuousStateDerivatives
        get_z = fmu.getEventIndicators
        set_x = fmu.setContinuousStates
        fmu.setContinuousStates(self.x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), nx)
        solver = CVodeSolver(nx, self.nz, fmu.getContinuousStates, set_x, get_dx, get_z,
                             fmu.getNominalsOfContinuousStates, fmu.setTime, _NoInput(), t, maxStep=h,
                             relativeTolerance=self.opts.rtol, maxNumSteps=100000)
        end, time = t + h, t
        while time < end:
            target = min(end, self.next_event)
            event, _, time = solver.step(time, target)
            if event or (time >= self.next_event and time < end):
                fmu.setTime(time)
                self.event(time)
                solver.reset(time)
        fmu.getContinuousStates(self.x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), nx)
