"""Command-line interface: ``psmc build | simulate | check | report | export | sweep | tune | plant``.

Exit codes: 0 success, 1 a check did not hold (or an internal error), 2 bad input, 3 the run
diverged, 130 interrupted (Ctrl-C or SIGTERM). Every error is one line on stderr, never a traceback.
"""
import argparse
import os
import re
import signal
import sys
from importlib import metadata

from .. import __version__
from ..errors import DivergenceError, PsmcError, RunInterrupted
from . import build, check, export, plant, report, simulate, sweep, tune
from .common import EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_FAILED, EXIT_INTERRUPTED, Parser

# The subcommands in the order of psmc --help; each module's add(subparsers) registers its own.
SUBCOMMANDS = (build, simulate, check, report, export, sweep, tune, plant)


def _plain(text):
    """A docstring as plain text for --help: without reStructuredText's ``literal`` markup."""
    return re.sub(r"``(.+?)``", r"\1", text).strip()


def _description():
    """--help's text: what the package is (its one-line summary), then this module's docstring."""
    try:
        summary = metadata.metadata("psmc-cosim")["Summary"]
    except metadata.PackageNotFoundError:
        summary = None
    return (f"psmc-cosim: {summary}.\n\n" if summary else "") + _plain(__doc__)


def build_parser():
    parser = Parser(prog="psmc", description=_description(), formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"psmc-cosim {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for command in SUBCOMMANDS:
        command.add(sub)
    return parser


def _one_line(text):
    first, _, rest = str(text).strip().partition("\n")
    return first + (" (PSMC_DEBUG=1 shows the rest)" if rest.strip() else "")


def _stopped(kind, exc):
    kept = f"; {exc.rows} rows computed so far are in {exc.path}" if getattr(exc, "path", None) else ""
    print(f"psmc: {kind}: {_one_line(exc)}{kept}", file=sys.stderr)


def _sigterm_as_interrupt():
    """SIGTERM stops a run like Ctrl-C (the rows so far are kept); returns the old handler."""
    def handler(signum, frame):
        raise KeyboardInterrupt
    try:
        return signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        return None


def main(argv=None):
    """The one guard: a known error is one line and its exit code; anything else is one line
    ``internal error: ...`` and exit 1 (PSMC_DEBUG=1 shows the traceback)."""
    args = build_parser().parse_args(argv)
    previous = _sigterm_as_interrupt()
    try:
        return args.func(args)
    except RunInterrupted as exc:
        _stopped("interrupted", exc)
        return EXIT_INTERRUPTED
    except DivergenceError as exc:
        _stopped("diverged", exc)
        return EXIT_DIVERGED
    except PsmcError as exc:
        print(f"psmc: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("psmc: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:
        if os.environ.get("PSMC_DEBUG") == "1":
            raise
        if isinstance(exc, OSError):
            print(f"psmc: error: {exc.strerror or exc}{f': {exc.filename}' if exc.filename else ''}", file=sys.stderr)
            return EXIT_FAILED
        print(f"psmc: internal error: {type(exc).__name__}: {_one_line(exc)} "
              "(set PSMC_DEBUG=1 to see the traceback)", file=sys.stderr)
        return EXIT_FAILED
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)

