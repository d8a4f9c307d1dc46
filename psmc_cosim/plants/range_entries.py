"""The ``[operating_range]`` entries every spec form shares: the boxes of q, q̇ and u, the time slices of the
reference's tube (``slices``) and the switching set (``switching``), read for `reader.SpecReader`."""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..specfile import SpecFile

if TYPE_CHECKING:
    from .spec import PlantSpec


class RangeEntries(SpecFile):
    """The operating range's entries of a spec (SpecError, through `SpecFile.fail`, at the first problem)."""
    SWITCHING = False
    """Whether the spec kind supports ``[operating_range] switching`` (`switching_entry`): a robot's (`urdf_spec`)."""

    def intervals(self, key: str, value: list, n: int) -> np.ndarray:
        """[low, high] for every coordinate, or a list of n of them.

        Args:
            key: The entry's key.
            value: ``[low, high]`` or a list of n of them.
            n: The number of coordinates.

        Returns:
            (n, 2) array.

        Raises:
            SpecError: The value is not an interval or has the wrong length.
        """
        if isinstance(value, list) and value and all(isinstance(v, list) for v in value):
            if len(value) != n:
                self.fail(key, f"must be [low, high] or a list of {n} of them (one per coordinate), got {len(value)}")
            return np.array([self.interval(f"{key}[{i + 1}]", v) for i, v in enumerate(value)], float)
        return np.array([self.interval(key, value)] * n, float)

    def vector_ranges(self, n: int) -> dict:
        """The required [operating_range].

        Args:
            n: The number of coordinates.

        Returns:
            ``{"q", "qd": (n, 2) intervals, "u": (n, 2) or None when not given}``.

        Raises:
            SpecError: The table is missing or an entry refused.
        """
        table = self.table("operating_range", required=True)
        self.only_keys(table, "operating_range", {"q", "qd", "u", "slices", "switching"})
        self.switching_entry()
        out = {k: self.intervals(f"operating_range.{k}", table.get(k), n) for k in ("q", "qd")}
        out["u"] = None if table.get("u") is None else self.intervals("operating_range.u", table["u"], n)
        return out

    def slice_count(self) -> int | None:
        """``[operating_range] slices``: a whole number in [1, `slices.MAX_SLICES`], or None when absent.

        Returns:
            The number of time slices of the reference's tube, or None.

        Raises:
            SpecError: Not a whole number in that range.
        """
        from .slices import MAX_SLICES

        value = self.table("operating_range").get("slices")
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_SLICES:
            self.fail("operating_range.slices", f"must be a whole number in [1, {MAX_SLICES}] (the time slices of the "
                                                f"reference's tube), got {value!r}")
        return value

    def switching_entry(self) -> bool:
        r"""``[operating_range] switching``: whether the input set is $U_j + \hat M(q) Z$ (`plants.slices`), False when absent.

        Returns:
            The entry's value.

        Raises:
            SpecError: Not true or false, stated by a spec kind that does not support it (``SWITCHING``), or
                true without ``slices`` (naming ``operating_range.switching``).
        """
        table = self.table("operating_range")
        value = table.get("switching")
        if value is None:
            return False
        if not isinstance(value, bool):
            self.fail("operating_range.switching", f"must be true or false (u = the box of u plus the switching's step "
                                                   f"M̂(q)·z, |z_j| <= h·k_j), got {value!r}")
        if value and not self.SWITCHING:
            self.fail("operating_range.switching", "is for robot specs ([plant] urdf): the proofs over u + M̂(q)·z are "
                                                   "taken on a robot's chains; here write the step into operating_range.u")
        if value and table.get("slices") is None:
            self.fail("operating_range.switching", "needs slices = N: the premise run checks each sample against its "
                                                   "slice's set")
        return value

    def check_slices(self, spec: PlantSpec) -> None:
        """The spec's slices can be cut (`slices.slices_of`): a periodic reference inside the range.

        Args:
            spec: The spec read so far (its ``slices`` None: nothing to check).

        Raises:
            SpecError: naming ``operating_range.slices`` and the problem.
        """
        from .slices import slices_of
        from .tube import TubeError

        try:
            slices_of(spec)
        except TubeError as exc:
            self.fail("operating_range.slices", str(exc))
