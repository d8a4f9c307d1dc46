"""What every part of the report shares: the verdicts, the claim and section records, a run's
outcome (``Outcome``) and the few numbers every check reads of it."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from .. import interactive
from ..cosim import scenarios

if TYPE_CHECKING:
    import numpy as np

HOLDS, CHANGED, FAILS = "holds", "holds after a stated change", "does not hold"


@dataclass
class Outcome:
    """What one report run left: its Run, the kept columns, the divergence time and message if any, the Monitor's
    final outputs, the per-pixel envelopes and the windows of every step, and the step it ran at."""
    run: scenarios.Run
    """The report run."""
    frame: object | None
    """The pandas DataFrame of the kept columns, indexed by time."""
    diverged_at: float | None = None
    """The time the run diverged (s), None if it did not."""
    message: str = ""
    """Why it stopped early, "" if it did not."""
    monitor: dict = field(default_factory=dict)
    """The Monitor FMU's outputs at the end of the run."""
    envelope: dict = field(default_factory=dict)
    """{channel: DataFrame(lo, hi)}: min/max of every step per bucket."""
    windows: list = field(default_factory=list)
    """[(label, DataFrame of the kept columns at every step)]."""
    step: float = 0.0
    """The communication step it ran at (s)."""

    @property
    def t(self) -> np.ndarray:
        """The kept times [s] as a numpy array."""
        return self.frame.index.to_numpy()

    def col(self, name: str) -> np.ndarray | None:
        """A kept column.

        Args:
            name: The column (``instance.variable``).

        Returns:
            Its values as a numpy array, None when the run did not keep it.
        """
        return self.frame[name].to_numpy() if name in self.frame else None

    def _values(self, frame, name, minus):
        return frame[name].to_numpy() - (frame[minus].to_numpy() if minus else 0.0)

    def signal(self, label: str, name: str, minus: str | None = None, until: float | None = None) -> Signal:
        """``name`` (minus ``minus``) of this run up to ``until`` s as a plotted Signal: its trace
        (the static SVG), the exact min/max of every step per pixel column (plotted.CHANNELS, the
        Envelope FMU's) and its windows of every step (the interactive plot).

        Args:
            label: The legend's label.
            name: The kept column.
            minus: A column subtracted from it (e.g. the reference), or None.
            until: The last time plotted (s; None: the whole run).

        Returns:
            The signal.
        """
        until = math.inf if until is None else until
        keep = self.t <= until
        t, x = self.t[keep], self._values(self.frame, name, minus)[keep]
        env = self.envelope.get(name if minus is None else f"{name}-{minus}")
        if env is not None and len(env):
            env = env[env.index.to_numpy() < until]
            lo, hi = env["lo"].to_numpy().copy(), env["hi"].to_numpy().copy()
            lo[-1], hi[-1] = min(lo[-1], x[-1]), max(hi[-1], x[-1])   # the last sample, after the last bucket
            dt = float(env.index[1] - env.index[0]) if len(env) > 1 else float(t[-1] - t[0]) or 1.0
            envelope = interactive.fold(float(env.index[0]), dt, lo, hi)
        else:  # not recorded at every step (plotted.PLOTTED): the trace's samples
            envelope = interactive.envelope_of(t, x)
        wins = tuple(interactive.Window(float(w.index[0]), self.step, self._values(w, name, minus)[w.index.to_numpy() <= until],
                                        label) for label, w in self.windows if w.index[0] <= until and name in w)
        return Signal(label, t, x, interactive.Series(label, envelope=envelope, windows=wins, exact=env is not None and len(env) > 0))


@dataclass
class Claim:
    """One row of the report's claims table: the paper's claim, where the paper makes it, how it was measured
    (``how``, and ``tex`` with its formulas), the number measured and the verdict."""
    claim: str
    """The paper's claim."""
    where: str
    """Where the paper makes it (section, equation, figure)."""
    how: str
    """How it was measured, as plain text."""
    number: str
    """The number measured."""
    verdict: str
    """holds, holds after a stated change, or does not hold."""
    tex: str = ""
    """``how`` with its formulas as $LaTeX$ (rendered as MathML)."""


@dataclass
class Section:
    """One section of the report: its title, the claim it examines, its figure (SVG), its (quantity, value) rows,
    text, an optional comparison table and its heading's anchor."""
    title: str
    """The section's title."""
    claim: str
    """The claim it examines."""
    svg: str
    """Its figure (SVG text)."""
    rows: list = field(default_factory=list)
    """Its (quantity, value) rows."""
    text: str = ""
    """Its text; may hold $LaTeX$ formulas (rendered as MathML)."""
    table: tuple = ()
    """(header, rows): a comparison table, e.g. PSMC vs PID."""
    anchor: str = ""
    """The heading's id."""


@dataclass(frozen=True)
class Signal:
    """A plotted signal: ``t``, ``x`` the trace (the static SVG), ``series`` the interactive plot's."""
    label: str
    t: object
    x: object
    series: interactive.Series


def run_param(run, quick, key):
    """The value of parameter ``key`` in ``run``'s system (a list for an n-DOF array)."""
    return run.system(quick).get(key)


def is_psmc(run):
    return run.controller.endswith("PSMC")


LITERAL = 1
r"""The PSMC's ``surface`` value of the paper's literal $e_3 = \hat f_1 - \hat f_1(x_{1d}, x_{2d}, x_3, x_4)$ (0: the
working $e_3 = \hat f_1 - \ddot q_d$)."""


def is_literal(run, quick):
    r"""Whether the run's PSMC uses the paper's literal surface, under which the bounds of
    bound_claims.py (derived from $\dot s = -k\,\mathrm{sgn}\,s - \lambda s + (C_2 + J_2) d$) have no premise."""
    return is_psmc(run) and run.system(quick).get("controller.surface") in (LITERAL, "literal")


def max_error(o):
    """max |q - q_d| over every step from t0 = min(1 s, half the run) on (the Monitor's)."""
    return o.monitor["max_error"]
