"""What every subcommand of the CLI shares: the exit codes, the parser class, number parsing,
``--plant`` (`add_plant`, `load_plant`), the scenario a command runs, and the Dask options of
psmc sweep and psmc tune."""
import argparse
import math
import re
from dataclasses import replace

from ..cosim import scenarios
from ..errors import ParameterError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


class Parser(argparse.ArgumentParser):
    """argparse exits with 2 on bad usage already; keep its message to one line. Values such
    as -1e4, -inf or -nan are values, not options, so that they reach the range checks
    (argparse itself only knows -1 and -.5 as negative numbers)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-(?:\d|\.\d|inf|nan)", re.IGNORECASE)

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def number(option, text, minimum=None, strict=True, limit=None):
    """The option's text as a float; ParameterError naming the option and its range if bad
    (``None`` stays ``None``: the option was not given)."""
    if text is None:
        return None
    rule = "a finite number"
    if minimum is not None:
        rule += f" {'>' if strict else '>='} {minimum:g}"
    if limit is not None:
        rule += f" with |{option.lstrip('-')}| <= {limit:g}"
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if (not math.isfinite(value)
            or (minimum is not None and (value <= minimum if strict else value < minimum))
            or (limit is not None and abs(value) > limit)):
        raise ParameterError(f"{option} must be {rule}, got {text!r}")
    return value


def count(option, text):
    """A whole number >= 1 (``None`` stays ``None``); ParameterError naming the option if bad."""
    if text is None:
        return None
    if not re.fullmatch(r"\+?\d+", text.strip()) or int(text) < 1:
        raise ParameterError(f"{option} must be a whole number >= 1, got {text!r}")
    return int(text)


def add_plant(p):
    p.add_argument("--plant", metavar="SPEC.toml",
                   help="a plant of the paper's class (1) written as a spec (see examples/plants/): its own Plant, "
                        "PSMC and SMC FMUs replace the underwater vehicle's")


def load_plant(args):
    """The plant spec of ``--plant`` loaded and its components registered: (spec, names), or (None, None)."""
    if getattr(args, "plant", None) is None:
        return None, None
    from ..plants.generate import from_file  # here, not at the top: sympy (~0.5 s) stays out of psmc --help

    return from_file(args.plant)


def load_scenario(args):
    """The scenario of ``args.scenario``, on the ``--plant`` spec's FMUs if given, with ``--controller``."""
    loaded, names = load_plant(args)
    controller = getattr(args, "controller", None)
    if loaded is not None:
        return scenarios.for_plant(args.scenario, loaded, names, controller)
    scenario = scenarios.get(args.scenario)
    return replace(scenario, controller=controller) if controller else scenario


def cluster_options(p):
    """--scheduler and --workers of psmc sweep and psmc tune (checked together by `workers`)."""
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://10.0.0.5:8786 "
                                                          "(default: a local cluster)")
    p.add_argument("--workers", metavar="N", help="worker processes of the local cluster (default: one per core)")


def workers(args):
    """``--workers`` of psmc sweep and psmc tune (None: one per core), which only a local cluster takes."""
    found = count("--workers", args.workers)
    if args.scheduler is not None and found is not None:
        raise ParameterError("--workers is for the local cluster: give --scheduler or --workers, not both")
    return found
