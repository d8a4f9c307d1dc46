"""``psmc tune``: Optuna proposes the gains of a tune spec's [search]; each trial runs the spec's
scenarios as container FMUs with the Monitor FMU on Dask, one Parquet row per trial."""
import json
import sys

from ..building.paths import check_output_file
from .common import EXIT_OK, cluster_options, workers


def add(sub):
    p = sub.add_parser("tune", help="find gains with Optuna: trials on Dask, every step measured in C",
                       description="Optuna proposes the parameters of SPEC.toml's [search] (see examples/tune.toml); "
                                   "each trial runs the spec's scenarios as container FMUs with the Monitor FMU on a "
                                   "local Dask cluster or an existing one; the study lives in OUT.study, one row per "
                                   "trial in the Parquet file --out.")
    p.add_argument("spec", metavar="SPEC.toml", help="the tune spec")
    p.add_argument("--out", required=True, metavar="TRIALS.parquet", help="Parquet file of the trials")
    p.add_argument("--trials", metavar="N", help="finished trials the study ends with (default: the spec's trials)")
    cluster_options(p)
    p.add_argument("--resume", action="store_true", help="continue the study beside --out (a tune killed or stopped)")
    p.add_argument("--html", metavar="FILE", help="also write the history, Pareto front, importances and best traces")
    p.add_argument("--json", action="store_true", help="end with one JSON line: best.params, best.metrics, trials")
    p.add_argument("--max-steps", metavar="N", help="refuse a tune of more communication steps in all (trials x "
                                                    "scenarios x steps) than N (default 1e11)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args):
    # here, not at the top: Optuna (~2 s) and the tune's modules stay out of psmc --help
    from ..sweep import sizes
    from ..tune import execute, html, report, spec
    from ..tune.study import study_path

    count = workers(args)
    tune = spec.load(args.spec)
    trials = tune.trials if args.trials is None else spec.check_trials(args.trials)
    check_output_file(args.out)
    if args.html is not None:
        check_output_file(args.html, "--html")
    max_steps = sizes.MAX_STEPS if args.max_steps is None else sizes.limit(args.max_steps, "--max-steps")
    rows, study = execute.run(tune, args.out, trials=trials, scheduler=args.scheduler, workers=count,
                              resume=args.resume, progress=not args.no_progress, max_steps=max_steps,
                              announce=lambda line: print(line, file=sys.stderr, flush=True))
    lines = report.summary_lines(tune, rows, args.out, study_path(args.out))
    print(*lines, sep="\n")
    if args.html is not None:
        page = html.write(args.html, tune, rows, study, "psmc " + " ".join(sys.argv[1:]), lines)
        print(f"tune: {page}")
    if args.json:
        print(json.dumps(report.summary(tune, rows, args.out, study_path(args.out)), allow_nan=False))
    return EXIT_OK
