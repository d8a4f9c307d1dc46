"""The outcome of a branch and bound (`bnb.maximize`, `bnb.minimize`): a `Bound` on a supremum or an
infimum with its witness, and the `Verdict` it gives on a condition (proved / fails at POINT / not proved)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Verdict:
    """One condition's outcome: ``status`` is "proved", "fails" or "not proved"; ``text`` says it
    in one line; ``point`` is the witness where it fails (None otherwise)."""
    status: str
    """"proved", "fails" or "not proved"."""
    text: str
    """The verdict in one line."""
    point: dict | None = None
    """The witness {name: value} where it fails, else None."""


@dataclass
class Bound:
    r"""$\sup_X g$ (``sense`` "sup") or $\inf_X g$ ("inf") enclosed by branch and bound.

    sup: $\sup g \le$ ``bound`` (rigorous) and g(``witness``) $\ge$ ``estimate``; inf: $\inf g \ge$ ``bound`` and
    g(``witness``) $\le$ ``estimate``. ``gap`` $= \lvert \mathrm{bound} - \mathrm{estimate} \rvert$; ``boxes`` boxes were enclosed in
    ``seconds``; ``reason`` is why it stopped ("tolerance", "threshold", "budget", "box limit",
    "resolution").
    """
    sense: str
    """"sup" or "inf"."""
    bound: float
    """The rigorous bound."""
    estimate: float
    """g at the witness: the sup (inf) is at least (most) this."""
    witness: np.ndarray
    """The point of the estimate."""
    boxes: int
    """The boxes enclosed."""
    seconds: float
    """The time it took (s)."""
    reason: str
    """Why it stopped: tolerance, threshold, budget, box limit or resolution."""
    names: tuple = field(default_factory=tuple)
    """The coordinates' names (for the verdict's text)."""

    @property
    def gap(self) -> float:
        r"""$\lvert \mathrm{bound} - \mathrm{estimate} \rvert$."""
        return abs(self.bound - self.estimate)

    def point(self) -> dict[str, float]:
        """The witness as {name: value} (names x1, x2, … when none were given).

        Returns:
            {coordinate name: the witness's value}.
        """
        names = self.names or tuple(f"x{i + 1}" for i in range(len(self.witness)))
        return {n: float(v) for n, v in zip(names, self.witness)}

    def holds(self, threshold: float) -> bool:
        r"""True if the condition is proved: $\sup g < \mathrm{threshold}$ (sense sup) or $\inf g > \mathrm{threshold}$ (inf).

        Args:
            threshold: The condition's threshold.

        Returns:
            Whether the bound decides it.
        """
        return self.bound < threshold if self.sense == "sup" else self.bound > threshold

    def fails(self, threshold: float) -> bool:
        r"""True if the witness breaks it: $g(\mathrm{witness}) \ge \mathrm{threshold}$ (sup) or $\le \mathrm{threshold}$ (inf).

        Args:
            threshold: The condition's threshold.

        Returns:
            Whether the estimate refutes it.
        """
        return self.estimate >= threshold if self.sense == "sup" else self.estimate <= threshold

    def verdict(self, threshold: float, what: str = "g") -> Verdict:
        r"""`Verdict` of $\sup g < \mathrm{threshold}$ (or $\inf g > \mathrm{threshold}$): proved / fails at POINT / not proved.

        Args:
            threshold: The condition's threshold.
            what: The name of g in the text.

        Returns:
            The verdict, its text with the bound, the estimate and the search's effort.
        """
        rel = "<" if self.sense == "sup" else ">"
        if self.holds(threshold):
            return Verdict("proved", f"proved: {self.sense} {what} {'≤' if self.sense == 'sup' else '≥'} {self.bound:.8g} "
                                     f"{rel} {threshold:.6g}")
        if self.fails(threshold):
            at = ", ".join(f"{k} = {v:.6g}" for k, v in self.point().items())
            return Verdict("fails", f"fails at {at}: {what} = {self.estimate:.8g}, not {rel} {threshold:.6g}", self.point())
        return Verdict("not proved", f"not proved (gap {self.gap:.3g}: {self.sense} {what} between {min(self.estimate, self.bound):.6g} "
                                     f"and {max(self.estimate, self.bound):.6g}, threshold {threshold:.6g}; "
                                     f"{self.boxes} boxes in {self.seconds:.1f} s, stopped by {self.reason})")
