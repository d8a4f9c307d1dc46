"""``psmc sweep`` and ``psmc tune``: the two commands that run many loops on Dask (a local cluster
or an existing scheduler), with their shared --workers/--scheduler check."""
import re
import sys

from .cli import EXIT_OK
from .errors import ParameterError


def add_sweep(sub):
    p = sub.add_parser("sweep", help="run a gain or uncertainty sweep on Dask, every step measured in C",
                       description="Runs every run of SPEC.toml (see examples/sweep.toml) as a container FMU with "
                                   "the Monitor FMU, on a local Dask cluster or an existing one, and appends one "
                                   "row per run to the Parquet file --out as runs finish.")
    p.add_argument("spec", metavar="SPEC.toml", help="the sweep spec")
    p.add_argument("--out", required=True, metavar="RESULTS.parquet", help="Parquet file of the rows")
    _cluster_options(p)
    p.add_argument("--resume", action="store_true", help="keep the rows already in --out and run only the rest")
    p.add_argument("--html", metavar="FILE", help="also write heatmaps and distributions of the metrics")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--max-runs", metavar="N", help="refuse a sweep of more runs than N (default 1e6)")
    p.add_argument("--max-steps", metavar="N", help="refuse a sweep of more communication steps in all than N "
                                                    "(default 1e11, about 16 h of one worker)")
    p.set_defaults(func=_run_sweep)


def _cluster_options(p):
    """--scheduler and --workers of psmc sweep and psmc tune (checked together by `_workers`)."""
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://10.0.0.5:8786 "
                                                          "(default: a local cluster)")
    p.add_argument("--workers", metavar="N", help="worker processes of the local cluster (default: one per core)")


def _count(option, text):
    if text is None:
        return None
    if not re.fullmatch(r"\+?\d+", text.strip()) or int(text) < 1:
        raise ParameterError(f"{option} must be a whole number >= 1, got {text!r}")
    return int(text)


def _workers(args):
    """``--workers`` of psmc sweep and psmc tune (None: one per core), which only a local cluster takes."""
    workers = _count("--workers", args.workers)
    if args.scheduler is not None and workers is not None:
        raise ParameterError("--workers is for the local cluster: give --scheduler or --workers, not both")
    return workers


def _run_sweep(args):
    from .building.paths import check_output_file
    from .sweep import execute, html, sizes, spec

    workers = _workers(args)
    max_runs, max_steps = sizes.limit(args.max_runs, "--max-runs"), sizes.limit(args.max_steps, "--max-steps")
    sweep = spec.load(args.spec)
    spec.size(sweep, max_runs, max_steps)
    if args.html is not None:
        check_output_file(args.html, "--html")
    rows = execute.run(sweep, out=args.out, scheduler=args.scheduler, workers=workers, resume=args.resume,
                       progress=not args.no_progress, max_runs=max_runs, max_steps=max_steps,
                       announce=lambda line: print(line, file=sys.stderr, flush=True))
    failed = int(rows["diverged"].sum())
    print(f"sweep: {len(rows)} runs ({failed} diverged or failed) in {args.out}")
    if args.html is not None:
        print(f"sweep: {html.write(args.html, rows, sweep, 'psmc ' + ' '.join(sys.argv[1:]))}")
    return EXIT_OK


def add_tune(sub):
    p = sub.add_parser("tune", help="find gains with Optuna: trials on Dask, every step measured in C",
                       description="Optuna proposes the parameters of SPEC.toml's [search] (see examples/tune.toml); "
                                   "each trial runs the spec's scenarios as container FMUs with the Monitor FMU on a "
                                   "local Dask cluster or an existing one; the study lives in OUT.study, one row per "
                                   "trial in the Parquet file --out.")
    p.add_argument("spec", metavar="SPEC.toml", help="the tune spec")
    p.add_argument("--out", required=True, metavar="TRIALS.parquet", help="Parquet file of the trials")
    p.add_argument("--trials", metavar="N", help="finished trials the study ends with (default: the spec's trials)")
    _cluster_options(p)
    p.add_argument("--resume", action="store_true", help="continue the study beside --out (a tune killed or stopped)")
    p.add_argument("--html", metavar="FILE", help="also write the history, Pareto front, importances and best traces")
    p.add_argument("--json", action="store_true", help="end with one JSON line: best.params, best.metrics, trials")
    p.add_argument("--max-steps", metavar="N", help="refuse a tune of more communication steps in all (trials x "
                                                    "scenarios x steps) than N (default 1e11)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run_tune)


def _run_tune(args):
    import json

    from .building.paths import check_output_file
    from .tune import execute, html, report, spec
    from .tune.study import study_path

    workers = _workers(args)
    tune = spec.load(args.spec)
    trials = tune.trials if args.trials is None else spec.check_trials(args.trials)
    check_output_file(args.out)
    if args.html is not None:
        check_output_file(args.html, "--html")
    from .sweep import sizes

    max_steps = sizes.MAX_STEPS if args.max_steps is None else sizes.limit(args.max_steps, "--max-steps")
    rows, study = execute.run(tune, args.out, trials=trials, scheduler=args.scheduler, workers=workers,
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
