"""``psmc sweep``: every run of a sweep spec as a container FMU with the Monitor FMU, on Dask (a
local cluster or an existing scheduler), one Parquet row per run (issue 12)."""
import sys

from ..building.paths import check_output_file
from .common import EXIT_OK, cluster_options, workers


def add(sub):
    p = sub.add_parser("sweep", help="run a gain or uncertainty sweep on Dask, every step measured in C",
                       description="Runs every run of SPEC.toml (see examples/sweep.toml) as a container FMU with "
                                   "the Monitor FMU, on a local Dask cluster or an existing one, and appends one "
                                   "row per run to the Parquet file --out as runs finish.")
    p.add_argument("spec", metavar="SPEC.toml", help="the sweep spec")
    p.add_argument("--out", required=True, metavar="RESULTS.parquet", help="Parquet file of the rows")
    cluster_options(p)
    p.add_argument("--resume", action="store_true", help="keep the rows already in --out and run only the rest")
    p.add_argument("--html", metavar="FILE", help="also write heatmaps and distributions of the metrics")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--max-runs", metavar="N", help="refuse a sweep of more runs than N (default 1e6)")
    p.add_argument("--max-steps", metavar="N", help="refuse a sweep of more communication steps in all than N "
                                                    "(default 1e11, about 16 h of one worker)")
    p.set_defaults(func=run)


def run(args):
    # here, not at the top: the sweep's modules (Dask, pyarrow, TOML: ~0.1 s) stay out of psmc --help
    from ..sweep import execute, html, sizes, spec

    count = workers(args)
    max_runs, max_steps = sizes.limit(args.max_runs, "--max-runs"), sizes.limit(args.max_steps, "--max-steps")
    sweep = spec.load(args.spec)
    spec.size(sweep, max_runs, max_steps)
    if args.html is not None:
        check_output_file(args.html, "--html")
    rows = execute.run(sweep, out=args.out, scheduler=args.scheduler, workers=count, resume=args.resume,
                       progress=not args.no_progress, max_runs=max_runs, max_steps=max_steps,
                       announce=lambda line: print(line, file=sys.stderr, flush=True))
    failed = int(rows["diverged"].sum())
    print(f"sweep: {len(rows)} runs ({failed} diverged or failed) in {args.out}")
    if args.html is not None:
        print(f"sweep: {html.write(args.html, rows, sweep, 'psmc ' + ' '.join(sys.argv[1:]))}")
    return EXIT_OK
