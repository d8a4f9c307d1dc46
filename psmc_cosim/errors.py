"""Exceptions shared by the library and the CLI."""


class PsmcError(Exception):
    """Base class: a problem the user can fix, reported as one line."""


class ParameterError(PsmcError, ValueError):
    """A parameter or option is missing, non-numeric or outside its allowed range."""


class BuildError(PsmcError):
    """The C compiler failed or is missing."""


class DivergenceError(PsmcError):
    """A co-simulation stopped because a signal became non-finite or left its limit.

    ``time`` is the communication point at which it was detected, ``where`` names the
    signal, and ``result`` holds the DataFrame of what ran up to that point.
    """

    def __init__(self, message, time, where, result=None):
        super().__init__(message)
        self.time = time
        self.where = where
        self.result = result
