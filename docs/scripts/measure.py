"""Write the measured numbers the guides include (docs/measured/), from the commands that measure them.

    python docs/scripts/measure.py check     # docs/measured/check.txt: `psmc check --c1 1e4 --c2 10`
    python docs/scripts/measure.py claims    # docs/measured/claims.md: the claims table of `psmc report`
    python docs/scripts/measure.py claims --quick --out /tmp/claims.md   # the --quick report's table

The guides include these files (pymdownx.snippets), so a number on the site is the file a
command wrote, not a copy. tests/test_docs.py reruns `check` and compares it with the committed file.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
MEASURED = ROOT / "docs" / "measured"
CHECK_ARGS = ["check", "--c1", "1e4", "--c2", "10"]


def check(out):
    from psmc_cosim.cli import main

    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        code = main(CHECK_ARGS)
    out.write_text(f"$ psmc {' '.join(CHECK_ARGS)}\n{text.getvalue().rstrip()}\n(exit {code})\n")
    return out


def claims(out, quick):
    from psmc_cosim.report import write_report

    with tempfile.TemporaryDirectory() as tmp:
        _, rows = write_report(Path(tmp) / "validation.html", quick=quick, progress=False)
    cell = lambda text: " ".join(str(text).split()).replace("|", "\\|")  # noqa: E731
    lines = ["| claim | where | how it is measured | measured | verdict |", "|---|---|---|---|---|"]
    lines += [f"| {cell(c.claim)} | {cell(c.where)} | {cell(c.how)} | {cell(c.number)} | {cell(c.verdict)} |" for c in rows]
    out.write_text(f"Written by `psmc report{' --quick' if quick else ''}` (`python docs/scripts/measure.py claims"
                   f"{' --quick' if quick else ''}`):\n\n" + "\n".join(lines) + "\n")
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("what", choices=("check", "claims"))
    parser.add_argument("--quick", action="store_true", help="claims: the --quick report (short runs)")
    parser.add_argument("--out", type=Path, help="default: docs/measured/check.txt or claims.md")
    args = parser.parse_args(argv)
    out = args.out or MEASURED / ("check.txt" if args.what == "check" else "claims.md")
    out.parent.mkdir(parents=True, exist_ok=True)
    done = check(out) if args.what == "check" else claims(out, args.quick)
    print(f"measure: wrote {done}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
