"""FMU log messages collected per instance instead of printed.

fmpy's default callbacks print every message an FMU logs. The co-simulation master
(`cosim.slave`) and the build's reference runs (`reference_runs`) instead keep each
instance's messages in a list: the master puts the last one into its error, and a
reference loop that cannot start (a built-in family whose start values are no loop)
stays quiet.

FMI 2 messages reach one logger that lives as long as the process and files each message
under the instance's ``componentEnvironment`` key (fmpy's logger proxy keeps a single global
Python callback, which a freed instance would leave dangling). Our FMUs pass each message fully
formatted, with no '%' in it, so no variadic formatting is needed. FMI 3 passes the callback
per instance.
"""
from __future__ import annotations

import itertools

from fmpy import calloc, free
from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)

_MESSAGES: dict[int, list[str]] = {}
_KEYS = itertools.count(1)


def _fmi2_log(env, instance_name, status, category, message):
    target = _MESSAGES.get(env)
    if target is not None:
        target.append(message.decode(errors="replace"))


_FMI2_LOGGER = fmi2CallbackLoggerTYPE(_fmi2_log)


def fmi2_callbacks(messages: list[str]) -> tuple[fmi2CallbackFunctions, int]:
    """FMI 2 callbacks that append the instance's log messages to ``messages``.

    Args:
        messages: The list the messages are appended to.

    Returns:
        (the callbacks to pass to ``instantiate``, the key to give `forget` when the instance is freed).
    """
    key = next(_KEYS)
    _MESSAGES[key] = messages
    cb = fmi2CallbackFunctions()
    cb.logger = _FMI2_LOGGER
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    cb.componentEnvironment = key
    return cb, key


def forget(key: int | None) -> None:
    """Stop collecting the messages filed under ``key`` (an instance was freed).

    Args:
        key: The key `fmi2_callbacks` returned (None: nothing to forget).
    """
    _MESSAGES.pop(key, None)


def fmi3_logger(messages: list[str]):
    """An FMI 3 ``logMessage`` callback that appends the instance's messages to ``messages``.

    Args:
        messages: The list the messages are appended to.

    Returns:
        The callback to pass to fmpy's ``instantiate(logMessage=...)``.
    """
    def log(env, status, category, message):
        messages.append(message.decode(errors="replace"))
    return log
