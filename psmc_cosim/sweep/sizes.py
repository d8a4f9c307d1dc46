r"""How big a sweep (or a tune) is, counted before any run: refuse what is beyond a stated
limit, and say how long the rest will take at the measured speed.

A sweep of $N$ runs of $n_i$ communication steps each costs about

$$T \approx \frac{\sum_i n_i \cdot \mathrm{US\_PER\_STEP} \cdot 10^{-6} + N \cdot \mathrm{S\_PER\_RUN}}{\mathrm{workers}} \ \mathrm{s}$$

with US_PER_STEP the per-step cost of a sweep run (the container FMU and the Monitor, every
step in C: ``sweep_us`` of benchmarks/bench_cosim.py) and S_PER_RUN the fixed cost of one
run on a worker (reset, set the parameters, initialise, read the metrics, the Dask round
trip; measured by benchmarks/bench_sizes.py with runs of 10 steps). Both are constants
measured on this project's 2-core machine, not a calibration of the machine at hand: the
estimate is a guide, the progress bar's rate is the measurement.

The limits (each raised by the option named in its error):

* MAX_RUNS = $10^6$ runs in one sweep (``--max-runs``);
* MAX_STEPS_PER_RUN = $10^9$ communication steps in one run, the limit of ``psmc simulate``
  (psmc_cosim.cosim.master.MAX_STEPS; no option: lower ``stop`` or raise ``step``);
* MAX_STEPS = $10^{11}$ communication steps over all runs (``--max-steps``), about 16 h of one
  worker at US_PER_STEP.

API (``psmc sweep`` and ``psmc tune`` both use it):

* ``check(n_runs, steps_per_run, total_steps=None, *, max_runs=MAX_RUNS, max_steps=MAX_STEPS,
  runs_option="--max-runs", steps_option="--max-steps", what="sweep", run_hint=...)`` ->
  ``Size``: ParameterError (exit 2 in the CLI, one line naming the count, the limit and the
  option that raises it) when ``n_runs`` > ``max_runs``, ``steps_per_run`` (the longest run's
  steps) > MAX_STEPS_PER_RUN, or ``total_steps`` (default ``n_runs * steps_per_run``) >
  ``max_steps``. A limit of None is no limit.
* ``estimate(total_steps, n_runs, workers=1, us_per_step=US_PER_STEP, s_per_run=S_PER_RUN)``
  -> seconds, the formula above.
* ``describe(size, workers=1, what="sweep")`` -> the one line to print, e.g.
  ``psmc sweep: 8 runs, 1.6e+06 steps: about 0.47 s on 2 workers (0.59 us a step, 0.3 ms a
  run, measured by benchmarks/bench_cosim.py and bench_sizes.py)``.
* ``limit(text, option)`` -> int: a command-line limit ("1e6", "2000000") read as a whole
  number $\ge 1$, else ParameterError naming ``option``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..cosim.master import MAX_STEPS as MAX_STEPS_PER_RUN
from ..errors import ParameterError

MAX_RUNS = 10**6
"""The most runs of one sweep unless ``--max-runs`` says otherwise."""
MAX_STEPS = 10**11
"""The most communication steps over all runs unless ``--max-steps`` says otherwise."""
US_PER_STEP = 0.59     # us: sweep_us, `python benchmarks/bench_cosim.py --json` (README, Performance)
S_PER_RUN = 3e-4       # s: `python benchmarks/bench_sizes.py` (README, Sizes): 0.17-0.33 ms a run of 10 steps, 1 worker


@dataclass(frozen=True)
class Size:
    """The size of a sweep or tune that `check` let through: its runs, the longest run's steps and the total steps."""
    n_runs: int
    """The number of runs."""
    steps_per_run: int
    """The longest run's communication steps."""
    total_steps: int
    """The communication steps over all runs."""


def _refuse(what, count, noun, limit, option):
    raise ParameterError(f"{what}: {_n(count)} {noun}, more than the limit {_n(limit)}; {option} raises it")


def _n(x):
    """A count as text: exact below 1e7, else like 6.4e+07."""
    return str(int(x)) if x < 1e7 else f"{x:.3g}"


def check(n_runs: int, steps_per_run: int, total_steps: int | None = None, *, max_runs: int | None = MAX_RUNS,
          max_steps: int | None = MAX_STEPS, runs_option: str = "--max-runs", steps_option: str = "--max-steps",
          what: str = "sweep", run_hint: str = "lower stop or raise step") -> Size:
    """The size of a sweep or tune, refused beyond a limit (see the module docstring).

    Args:
        n_runs: The number of runs.
        steps_per_run: The longest run's communication steps.
        total_steps: The steps over all runs (None: their product).
        max_runs: The most runs allowed (None: no limit).
        max_steps: The most steps in all allowed (None: no limit).
        runs_option: The option that raises ``max_runs``, as the message names it.
        steps_option: The option that raises ``max_steps``.
        what: What is sized, as the message names it (e.g. the spec's path).
        run_hint: What the message suggests for a run longer than one run may be.

    Returns:
        The size.

    Raises:
        ParameterError: beyond a limit, naming it and the option that raises it.
    """
    n_runs, steps_per_run = int(n_runs), int(steps_per_run)
    total = n_runs * steps_per_run if total_steps is None else int(total_steps)
    if max_runs is not None and n_runs > max_runs:
        _refuse(what, n_runs, "runs", max_runs, runs_option)
    if steps_per_run > MAX_STEPS_PER_RUN:
        raise ParameterError(f"{what}: a run of {steps_per_run:.3g} communication steps, more than the limit "
                             f"{MAX_STEPS_PER_RUN:.0e} steps of one run (as psmc simulate); {run_hint}")
    if max_steps is not None and total > max_steps:
        _refuse(what, total, "communication steps in all", max_steps, steps_option)
    return Size(n_runs, steps_per_run, total)


def estimate(total_steps: int, n_runs: int, workers: int | None = 1, us_per_step: float = US_PER_STEP,
             s_per_run: float = S_PER_RUN) -> float:
    """Seconds that ``n_runs`` runs of ``total_steps`` steps in all take on ``workers``.

    Args:
        total_steps: The steps over all runs.
        n_runs: The number of runs.
        workers: The number of workers (None or 0: one).
        us_per_step: The measured cost of one step (us).
        s_per_run: The measured cost of one run beyond its steps (s).

    Returns:
        The estimate (s).
    """
    return (total_steps * us_per_step * 1e-6 + n_runs * s_per_run) / max(int(workers or 1), 1)


def duration(seconds):
    """``seconds`` as text: 0.5 s, 12 min, 3.2 h, 4.1 days."""
    if seconds < 60:
        return f"{seconds:.2g} s"
    if seconds < 3600:
        return f"{seconds / 60:.2g} min"
    if seconds < 86400:
        return f"{seconds / 3600:.2g} h"
    return f"{seconds / 86400:.3g} days"


def describe(size: Size, workers: int | None = 1, what: str = "sweep") -> str:
    """The one line that states the size and the estimate.

    Args:
        size: The size, from `check`.
        workers: The number of workers.
        what: ``"sweep"`` or ``"tune"``: the command the line names.

    Returns:
        The line.
    """
    workers = max(int(workers or 1), 1)
    t = estimate(size.total_steps, size.n_runs, workers)
    return (f"psmc {what}: {size.n_runs} runs, {size.total_steps:.3g} steps: about {duration(t)} on {workers} "
            f"worker{'s' if workers > 1 else ''} ({US_PER_STEP:g} us a step, {S_PER_RUN * 1e3:g} ms a run, "
            f"measured by benchmarks/bench_cosim.py and bench_sizes.py)")


def limit(text, option):
    """A limit given on the command line: a whole number >= 1, also as 1e6."""
    if text is None:
        return None
    try:
        x = float(str(text).strip())
    except ValueError:
        x = math.nan
    if not math.isfinite(x) or x < 1 or x != int(x):
        raise ParameterError(f"{option} must be a whole number >= 1 (e.g. 1e6), got {text!r}")
    return int(x)
