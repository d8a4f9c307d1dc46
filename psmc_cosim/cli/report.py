"""``psmc report``: co-simulate every scenario and write the HTML validation report."""
import sys

from ..building.paths import check_output_file
from .common import EXIT_OK, add_plant


def add(sub):
    p = sub.add_parser("report", help="co-simulate every scenario and write the HTML validation report")
    p.add_argument("--out", default="reports/validation.html", help="HTML file (default reports/validation.html)")
    p.add_argument("--quick", action="store_true", help="short runs: a smoke test, not the full report")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_plant(p)
    p.set_defaults(func=run)


def run(args):
    from ..report import write_report  # here, not at the top: the report's modules (~60 ms) stay out of psmc --help

    check_output_file(args.out)
    out, claims = write_report(args.out, quick=args.quick, progress=not args.no_progress, plant=args.plant,
                               command="psmc " + " ".join(sys.argv[1:]) if sys.argv[1:] else "psmc report")
    for c in claims:
        print(f"{c.verdict:30s} {c.where:22s} {c.claim}")
    print(f"report: {out}")
    return EXIT_OK
