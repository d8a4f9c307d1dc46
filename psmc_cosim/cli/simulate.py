"""``psmc simulate``: co-simulate a scenario of the paper (or of a ``--plant`` spec) through fmpy."""
import sys

from ..building.paths import check_output_file
from ..cosim import exchange, master
from ..cosim.container import simulate_container
from ..cosim.results import bytes_per_row, write_frame
from ..cosim.scenarios import SCENARIOS
from ..errors import ParameterError
from .common import EXIT_OK, add_plant, load_scenario, number


def add(sub):
    p = sub.add_parser("simulate", help="co-simulate a scenario of the paper through fmpy")
    p.add_argument("scenario", choices=sorted(SCENARIOS), help="scenario name")
    p.add_argument("--step", required=True, help="communication step = controller sample time h [s]")
    p.add_argument("--stop", required=True, help="stop time [s]")
    p.add_argument("--fmi", choices=("2", "3"), default="3", help="FMI version of the FMUs (default 3)")
    p.add_argument("--master", choices=master.MASTERS, default="gauss-seidel", help="master algorithm")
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
    add_plant(p)
    p.set_defaults(func=run)


def overrides(items):
    """``--set INSTANCE.PARAM=VALUE`` items as {"INSTANCE.PARAM": "VALUE"}."""
    found = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ParameterError(f"--set expects INSTANCE.PARAM=VALUE, got {item!r}")
        found[key.strip()] = value.strip()
    return found


def record_every(text):
    """``--record-every`` as a whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise ParameterError(f"--record-every must be an integer >= 1, got {text!r}")
    return value


LARGE_OUTPUT = 100e6  # [bytes] of --out beyond which psmc simulate warns before it runs


def warn_if_large(system, out, stop, step, every):
    """One line on stderr when the result file may exceed LARGE_OUTPUT bytes (rows x columns x the
    format's bytes per value, an upper estimate), naming what keeps it smaller."""
    rows = master.recorded_rows(max(1, round(stop / step)), every)
    size = rows * bytes_per_row(out, len(system.outputs()))
    if size > LARGE_OUTPUT:
        print(f"psmc: warning: {out} may take up to {size / 1e6:.0f} MB ({rows} rows x {len(system.outputs())} columns): "
              f"--record-every N keeps every N-th row, a .parquet file about a third of the size", file=sys.stderr)


def run(args):
    system = load_scenario(args).system(overrides(args.set))
    every = record_every(args.record_every)
    stop, step = number("--stop", args.stop, 0.0), number("--step", args.step, 0.0)
    fmi, algorithm = int(args.fmi), args.master
    out = check_output_file(args.out)
    plant = exchange.options(args.plant_interface, args.solver)
    if plant is not None and args.engine == "container":
        raise ParameterError("--plant-interface model-exchange runs with --engine master only")
    master.check_file_run(system, out, stop, step, fmi, algorithm, every)   # bad input refused before any warning
    warn_if_large(system, out, stop, step, every)
    if args.engine == "container":
        frame = simulate_container(system, stop, step, output_interval=step * every, fmi_version=fmi, master=algorithm)
        write_frame(frame, out)
        rows = len(frame)
    else:
        rows = master.simulate_to_file(system, out, stop, step, fmi_version=fmi, master=algorithm, record_every=every,
                                       plant=plant)  # looked up at the call: tests replace it
    print(f"{args.scenario}: {rows} rows, t = 0 .. {stop:g} s -> {out}")
    print(f"{args.scenario}: {system.describe_changes()}", file=sys.stderr)
    return EXIT_OK
