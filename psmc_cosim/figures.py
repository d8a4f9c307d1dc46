"""Figures as inline SVG, drawn now or deferred: inside ``deferring()``, ``draw(fn, *args)``
returns a placeholder and ``fill`` draws every deferred figure at once in worker processes
(matplotlib is single-threaded; the report's figures are independent)."""
from __future__ import annotations

import contextlib
import io
import re
from concurrent.futures import ProcessPoolExecutor
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Callable, Iterator, Sequence

    from matplotlib.figure import Figure
    from numpy.typing import ArrayLike

    Call = tuple[Callable[..., str], tuple]   # a deferred draw: (fn, args)

_PLACEHOLDER = re.compile(r"<!--figure (\d+)-->")
_DEFERRED = []   # the active deferral: a list of (fn, args), or none


def pyplot():
    """matplotlib.pyplot with the Agg backend (no display needed), imported on first use."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def svg_of(fig: Figure) -> str:
    """A matplotlib figure as inline SVG, the figure closed.

    Args:
        fig: The figure (laid out tight here).

    Returns:
        Its ``<svg>`` element, without the XML declaration.
    """
    fig.tight_layout()
    buf = io.StringIO()
    fig.savefig(buf, format="svg")
    pyplot().close(fig)
    text = buf.getvalue()
    return text[text.index("<svg"):]


def downsample(t: ArrayLike, x: ArrayLike, n: int = 2000) -> tuple[np.ndarray, np.ndarray]:
    """At most ~2n points of a signal: per bucket the min and the max, in time order, so that
    chattering stays visible.

    Args:
        t: The times.
        x: The values, one per time.
        n: The number of buckets.

    Returns:
        (times, values): the inputs themselves when they have at most 2n points.
    """
    t, x = np.asarray(t), np.asarray(x)
    if t.size <= 2 * n:
        return t, x
    edges = np.linspace(0, t.size, n + 1).astype(int)
    ts, xs = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        seg = x[a:b]
        i, j = a + int(np.argmin(seg)), a + int(np.argmax(seg))
        for k in sorted((i, j)):
            ts.append(t[k])
            xs.append(x[k])
    return np.array(ts), np.array(xs)


def time_series(series: Sequence[tuple[str, ArrayLike, ArrayLike]], ylabel: str, title: str, logy: bool = False) -> str:
    """[(label, t, x)] against time, one figure.

    Args:
        series: [(label, t, x)]: each drawn downsampled (`downsample`).
        ylabel: The y axis's label.
        title: The figure's title.
        logy: A log y axis.

    Returns:
        The figure as an inline SVG (`svg_of`).
    """
    fig, ax = pyplot().subplots(figsize=(9.5, 3.0), dpi=100)
    for label, t, x in series:
        ax.plot(*downsample(t, x), label=label, linewidth=0.9)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    if logy:
        ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    return svg_of(fig)


def draw(fn: Callable[..., str], *args: Any) -> str:
    """A figure drawn now, or a placeholder for it inside ``deferring()``.

    Args:
        fn: The function that draws it, returning SVG (picklable: `fill` may call it in another process).
        *args: Its arguments.

    Returns:
        ``fn(*args)``, or inside ``deferring()`` the placeholder that `fill` replaces.
    """
    if not _DEFERRED:
        return fn(*args)
    calls = _DEFERRED[-1]
    calls.append((fn, args))
    return f"<!--figure {len(calls) - 1}-->"


@contextlib.contextmanager
def deferring() -> Iterator[list[Call]]:
    """Defer every ``draw`` in the block (a context manager).

    Yields:
        The list of the block's calls, in placeholder order, for ``fill``.
    """
    calls = []
    _DEFERRED.append(calls)
    try:
        yield calls
    finally:
        _DEFERRED.remove(calls)


def _call(call):
    fn, args = call
    return fn(*args)


def fill(text: str, calls: Sequence[Call], workers: int) -> str:
    """``text`` with each placeholder replaced by its figure, drawn ``workers`` processes at a time.

    Args:
        text: The page, with the placeholders `draw` left.
        calls: The calls `deferring` collected.
        workers: Processes drawing at a time.

    Returns:
        ``text`` with every figure in place.
    """
    if workers > 1 and len(calls) > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            svgs = list(pool.map(_call, calls))
    else:
        svgs = [_call(c) for c in calls]
    return _PLACEHOLDER.sub(lambda m: svgs[int(m.group(1))], text)
