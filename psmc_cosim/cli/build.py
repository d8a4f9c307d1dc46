"""``psmc build``: compile the FMUs (FMI 2.0 and 3.0 co-simulation), those of a ``--plant`` spec included."""
from ..building.build import build_all
from ..building.components import COMPONENTS
from ..building.paths import check_output_folder
from ..building.toolchain import select_platforms
from .common import EXIT_OK, add_plant, load_plant


def add(sub):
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
    add_plant(p)
    p.set_defaults(func=run)


def run(args):
    check_output_folder(args.out)
    versions = tuple(int(v) for v in args.fmi) if args.fmi else (2, 3)
    platforms = select_platforms(None if args.platforms is None else args.platforms.split(","), args.compiler)
    _, names = load_plant(args)
    components = COMPONENTS if names is None else tuple(names.values())
    for path in build_all(args.out, versions=versions, names=components, platforms=platforms,
                          compiler=args.compiler, bare=True):
        print(path)
    print(f"platforms: {', '.join(platforms)}")
    return EXIT_OK
