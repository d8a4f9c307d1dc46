"""What every part of the report shares: the claim and section records, the verdicts, the
formulas as LaTeX (rendered as MathML), number formats and the time-series figure."""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from .. import figures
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

    @property
    def t(self):
        return self.frame.index.to_numpy()

    def col(self, name):
        return self.frame[name].to_numpy() if name in self.frame else None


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


def _svg(series, ylabel, title, logy=False):
    """[(label, t, x)] against time (figures.time_series), drawn now or deferred (write_report)."""
    series = [(label, *figures.downsample(t, x)) for label, t, x in series]
    return figures.draw(figures.time_series, series, ylabel, title, logy)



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
