"""mkdocs hook: the reference pages generated from the code at every build, so they cannot drift.

A page holds a marker ``<!-- generated: NAME -->``; on_page_markdown replaces it with
``GENERATORS[NAME]()``:

- ``cli``: every subcommand of ``psmc_cosim.cli.build_parser()`` (usage, description, each
  option with its metavar, default, choices and help), walked from the argparse objects;
- ``specs-plant``, ``specs-sweep``, ``specs-tune``: every key the one spec reader
  (``psmc_cosim/specfile.py``) is asked for while the shipped example specs are loaded, with the
  getter that reads it (its type) and the getter's arguments (its range), and the allowed keys of
  each table (``SpecFile.only_keys``);
- ``fmus``: every variable of every built-in component (``building.components.load``), as the
  FMUs' own documentation pages show them.

The generators import the package from this checkout (the folder above docs/).
"""
from __future__ import annotations

import argparse
import functools
import math
import os
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

MARKER = re.compile(r"<!-- generated: ([a-z-]+) -->")


def _cell(text):
    """Text for one Markdown table cell: no newlines, pipes escaped."""
    return " ".join(str(text).split()).replace("|", "\\|")


def _code(text):
    return f"`{text}`" if text not in ("", None) else ""


# ---------------------------------------------------------------- CLI
def _option_row(parser, action):
    formatter = parser._get_formatter()
    names = ", ".join(action.option_strings) if action.option_strings else action.dest
    takes = action.nargs != 0
    metavar = ""
    if takes:
        metavar = formatter._format_args(action, formatter._get_default_metavar_for_optional(action)
                                         if action.option_strings else action.dest)
    help_text = formatter._expand_help(action) if action.help else ""
    default = ""
    if takes and action.default not in (None, argparse.SUPPRESS) and action.option_strings:
        default = repr(action.default) if isinstance(action.default, str) else str(action.default)
    choices = ", ".join(map(str, action.choices)) if action.choices else ""
    return (f"| {_code(names)} | {_code(metavar)} | {_cell(default)} | {_cell(choices)} | {_cell(help_text)} |")


def cli():
    os.environ["COLUMNS"] = "100"  # argparse wraps the usage at the terminal's width: fixed here
    from psmc_cosim import cli as cli_module

    parser = cli_module.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    summaries = {a.dest: a.help for a in sub._choices_actions}
    out = ["```text", parser.format_usage().strip(), "```", "", "| command | what it does |", "|---|---|"]
    out += [f"| [`psmc {name}`](#psmc-{name}) | {_cell(summaries.get(name, ''))} |" for name in sub.choices]
    for name, p in sub.choices.items():
        out += ["", f"## psmc {name}", "", _cell(summaries.get(name, "")), "", "```text", p.format_usage().strip(), "```", ""]
        if p.description:
            out += ["```text", p.description.strip(), "```", ""]
        out += ["| argument | value | default | choices | help |", "|---|---|---|---|---|"]
        out += [_option_row(p, a) for a in p._actions if not isinstance(a, argparse._HelpAction)]
        if p.epilog:
            out += ["", "```text", p.epilog.strip(), "```"]
    return "\n".join(out)


# ---------------------------------------------------------------- spec formats
_GETTERS = ("number", "bound", "count", "choice", "string", "strings", "interval", "per", "expression")
_USER_NAMED = (r"^(parameters|model\.parameters|plant\.outputs|grid|monte_carlo|search|scenarios|monitor)\.([^.\[<]+)",)
_INSTANCE = re.compile(r"(?<=.)\b(controller|plant|reference)\.[A-Za-z_]\w*")


def _general(key):
    """A key with the names a spec chooses itself replaced by <name> and list indices by [i]."""
    key = re.sub(r"\[\d+\]", "[i]", key)
    key = _INSTANCE.sub("<instance.parameter>", key)
    for pattern in _USER_NAMED:
        key = re.sub(pattern, lambda m: f"{m.group(1)}.<name>" if m.group(2) not in _FIXED.get(m.group(1), ()) else m.group(0),
                     key)
    return key


_FIXED = {"monte_carlo": ("draws", "seed")}


def _constraint(kind, args, kwargs):
    if kind == "number":
        minimum, strict = kwargs.get("minimum", args[0] if args else None), kwargs.get("strict", args[1] if len(args) > 1 else True)
        return "finite" if minimum is None else f"finite, {'>' if strict else '>='} {minimum:g}"
    if kind == "bound":
        return "a number, may be ±inf, not NaN"
    if kind == "count":
        return f"whole number >= {kwargs.get('minimum', args[0] if args else 0)}"
    if kind == "choice":
        return "one of " + ", ".join(map(str, kwargs.get("allowed", args[0] if args else ())))
    if kind == "strings":
        return "non-empty list of strings"
    if kind == "interval":
        return "[low, high], finite, low < high"
    if kind == "per":
        return "a scalar or a list of n (one per coordinate)"
    if kind == "expression":
        return "an expression (the safe subset of psmc_cosim.plants.expressions)"
    return ""


# arm3.toml has the keys of arm2.toml (both vector form) and takes seconds of sympy: left out.
PLANT_EXAMPLES = ("underwater", "maglev", "duffing", "arm2")


@functools.cache
def _record():
    """Load every shipped spec with SpecFile's getters wrapped; {kind of spec: (keys, tables)}."""
    from psmc_cosim import specfile
    from psmc_cosim.plants import load as plant_load
    from psmc_cosim.plants import reader as plant_reader
    from psmc_cosim.sweep import spec as sweep_spec
    from psmc_cosim.tune import spec as tune_spec

    log = {"keys": {}, "tables": {}}

    def wrap(cls, name):
        original = cls.__dict__[name]

        @functools.wraps(original)
        def recorded(self, *args, **kwargs):
            value = original(self, *args, **kwargs)
            if name == "expression":  # (table, key, name, ...): the entry is key.name
                key, rest = f"{args[1]}.{args[2]}", ()
            else:  # (key, value, *constraints)
                key, rest = args[0], args[2:]
            if self.path.resolve() in log["paths"]:  # not a plant spec that a sweep or tune spec names
                log["keys"].setdefault(_general(key), (name, _constraint(name, rest, kwargs), self.path.name))
            return value

        def only(self, table, key, allowed):
            if self.path.resolve() in log["paths"]:
                log["tables"].setdefault(_general(key) or "(top level)", set()).update(allowed)
            return original(self, table, key, allowed)

        setattr(cls, name, only if name == "only_keys" else recorded)
        return original

    classes = [specfile.SpecFile, plant_reader.SpecReader]
    saved = []
    for cls in classes:
        for name in (*_GETTERS, "only_keys"):
            if name in cls.__dict__:
                saved.append((cls, name, wrap(cls, name)))
    result = {}
    try:
        for kind, loader, paths in (
                ("plant", plant_load.load, [ROOT / "examples" / "plants" / f"{n}.toml" for n in PLANT_EXAMPLES]),
                ("sweep", sweep_spec.load, [ROOT / "examples" / "sweep.toml",
                                            *sorted((ROOT / "psmc_cosim" / "sweeps").glob("*.toml"))]),
                ("tune", tune_spec.load, sorted((ROOT / "examples").glob("tune*.toml")))):
            log["keys"], log["tables"], log["paths"] = {}, {}, {p.resolve() for p in paths}
            for path in paths:
                loader(path)
            result[kind] = (dict(log["keys"]), {k: sorted(v) for k, v in log["tables"].items()},
                            [p.relative_to(ROOT).as_posix() for p in paths])
    finally:
        for cls, name, original in saved:
            setattr(cls, name, original)
    return result


def _specs(kind):
    keys, tables, paths = _record()[kind]
    out = [f"Recorded while `psmc_cosim` loads {', '.join(f'`{p}`' for p in paths)}. "
           "`<name>` stands for a name the spec chooses; `[i]` for a list element.", "",
           "**Allowed keys of each table** (`SpecFile.only_keys`; any other key is refused, exit 2):", "",
           "| table | allowed keys |", "|---|---|"]
    out += [f"| `{t}` | {', '.join(f'`{k}`' for k in allowed)} |" for t, allowed in sorted(tables.items())]
    out += ["", "**Values read** (the getter of `SpecFile` that reads each, hence its type and range):", "",
            "| key | read as | type and range | first seen in |", "|---|---|---|---|"]
    out += [f"| `{_cell(k)}` | `{g}` | {_cell(c)} | `{f}` |" for k, (g, c, f) in sorted(keys.items())]
    return "\n".join(out)


# ---------------------------------------------------------------- FMUs
def _num(x):
    if x is None:
        return ""
    if isinstance(x, float) and math.isinf(x):
        return ""
    from psmc_cosim.building.components import format_number

    return format_number(x)


def fmus():
    from psmc_cosim.building.components import COMPONENTS, load

    out = []
    for name in COMPONENTS:
        c = load(name)
        variables = c.declaration or c.variables
        out += [f"## {name}", "", _cell(c.description), ""]
        if c.equations:
            out += [f"{i}. {_cell(eq)}" for i, eq in enumerate(c.equations, start=1)] + [""]
        out += ["| variable | causality | type | dims | unit | start | range | description |",
                "|---|---|---|---|---|---|---|---|"]
        for v in variables:
            dims = "×".join(v.shape) if v.shape else ""
            lo, hi = _num(v.min), _num(v.max)
            span = (f"{'(' if v.min_exclusive else '['}{lo or '−∞'}, {hi or '∞'}{')' if v.max_exclusive else ']'}"
                    if lo or hi else "")
            choices = c.choices.get(v.name)
            desc = v.description + (f" ({', '.join(f'{k} = {val}' for k, val in choices.items())})"
                                    if isinstance(choices, dict) else "")
            out.append(f"| `{v.name}` | {v.causality} | {v.type} | {dims} | {_cell(v.unit or '')} | "
                       f"{_cell(_num(v.start))} | {span} | {_cell(desc)} |")
        out.append("")
    return "\n".join(out)


GENERATORS = {"cli": cli, "fmus": fmus, "specs-plant": lambda: _specs("plant"),
              "specs-sweep": lambda: _specs("sweep"), "specs-tune": lambda: _specs("tune")}


def on_page_markdown(markdown, page, config, files):
    return MARKER.sub(lambda m: GENERATORS[m.group(1)](), markdown)
