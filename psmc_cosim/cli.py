"""Command-line interface: ``psmc build | simulate | check``.

Exit codes: 0 success, 1 a check did not hold, 2 bad input, 3 the run diverged.
Every user error is one line on stderr, never a traceback.
"""
import argparse
import sys

from .errors import DivergenceError, PsmcError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_DIVERGED = 0, 1, 2, 3


class _Parser(argparse.ArgumentParser):
    """argparse exits with 2 on bad usage already; keep its message to one line."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


# ---------------------------------------------------------------- build
def _add_build(sub):
    p = sub.add_parser("build", help="compile the FMUs (FMI 2.0 and 3.0 co-simulation)")
    p.add_argument("--out", required=True, help="output folder: DIR/fmi2/*.fmu and DIR/fmi3/*.fmu")
    p.add_argument("--fmi", choices=("2", "3"), action="append", help="only this FMI version (repeatable)")
    p.set_defaults(func=_run_build)


def _run_build(args):
    from .build import build_all

    versions = tuple(int(v) for v in args.fmi) if args.fmi else (2, 3)
    for path in build_all(args.out, versions=versions):
        print(path)
    return EXIT_OK


# ---------------------------------------------------------------- simulate
def _add_simulate(sub):
    from .master import MASTERS
    from .scenarios import SCENARIOS

    p = sub.add_parser("simulate", help="co-simulate a scenario of the paper through fmpy")
    p.add_argument("scenario", choices=sorted(SCENARIOS), help="scenario name")
    p.add_argument("--step", required=True, help="communication step = controller sample time h [s]")
    p.add_argument("--stop", required=True, help="stop time [s]")
    p.add_argument("--fmi", choices=("2", "3"), default="3", help="FMI version of the FMUs (default 3)")
    p.add_argument("--master", choices=MASTERS, default="gauss-seidel", help="master algorithm")
    p.add_argument("--controller", default=None, help="controller component (default: the scenario's)")
    p.add_argument("--set", action="append", default=[], metavar="INSTANCE.PARAM=VALUE",
                   help="set a parameter, e.g. controller.k=1 or controller.surface=literal (repeatable)")
    p.add_argument("--record-every", default="1", help="record every N-th communication point (default 1)")
    p.add_argument("--out", required=True, help="CSV file (FMI cross-check style)")
    p.set_defaults(func=_run_simulate)


def _number_option(name, text):
    from .errors import ParameterError

    try:
        return float(text)
    except ValueError:
        raise ParameterError(f"{name} must be a number, got {text!r}") from None


def _run_simulate(args):
    from dataclasses import replace

    from . import scenarios
    from .errors import ParameterError
    from .master import simulate
    from .results import write_csv

    overrides = {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ParameterError(f"--set expects INSTANCE.PARAM=VALUE, got {item!r}")
        overrides[key.strip()] = value.strip()
    scenario = scenarios.get(args.scenario)
    if args.controller:
        scenario = replace(scenario, controller=args.controller)
    system = scenario.system(overrides)
    try:
        record_every = int(args.record_every)
    except ValueError:
        raise ParameterError(f"--record-every must be an integer >= 1, got {args.record_every!r}") from None
    try:
        frame = simulate(system, stop=_number_option("--stop", args.stop), step=_number_option("--step", args.step),
                         fmi_version=int(args.fmi), master=args.master, record_every=record_every)
    except DivergenceError as exc:
        write_csv(exc.result, args.out)
        raise
    write_csv(frame, args.out)
    print(f"{args.scenario}: {len(frame)} rows, t = {frame.index[0]:g} .. {frame.index[-1]:g} s -> {args.out}")
    return EXIT_OK


# ---------------------------------------------------------------- check (issue 3)
def _add_check(sub):
    p = sub.add_parser("check", help="stability and bound analysis of the sliding surface")
    p.set_defaults(func=_run_check)


def _run_check(args):
    raise PsmcError("psmc check is not implemented yet")


# ---------------------------------------------------------------- main
def build_parser():
    parser = _Parser(prog="psmc", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _add_build(sub)
    _add_simulate(sub)
    _add_check(sub)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except DivergenceError as exc:
        print(f"psmc: diverged: {exc}", file=sys.stderr)
        return EXIT_DIVERGED
    except PsmcError as exc:
        print(f"psmc: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
