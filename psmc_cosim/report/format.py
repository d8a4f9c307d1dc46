"""How the report writes what it measured: numbers (``fmt`` and its kin), the formulas as
LaTeX rendered as MathML, and signals against time as an interactive plot with its static SVG."""
from __future__ import annotations

import math
import re

from .. import figures, interactive
from .records import Signal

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


def fmt(x, unit=""):
    """A number to 3 significant digits with its unit; "n/a" for None or NaN, "inf" for infinity."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    return f"{x:.3g}{(' ' + unit) if unit else ''}"


def fmt_settling(ts, width):
    """A settling time, or that it did not settle in the window of ``width`` s."""
    return f"> {width:g} s (not settled in the window)" if math.isinf(ts) else fmt(ts, "s")


def fmt_complex(z):
    """A complex number (or a (re, im) pair) as 1.5-2j, a real one as 1.5."""
    z = complex(*z) if isinstance(z, (tuple, list)) else complex(z)
    return f"{z.real:.3g}{z.imag:+.3g}j" if z.imag else f"{z.real:.3g}"


def tex_g(x):
    """A number as LaTeX: 1e+05 -> 10^{5}, 2e-05 -> 2 \\cdot 10^{-5}, 200 -> 200."""
    text = f"{x:g}"
    if "e" not in text:
        return text
    mantissa, exp = text.split("e")
    power = f"10^{{{int(exp)}}}"
    return power if mantissa == "1" else f"{mantissa} \\cdot {power}"


def time_plot(series, ylabel, title, logy=False):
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
