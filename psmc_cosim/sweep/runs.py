"""A sweep's runs, made when asked for: the grid's points (`Runs`) times the seeded Monte Carlo
draws (`Draws`), so that a spec's size costs no memory (spec.py makes them from the spec's tables)."""
from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

STEP = "step"  # the one varied key that is not an instance parameter: the communication step [s]


class Draws:
    """Seeded Monte Carlo draws, made when asked for: draw j is row j of
    ``default_rng(seed).random((n, len(keys)))`` scaled to [lo, hi) per key, the same numbers
    as drawing them all at once (PCG64 advanced to the row: one 64-bit word a double), in
    blocks of BLOCK rows, so that memory does not grow with ``n``.

    Args:
        keys: The drawn parameters (``instance.name``), in draw order.
        lows: Each key's low end, inclusive.
        highs: Each key's high end, exclusive.
        n: The number of draws.
        seed: The generator's seed.
    """
    BLOCK = 4096

    def __init__(self, keys: Sequence[str] = (), lows: Sequence[float] = (), highs: Sequence[float] = (),
                 n: int = 1, seed: int = 0):
        self.keys, self.n, self.seed = tuple(keys), int(n), int(seed)
        self.lows, self.highs = np.asarray(lows, dtype=float), np.asarray(highs, dtype=float)
        self._state = np.random.PCG64(self.seed).state if self.keys else None
        self._block = (None, None)

    def __len__(self):
        return self.n

    def _rows(self, b):
        if self._block[0] != b:
            bits = np.random.PCG64()
            bits.state = self._state
            bits.advance(b * self.BLOCK * len(self.keys))
            u = np.random.Generator(bits).random((min(self.BLOCK, self.n - b * self.BLOCK), len(self.keys)))
            self._block = (b, [tuple(float(x) for x in row) for row in self.lows + u * (self.highs - self.lows)])
        return self._block[1]

    def __getitem__(self, j):
        """The values of draw ``j`` (0 <= j < n), in the order of ``keys``."""
        return self._rows(j // self.BLOCK)[j % self.BLOCK] if self.keys else ()

    def describe(self) -> list:
        """What identifies the draws (for the digest).

        Returns:
            [keys, lows, highs, n, seed], as JSON-ready lists and numbers.
        """
        return [list(self.keys), self.lows.tolist(), self.highs.tolist(), self.n, self.seed]


class Runs(Sequence):
    """The runs of a sweep, made when asked for: run i is grid point i // len(draws) (the
    grid's axes as a mixed-radix number, the last key fastest, as itertools.product) and draw
    i % len(draws). Indexable (also by slice: a list) and iterable in run order, in memory
    of the axes and one block of draws, whatever the number of runs.

    Args:
        grid: {key: the axis's values}, in axis order.
        draws: The Monte Carlo draws of every grid point.
    """

    def __init__(self, grid: dict[str, Sequence], draws: Draws):
        self.grid, self.draws = dict(grid), draws
        self.keys = (*self.grid, *draws.keys)
        self.points = math.prod(len(v) for v in self.grid.values())

    def __len__(self):
        return self.points * len(self.draws)

    def point(self, p: int) -> tuple:
        r"""The grid values of one grid point.

        Args:
            p: The grid point's index ($0 \le p < \mathrm{points}$).

        Returns:
            Its value on each axis, in axis order.
        """
        values = []
        for axis in reversed(self.grid.values()):
            p, r = divmod(p, len(axis))
            values.append(axis[r])
        return tuple(reversed(values))

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        i = i + len(self) if i < 0 else i
        if not 0 <= i < len(self):
            raise IndexError(f"run {i} of {len(self)}")
        p, d = divmod(i, len(self.draws))
        return dict(zip(self.keys, (*self.point(p), *self.draws[d])))

    def __iter__(self):
        n = len(self.draws)
        for point in itertools.product(*self.grid.values()):
            for d in range(n):
                yield dict(zip(self.keys, (*point, *self.draws[d])))

    def __eq__(self, other):
        return isinstance(other, Sequence) and len(self) == len(other) and all(a == b for a, b in zip(self, other))

    __hash__ = None

    def steps(self, default: float) -> dict[float, int]:
        """The runs counted per communication step, from the axes.

        Args:
            default: The spec's step (s), every run's when the grid has no step axis.

        Returns:
            {communication step: number of runs at it}.
        """
        axis = self.grid.get(STEP)
        if axis is None:
            return {default: len(self)}
        per = len(self) // len(axis)
        out = {}
        for h in axis:
            out[h] = out.get(h, 0) + per
        return out

    def describe(self) -> list:
        """What identifies the runs (for the digest), without making them.

        Returns:
            [{key: the axis's values}, the draws' `Draws.describe`].
        """
        return [{k: list(v) for k, v in self.grid.items()}, self.draws.describe()]
