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
