"""A minimal size check of a tune before it starts (the shared limit of sweeps and tunes,
psmc_cosim/sweep/sizes.py, replaces it at merge): trials x scenarios x steps."""
from __future__ import annotations

from ..errors import ParameterError

MAX_TOTAL_STEPS = 10 ** 11   # ~1 day of one worker at 1 us per step


def check_total_steps(total, trials, limit=MAX_TOTAL_STEPS):
    """Refuse a tune of more than ``limit`` communication steps in all (``total``)."""
    if total > limit:
        raise ParameterError(f"the tune would run {total:.3g} communication steps ({trials} trials x its scenarios' "
                             f"steps), more than the limit {limit:.3g}; lower --trials or the scenarios' stop times")
    return total
