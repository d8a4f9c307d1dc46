"""``psmc export``: a scenario for other tools: SSP, container FMU, FMI cross-check files (issue 5)."""
from ..building.paths import check_output_folder
from ..cosim.scenarios import SCENARIOS
from .common import EXIT_OK, add_plant, load_scenario, number


def add(sub):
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
    add_plant(p)
    p.set_defaults(func=run)


def run(args):
    from ..export import export_scenario  # here, not at the top: lxml (~40 ms) stays out of psmc --help

    step = number("--step", args.step, 0.0)
    stop = None if args.stop is None else number("--stop", args.stop, 0.0)
    crosscheck_stop = number("--crosscheck-stop", args.crosscheck_stop, 0.0)
    scenario = load_scenario(args)
    check_output_folder(args.out)
    platforms = None if args.platforms is None else args.platforms.split(",")
    paths = export_scenario(scenario, args.out, fmi_version=int(args.fmi), step=step, stop=stop,
                            crosscheck_stop=crosscheck_stop, platforms=platforms)
    print(paths["ssp"])
    print(paths["container"])
    for folder in paths["crosscheck"].values():
        print(folder)
    return EXIT_OK
