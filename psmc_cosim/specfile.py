"""Reading a spec file (TOML): the one reader of the plant, sweep and tune specs.

`SpecFile.open` reads the file (a missing file, unreadable bytes or a TOML syntax error is
one line naming the file); its getters check one entry each and raise the spec's error class
with ``file: key: problem`` at the first problem, e.g.

    plant.toml: operating_range.q: low 1 must be < high -1
    sweep.toml: monte_carlo.draws: must be a whole number >= 0, got -1

so that every spec names its entries the same way and nothing is built from a rejected one.
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

from .errors import ParameterError, number_problem


def _shown(value, limit=60):
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


class SpecFile:
    """The tables of one spec file, with getters that name the file and the key of a problem."""

    def __init__(self, path, data, error=ParameterError):
        self.path, self.data, self.error = Path(path), data, error

    @classmethod
    def open(cls, path, what, error=ParameterError):
        """Read the TOML file at ``path`` (``what``: "plant spec", "sweep spec", ...)."""
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise error(f"cannot read the {what} {path}: no such file") from None
        except OSError as exc:
            raise error(f"cannot read the {what} {path}: {exc.strerror or exc}") from None
        except UnicodeDecodeError as exc:
            raise error(f"cannot read the {what} {path}: not UTF-8 text ({exc.reason})") from None
        except tomllib.TOMLDecodeError as exc:
            raise error(f"{path}: TOML syntax error: {exc}") from None
        return cls(path, data, error)

    def fail(self, key, problem):
        """Raise the spec's error: ``file: key: problem``."""
        raise self.error(f"{self.path}: {key}: {problem}")

    def fail_with(self, exc, key=None):
        """Raise the spec's error for ``exc``, a problem of what an entry sets (a parameter's
        declaration refused a value, say): ``file: [key: ]message``."""
        raise self.error(f"{self.path}: {f'{key}: ' if key else ''}{exc}") from None

    # ------------------------------------------------------------ tables and keys
    def table(self, name, within=None, key=None, required=False):
        """The table ``name`` of ``within`` (default: the top level), {} when absent and not
        ``required``; ``key`` is how a problem names it (default ``name``)."""
        within = self.data if within is None else within
        key = name if key is None else key
        value = within.get(name)
        if value is None:
            if required:
                self.fail(key, "missing (a table is required)")
            return {}
        if not isinstance(value, dict):
            self.fail(key, f"must be a table, got {_shown(value)}")
        return value

    def only_keys(self, table, key, allowed):
        """Refuse a key of ``table`` outside ``allowed`` (``key``: the table's name, "" at the top)."""
        extra = sorted(set(table) - set(allowed))
        if extra:
            self.fail(f"{key}.{extra[0]}" if key else extra[0], f"unknown key; allowed: {', '.join(sorted(allowed))}")

    # ------------------------------------------------------------ values
    def number(self, key, value, minimum=None, strict=True):
        """A finite real number (``> minimum``, or ``>= minimum`` when not ``strict``)."""
        problem = number_problem(value, minimum=minimum, strict=strict)
        if problem:
            self.fail(key, problem)
        return float(value)

    def bound(self, key, value):
        """A number that may be infinite (a parameter's min or max), never NaN."""
        if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
            self.fail(key, f"must be a number, got {_shown(value)}")
        return float(value)

    def count(self, key, value, minimum=0):
        """A whole number >= ``minimum``."""
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            self.fail(key, f"must be a whole number >= {minimum}, got {_shown(value)}")
        return value

    def choice(self, key, value, allowed):
        """One of ``allowed``."""
        if value not in allowed:
            self.fail(key, f"must be one of {', '.join(allowed)}, got {_shown(value)}")
        return value

    def string(self, key, value):
        if not isinstance(value, str):
            self.fail(key, f"must be a string, got {_shown(value)}")
        return value

    def strings(self, key, value):
        """A non-empty list of strings."""
        if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
            self.fail(key, f"must be a non-empty list of strings, got {_shown(value)}")
        return list(value)

    def interval(self, key, value):
        """[low, high] with low < high, both finite."""
        if not (isinstance(value, list) and len(value) == 2):
            self.fail(key, f"must be [low, high], got {_shown(value)}")
        lo, hi = (self.number(key, v) for v in value)
        if not lo < hi:
            self.fail(key, f"low {lo:g} must be < high {hi:g}")
        return lo, hi

    def per(self, key, value, n, read=None):
        """One value per coordinate: a scalar (every coordinate) or a list of ``n``, each read by
        ``read(key, value)`` (default: a finite number)."""
        read = self.number if read is None else read
        if isinstance(value, list):
            if len(value) != n:
                self.fail(key, f"must be a scalar or a list of {n} (one per coordinate), got {len(value)} values")
            return [read(f"{key}[{i + 1}]", v) for i, v in enumerate(value)]
        return [read(key, value)] * n
