"""A benchmark's result as a small Markdown snippet that the guides include (docs/measured/NAME.md).

Shared by the benchmarks' ``--markdown PATH`` option: a table, then one line naming the command
that wrote it, the date and the machine (its cores and its load, the 1-minute load average at the
start and at the end of the run: the machine is often shared, and a figure measured under load is
slow and noisy). The guides include the file (pymdownx.snippets, ``--8<-- "docs/measured/NAME.md"``),
so a figure on the site is what the benchmark wrote, never retyped.

    from _markdown import Snippet          # benchmarks/ is the script's folder, so on sys.path
    snippet = Snippet.start()              # reads the load before the run
    ...
    snippet.write(path, ["case", "µs/step"], [["floor", "0.34"]], note="median of 3")
"""
from __future__ import annotations

import datetime
import os
import sys
from dataclasses import dataclass
from pathlib import Path


def add_option(parser):
    """The shared ``--markdown PATH`` option of the benchmarks."""
    parser.add_argument("--markdown", metavar="PATH", type=Path,
                        help="also write the result as a Markdown snippet (a table and the line naming this "
                             "command, the date and the load) for the guides to include, e.g. docs/measured/NAME.md")


def command_line(argv=None):
    """``python benchmarks/NAME.py ARGS`` as run, without ``--markdown PATH`` (the snippet's own path)."""
    argv = list(sys.argv if argv is None else argv)
    script = Path(argv[0])
    if script.is_absolute():
        try:
            script = script.relative_to(Path.cwd())
        except ValueError:
            script = Path("benchmarks") / script.name
    args, skip = [], False
    for word in argv[1:]:
        if skip:
            skip = False
        elif word == "--markdown":
            skip = True
        elif not word.startswith("--markdown="):
            args.append(word)
    return " ".join(["python", script.as_posix(), *args])


def cell(value):
    """One table cell: whitespace folded, ``|`` escaped."""
    return " ".join(str(value).split()).replace("|", "\\|")


def table(header, rows):
    """A Markdown table (a header row, the separator, one row per item)."""
    lines = ["| " + " | ".join(cell(h) for h in header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def _load():
    try:
        return os.getloadavg()[0]
    except OSError:  # no load average on this system
        return None


@dataclass
class Snippet:
    """The machine's load when the run started; ``write`` adds the load at its end."""

    load_start: float | None

    @classmethod
    def start(cls):
        return cls(_load())

    def machine(self):
        """``N cores, load A–B`` (1-minute load averages at the start and the end)."""
        end = _load()
        if self.load_start is None or end is None:
            return f"{os.cpu_count()} cores, load unknown"
        lo, hi = sorted((self.load_start, end))
        load = f"{lo:.1f}" if f"{lo:.1f}" == f"{hi:.1f}" else f"{lo:.1f}–{hi:.1f}"
        return f"{os.cpu_count()} cores, load {load} (1-minute average at the start and the end)"

    def line(self, command=None, note=None, via=None):
        """``Written by `COMMAND` (`VIA`) on DATE, machine: ...``: VIA, the script that ran COMMAND."""
        day = datetime.date.today().isoformat()
        text = f"Written by `{command or command_line()}`{f' (`{via}`)' if via else ''} on {day}, machine: {self.machine()}"
        return text + (f"; {note}" if note else "") + "."

    def write(self, path, header, rows, command=None, note=None, extra=None, via=None):
        """Writes the table, any ``extra`` Markdown after it, then the line; returns ``path``."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        body = table(header, rows) + ("\n\n" + extra.strip() if extra else "")
        path.write_text(body + "\n\n" + self.line(command, note, via) + "\n", encoding="utf-8")
        print(f"markdown: wrote {path}", file=sys.stderr)
        return path
