"""Command-line interface: ``psmc build | simulate | check | report | export | sweep | tune | plant``.

Exit codes: 0 success, 1 a check did not hold (or an internal error), 2 bad input, 3 the run
diverged, 130 interrupted (Ctrl-C or SIGTERM). Every error is one line on stderr, never a traceback.
"""
import argparse
import math
import os
import re
import signal
import sys

from .errors import DivergenceError, ParameterError, PsmcError, RunInterrupted

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


class _Parser(argparse.ArgumentParser):
    """argparse exits with 2 on bad usage already; keep its message to one line. Values such
    as -1e4, -inf or -nan are values, not options, so that they reach the range checks
    (argparse itself only knows -1 and -.5 as negative numbers)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-(?:\d|\.\d|inf|nan)", re.IGNORECASE)

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _number(option, text, minimum=None, strict=True, limit=None):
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


def _add_plant(p):
    p.add_argument("--plant", metavar="SPEC.toml",
                   help="a plant of the paper's class (1) written as a spec (see examples/plants/): its own Plant, "
                        "PSMC and SMC FMUs replace the underwater vehicle's")


def _plant(args):
    """The plant spec of ``--plant`` loaded and its components registered: (spec, names), or (None, None)."""
    if getattr(args, "plant", None) is None:
        return None, None
    from .plants.generate import from_file

    return from_file(args.plant)


def _scenario(args):
    """The scenario of ``args.scenario``, on the ``--plant`` spec's FMUs if given, with ``--controller``."""
    from dataclasses import replace

    from .cosim import scenarios

    loaded, names = _plant(args)
    controller = getattr(args, "controller", None)
    if loaded is not None:
        return scenarios.for_plant(args.scenario, loaded, names, controller)
    scenario = scenarios.get(args.scenario)
    return replace(scenario, controller=controller) if controller else scenario


# ---------------------------------------------------------------- build
def _add_build(sub):
    p = sub.add_parser("build", help="compile the FMUs (FMI 2.0 and 3.0 co-simulation)")
    p.add_argument("--out", required=True, help="output folder: DIR/fmi2/*.fmu and DIR/fmi3/*.fmu")
    p.add_argument("--fmi", choices=("2", "3"), action="append", help="only this FMI version (repeatable)")
    p.add_argument("--platforms", metavar="P[,P...]",
                   help="binary platforms: x86_64-linux, aarch64-linux, x86_64-windows, x86_64-darwin, "
                        "aarch64-darwin (comma-separated; default: all five with zig, this machine's with "
                        "--compiler system)")
    p.add_argument("--compiler", choices=("zig", "system"), default="zig",
                   help="zig: PyPI's ziglang cross-compiles every platform (default); system: $CC, else cc, gcc "
                        "or clang, for this machine's platform only")
    _add_plant(p)
    p.set_defaults(func=_run_build)


def _run_build(args):
    from .building.build import build_all
    from .building.toolchain import select_platforms
    from .building.components import COMPONENTS
    from .building.paths import check_output_folder

    check_output_folder(args.out)
    versions = tuple(int(v) for v in args.fmi) if args.fmi else (2, 3)
    platforms = select_platforms(None if args.platforms is None else args.platforms.split(","), args.compiler)
    _, names = _plant(args)
    components = COMPONENTS if names is None else tuple(names.values())
    for path in build_all(args.out, versions=versions, names=components, platforms=platforms,
                          compiler=args.compiler, bare=True):
        print(path)
    print(f"platforms: {', '.join(platforms)}")
    return EXIT_OK


# ---------------------------------------------------------------- simulate
def _add_simulate(sub):
    from .cosim.master import MASTERS
    from .cosim.scenarios import SCENARIOS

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
    p.add_argument("--engine", choices=("master", "container"), default="master",
                   help="master: the fmpy master loop (default); container: the same FMUs inside one fmpy "
                        "container FMU, run by fmpy.simulate_fmu (fast for long runs with --record-every)")
    p.add_argument("--out", required=True, help="result file: CSV (FMI cross-check style), Parquet if it ends in .parquet")
    p.add_argument("--plant-interface", choices=("co-simulation", "model-exchange"), default="co-simulation",
                   help="the Plant FMU's interface: co-simulation (its own RK4 in doStep, default) or "
                        "model-exchange (integrated by the master, --solver)")
    p.add_argument("--solver", choices=("rk4", "cvode"), default="rk4",
                   help="with --plant-interface model-exchange: rk4 (the Plant's n_sub RK4 sub-steps, the "
                        "co-simulation's numbers bit for bit; default) or cvode (fmpy's CVode, relative tolerance 1e-12)")
    _add_plant(p)
    p.set_defaults(func=_run_simulate)


def _overrides(items):
    overrides = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ParameterError(f"--set expects INSTANCE.PARAM=VALUE, got {item!r}")
        overrides[key.strip()] = value.strip()
    return overrides


def _record_every(text):
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise ParameterError(f"--record-every must be an integer >= 1, got {text!r}")
    return value


def _run_simulate(args):
    from .cosim import exchange
    from .cosim.master import check_file_run, simulate_to_file
    from .building.paths import check_output_file

    system = _scenario(args).system(_overrides(args.set))
    record_every = _record_every(args.record_every)
    stop, step = _number("--stop", args.stop, 0.0), _number("--step", args.step, 0.0)
    fmi, master = int(args.fmi), args.master
    out = check_output_file(args.out)
    plant = exchange.options(args.plant_interface, args.solver)
    if plant is not None and args.engine == "container":
        raise ParameterError("--plant-interface model-exchange runs with --engine master only")
    if args.engine == "container":
        from .cosim.container import simulate_container
        from .cosim.results import write_frame

        check_file_run(system, out, stop, step, fmi, master, record_every)
        frame = simulate_container(system, stop, step, output_interval=step * record_every, fmi_version=fmi, master=master)
        write_frame(frame, out)
        rows = len(frame)
    else:
        rows = simulate_to_file(system, out, stop, step, fmi_version=fmi, master=master, record_every=record_every,
                                plant=plant)
    print(f"{args.scenario}: {rows} rows, t = 0 .. {stop:g} s -> {out}")
    print(f"{args.scenario}: {system.describe_changes()}", file=sys.stderr)
    return EXIT_OK


# ---------------------------------------------------------------- report
def _add_report(sub):
    p = sub.add_parser("report", help="co-simulate every scenario and write the HTML validation report")
    p.add_argument("--out", default="reports/validation.html", help="HTML file (default reports/validation.html)")
    p.add_argument("--quick", action="store_true", help="short runs: a smoke test, not the full report")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_plant(p)
    p.set_defaults(func=_run_report)


def _run_report(args):
    from .building.paths import check_output_file
    from .report import write_report

    check_output_file(args.out)
    out, claims = write_report(args.out, quick=args.quick, progress=not args.no_progress, plant=args.plant,
                               command="psmc " + " ".join(sys.argv[1:]) if sys.argv[1:] else "psmc report")
    for c in claims:
        print(f"{c.verdict:30s} {c.where:22s} {c.claim}")
    print(f"report: {out}")
    return EXIT_OK


# ---------------------------------------------------------------- export (issue 5)
def _add_export(sub):
    from .cosim.scenarios import SCENARIOS

    p = sub.add_parser("export", help="write a scenario for other tools: SSP, container FMU, FMI cross-check files",
                       description="Writes DIR/SCENARIO.ssp (SSP 1.0, FMUs in resources/), "
                                   "DIR/SCENARIO_container.fmu (fmpy container FMU, Jacobi semantics) and "
                                   "DIR/crosscheck/fmus/... (each FMU with _ref.csv, _in.csv, _ref.opt).")
    p.add_argument("scenario", choices=sorted(SCENARIOS), help="scenario name")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--fmi", choices=("2", "3"), default="2",
                   help="FMI version of every FMU (default 2: libcosim and the cross-check rules read FMI 2.0)")
    p.add_argument("--step", default="1e-5", metavar="H", help="communication step [s] (default 1e-5)")
    p.add_argument("--stop", default=None, metavar="T",
                   help="stop time of the SSP's DefaultExperiment [s] (default: the scenario's)")
    p.add_argument("--crosscheck-stop", default="0.02", metavar="T",
                   help="length of the cross-check runs [s] (default 0.02: every file stays under 1 MB)")
    p.add_argument("--platforms", metavar="P[,P...]",
                   help="binaries in the SSP's and the container's FMUs, comma-separated (default: all five, "
                        "as psmc build); e.g. x86_64-linux for a quick export to use here (an FMU already built "
                        "for more platforms is reused as it is)")
    _add_plant(p)
    p.set_defaults(func=_run_export)


def _run_export(args):
    from .export import export_scenario
    from .building.paths import check_output_folder

    step = _number("--step", args.step, 0.0)
    stop = None if args.stop is None else _number("--stop", args.stop, 0.0)
    crosscheck_stop = _number("--crosscheck-stop", args.crosscheck_stop, 0.0)
    scenario = _scenario(args)
    check_output_folder(args.out)
    platforms = None if args.platforms is None else args.platforms.split(",")
    paths = export_scenario(scenario, args.out, fmi_version=int(args.fmi), step=step, stop=stop,
                            crosscheck_stop=crosscheck_stop, platforms=platforms)
    print(paths["ssp"])
    print(paths["container"])
    for folder in paths["crosscheck"].values():
        print(folder)
    return EXIT_OK


# ---------------------------------------------------------------- sweep (issue 12)
# ---------------------------------------------------------------- main
def _plain(text):
    """A docstring as plain text for --help: without reStructuredText's ``literal`` markup."""
    return re.sub(r"``(.+?)``", r"\1", text).strip()


def _description():
    """--help's text: what the package is (its one-line summary), then this module's docstring."""
    from importlib import metadata

    try:
        summary = metadata.metadata("psmc-cosim")["Summary"]
    except metadata.PackageNotFoundError:
        summary = None
    return (f"psmc-cosim: {summary}.\n\n" if summary else "") + _plain(__doc__)


def build_parser():
    from . import __version__
    from .cli_check import add_check
    from .cli_studies import add_sweep, add_tune

    parser = _Parser(prog="psmc", description=_description(), formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"psmc-cosim {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _add_build(sub)
    _add_simulate(sub)
    add_check(sub)
    _add_report(sub)
    _add_export(sub)
    add_sweep(sub)
    add_tune(sub)
    from . import cli_plant

    cli_plant.add(sub, _number)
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


if __name__ == "__main__":
    sys.exit(main())
