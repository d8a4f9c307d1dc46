"""Exceptions shared by the library and the CLI, and the one check of a number argument."""
from __future__ import annotations

import math
import numbers
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pandas as pd


class PsmcError(Exception):
    """Base class: a problem the user can fix, reported as one line."""


class ParameterError(PsmcError, ValueError):
    """A parameter or option is missing, non-numeric or outside its allowed range."""


class BuildError(PsmcError):
    """The C compiler failed or is missing."""


class RunStopped(PsmcError):
    """A co-simulation that ended before its stop time.

    Args:
        message: The one-line text the command line prints.
        time: The communication point (s) at which the run stopped.
        where: Why it stopped (the signal, the limit or the FMU call).
        result: The DataFrame of what ran up to that point; None when the rows went to a
            file, which then holds them.
    """

    def __init__(self, message: str, time: float, where: str, result: pd.DataFrame | None = None):
        super().__init__(message)
        self.time = time
        """The communication point (s) at which the run stopped."""
        self.where = where
        """Why it stopped."""
        self.result = result
        """The DataFrame of what ran, or None (the rows are in the file)."""


class DivergenceError(RunStopped):
    r"""A recorded value became non-finite, $\lvert q \rvert$ of the plant left its limit, or a doStep failed."""


class RunInterrupted(RunStopped):
    """KeyboardInterrupt (Ctrl-C) or SIGTERM stopped the run."""


def check_number(name: str, value: object, *, minimum: float | None = None, strict: bool = True) -> float:
    """Return ``value`` as a float, or raise `ParameterError` naming ``name``.

    The value must be a real number (not a bool) and finite.  The message states the
    allowed range, e.g. ``"k must be a finite number > 0, got -1.0"``.

    Args:
        name: The parameter's name, as the message shows it.
        value: The value to check (any object).
        minimum: A lower bound, or None for none.
        strict: The value must be ``> minimum`` (True) or ``>= minimum`` (False).

    Returns:
        ``value`` as a float.

    Raises:
        ParameterError: ``value`` is not a finite real number within the bound.
    """
    problem = number_problem(value, minimum=minimum, strict=strict)
    if problem:
        raise ParameterError(f"{name} {problem}")
    return float(value)


def number_problem(value: object, *, minimum: float | None = None, strict: bool = True) -> str | None:
    """What is wrong with ``value`` as `check_number` states it, or None when it is fine.

    Args:
        value: The value to check (any object).
        minimum: A lower bound, or None for none.
        strict: The value must be ``> minimum`` (True) or ``>= minimum`` (False).

    Returns:
        The problem without the name (``"must be a finite number > 0, got -1.0"``), or None
        when ``value`` is a finite real number within the bound.
    """
    rule = "a finite number"
    if minimum is not None:
        rule += f" {'>' if strict else '>='} {minimum:g}"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return f"must be {rule}, got {value!r}"
    number = float(value)
    if not math.isfinite(number) or (
            minimum is not None and (number <= minimum if strict else number < minimum)):
        return f"must be {rule}, got {number!r}"
    return None
