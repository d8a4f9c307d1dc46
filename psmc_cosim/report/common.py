"""What every part of the report shares: the claim and section records, the verdicts, the
formulas as LaTeX (rendered as MathML), number formats and the time-series figure."""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from .. import figures, interactive
from ..cosim import scenarios

HOLDS, CHANGED, FAILS = "holds", "holds after a stated change", "does not hold"
# metrics.FORMULAS (the plain-text definitions) written once more as $LaTeX$, for the report's MathML.
FORMULAS_TEX = {
    "max_tracking_error": r"$E_{\max} = \max_{t \ge t_0} |q(t) - q_d(t)|$",
    "overshoot": r"$\mathrm{OS} = 100\,\% \cdot \max\left(0, \max_{t_j \le t < t_j + W} \mathrm{sgn}(\Delta q_d)\,"
                 r"(q - q_d)\right) / |\Delta q_d|$, $\Delta q_d$ the jump of $q_d$ at $t_j$",
    "settling_time": r"$T_s = \left(\text{last } t \in [t_j, t_j + W) \text{ with } |q - q_d| > 2\,\%\,|\Delta q_d|\right)"
                     r" - t_j$",
    "reaching_time": r"$t_r$ = first $t \ge t_j$ at which $s$ changes sign",
    "sup_s": r"$S = \max_{t \ge t_r} |s(t)|$",
    "chattering_index": r"$C = \frac{1}{T} \sum_k |r_{k+1} - r_k|$, $r = x - \mathrm{MA}_W(x)$ ($x$ minus its centred "
                        r"moving average over $W = 1$ ms, rounded to an odd number of samples)",
    "lumped_disturbance": r"$d = \ddot{q} - \hat{f}_1$ (plant.qdd minus controller.fhat1: the true acceleration minus "
                          r"the controller's model of it)",
}
_MATH = re.compile(r"\$\$(.+?)\$\$|\$(.+?)\$")


def mathml(text):
    """``text`` as HTML with each $LaTeX$ (inline) or $$LaTeX$$ (a block) converted to MathML."""
    import markupsafe
    from latex2mathml.converter import convert

    out, end = [], 0
    for m in _MATH.finditer(text):
        out.append(str(markupsafe.escape(text[end:m.start()])))
        out.append(convert(m.group(1), display="block") if m.group(1) else convert(m.group(2)))
        end = m.end()
    return markupsafe.Markup("".join(out) + str(markupsafe.escape(text[end:])))



@dataclass
class Outcome:
    run: scenarios.Run
    frame: object | None           # pandas DataFrame of the kept columns
    diverged_at: float | None = None
    message: str = ""
    monitor: dict = field(default_factory=dict)   # the Monitor FMU's outputs at the end of the run
    envelope: dict = field(default_factory=dict)  # {channel: DataFrame(lo, hi)}: min/max of every step per bucket
    windows: list = field(default_factory=list)   # [(label, DataFrame of the kept columns at every step)]
    step: float = 0.0

    @property
    def t(self):
        return self.frame.index.to_numpy()

    def col(self, name):
        return self.frame[name].to_numpy() if name in self.frame else None

    def _values(self, frame, name, minus):
        return frame[name].to_numpy() - (frame[minus].to_numpy() if minus else 0.0)

    def signal(self, label, name, minus=None, until=None):
        """``name`` (minus ``minus``) of this run up to ``until`` s as a plotted Signal: its trace
        (the static SVG), the exact min/max of every step per pixel column (measure.CHANNELS, the
        Envelope FMU's) and its windows of every step (the interactive plot)."""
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
        else:  # not recorded at every step (measure.PLOTTED): the trace's samples
            envelope = interactive.envelope_of(t, x)
        wins = tuple(interactive.Window(float(w.index[0]), self.step, self._values(w, name, minus)[w.index.to_numpy() <= until],
                                        label) for label, w in self.windows if w.index[0] <= until and name in w)
        return Signal(label, t, x, interactive.Series(label, envelope=envelope, windows=wins, exact=env is not None and len(env) > 0))


@dataclass
class Claim:
    claim: str
    where: str
    how: str
    number: str
    verdict: str
    tex: str = ""      # "how measured" with its formulas as $LaTeX$ (rendered as MathML); ``how`` is the plain text


@dataclass
class Section:
    title: str
    claim: str
    svg: str
    rows: list = field(default_factory=list)   # (quantity, value)
    text: str = ""                             # may hold $LaTeX$ formulas (rendered as MathML)
    table: tuple = ()                          # (header, rows): a comparison table, e.g. PSMC vs PID
    anchor: str = ""                           # the heading's id


@dataclass(frozen=True)
class Signal:
    """A plotted signal: ``t``, ``x`` the trace (the static SVG), ``series`` the interactive plot's."""
    label: str
    t: object
    x: object
    series: interactive.Series


def _svg(series, ylabel, title, logy=False):
    """[Signal or (label, t, x)] against time: an interactive plot (interactive.plot) with its static
    SVG (figures.time_series, drawn now or deferred: write_report), both of the exact min/max of
    every step per column where the run recorded it."""
    signals = [s if isinstance(s, Signal) else
               Signal(s[0], s[1], s[2], interactive.Series(s[0], envelope=interactive.envelope_of(s[1], s[2]), exact=False))
               for s in series]
    lines = [(s.label, *(interactive.zigzag(s.series.envelope) if s.series.exact else figures.downsample(s.t, s.x)))
             for s in signals]   # the exact envelope of every step where there is one, else the trace
    svg = figures.draw(figures.time_series, lines, ylabel, title, logy)
    return str(interactive.plot([s.series for s in signals], title, ylabel, svg=svg, logy=logy))



def _fmt(x, unit=""):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    return f"{x:.3g}{(' ' + unit) if unit else ''}"


def _settling(ts, width):
    return f"> {width:g} s (not settled in the window)" if math.isinf(ts) else _fmt(ts, "s")


def _param(run, quick, key):
    return run.system(quick).get(key)



def _is_psmc(run):
    return run.controller.endswith("PSMC")



def _fmt_complex(z):
    z = complex(*z) if isinstance(z, (tuple, list)) else complex(z)
    return f"{z.real:.3g}{z.imag:+.3g}j" if z.imag else f"{z.real:.3g}"


def _e_max(o):
    """max |q - q_d| over every step from t0 = min(1 s, half the run) on (the Monitor's)."""
    return o.monitor["max_error"]
