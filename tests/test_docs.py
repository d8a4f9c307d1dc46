"""The documentation site cannot rot: it builds in strict mode, its generated references hold
every option and variable, and every shell block a guide marks as runnable runs and exits as
the guide says.

A runnable block is a ```sh fence with an HTML comment on the line before it (invisible on the
page): ``<!-- run -->`` (runs as written, exit 0), ``<!-- run exit=3 -->`` (exits 3) or
``<!-- run quick="COMMAND" -->`` (the real run is long: COMMAND, a short variant, runs instead and
exits 0). The blocks run in a temporary folder that holds the checkout's examples/, psmc_cosim/,
benchmarks/ and docs/, with the session's FMUs as the build folder.

Needs mkdocs, mkdocs-material and mkdocstrings[python] (the ``docs`` extra; the ``test`` extra
includes them): without them the tests skip, except under CI=true, where they fail.
"""
from __future__ import annotations

import argparse
import html as html_module
import importlib.util
import os
import re
import shlex
import subprocess
import sys
import urllib.parse
from pathlib import Path

import pytest
from ascii_maths import ascii_maths

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
MISSING = [m for m in ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python")
           if importlib.util.find_spec(m.split(".")[0]) is None
           or (m == "mkdocstrings_handlers.python" and importlib.util.find_spec("mkdocstrings_handlers") is None)]
if MISSING and os.environ.get("CI") != "true":
    pytest.skip(f"the docs packages are not installed ({', '.join(MISSING)}): pip install -e \".[docs]\"",
                allow_module_level=True)

RUN = re.compile(r"^<!-- run(?P<attrs>[^>]*?)-->\n```sh\n(?P<body>.*?)^```", re.M | re.S)
MARKER = re.compile(r"^<!-- run\b", re.M)
README_COMMANDS = ('pip install -e . && psmc report', 'pip install -e ".[test]" && ruff check && python -m pytest -q -rs')


def _blocks():
    """(page, line, attrs, body) of every runnable block of the guides."""
    found = []
    for page in sorted(DOCS.rglob("*.md")):
        text = page.read_text(encoding="utf-8")
        assert len(MARKER.findall(text)) == len(RUN.findall(text)), f"{page}: a run marker not followed by a ```sh block"
        for m in RUN.finditer(text):
            found.append((page.relative_to(ROOT).as_posix(), text[:m.start()].count("\n") + 1, m["attrs"].strip(), m["body"]))
    return found


BLOCKS = _blocks()


def _attrs(text):
    """{'exit': int, 'quick': str or None} of a marker's attributes."""
    attrs = dict(exit=0, quick=None)
    for word in shlex.split(text):
        key, _, value = word.partition("=")
        assert key in attrs and value, f"unknown run attribute {word!r}"
        attrs[key] = int(value) if key == "exit" else value
    return attrs


def _env(fmu_dir):
    env = dict(os.environ, PYTHONPATH=str(ROOT), PSMC_BUILD_DIR=str(fmu_dir), NO_MKDOCS_2_WARNING="1",
               PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    env.pop("PSMC_DEBUG", None)
    return env


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The site built with --strict; (folder, the build's log)."""
    out = tmp_path_factory.mktemp("site")
    env = dict(os.environ, PYTHONPATH=str(ROOT), NO_MKDOCS_2_WARNING="1")
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=600)
    log = done.stdout + done.stderr
    assert done.returncode == 0, log
    return out, log


def test_site_builds_strict_without_warnings(site):
    out, log = site
    assert "WARNING" not in log, log
    for page in ("index.html", "guides/quickstart.html", "guides/plant-spec.html", "guides/sweeps.html",
                 "reference/cli.html", "reference/api/index.html", "reference/specs.html", "reference/fmus.html",
                 "concepts/controller.html", "concepts/proofs.html", "gallery.html", "changelog.html", "citing.html"):
        assert (out / page).is_file(), page
    assert (out / "assets" / "sine_tracking.png").stat().st_size > 10_000


def test_cli_reference_holds_every_subcommand_and_option(site):
    """Walks the parser here, independently of the hook, and finds each option on the page."""
    from psmc_cosim.cli import build_parser

    html = (site[0] / "reference" / "cli.html").read_text(encoding="utf-8")
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert len(sub.choices) >= 7
    for name, parser in sub.choices.items():
        assert f'id="psmc-{name}"' in html, name
        section = html.split(f'id="psmc-{name}"', 1)[1].split('<h2 id="psmc-', 1)[0]
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):
                continue  # -h of every subcommand: left out of the page
            for option in action.option_strings:
                assert f"<code>{option}" in section or f", {option}" in section, (name, option)


def test_fmu_reference_holds_every_variable(site):
    from psmc_cosim.building.components import COMPONENTS, load

    html = (site[0] / "reference" / "fmus.html").read_text(encoding="utf-8")
    for name in COMPONENTS:
        assert f'id="{name.lower()}"' in html, name
        section = html.split(f'id="{name.lower()}"', 1)[1].split("<h2 ", 1)[0]
        for v in load(name).variables:
            assert f"<code>{v.name}</code>" in section, (name, v.name)


def test_spec_reference_names_the_readers_keys(site):
    html = (site[0] / "reference" / "specs.html").read_text(encoding="utf-8")
    for key in ("operating_range", "actuator.u_min", "monte_carlo.draws", "sampler", "objectives[i].direction"):
        assert f"<code>{key}</code>" in html, key


def test_readme_holds_the_two_commands_and_ci_runs_the_test_one():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for command in README_COMMANDS:
        assert f"```sh\n{command}\n```" in readme, command
    assert (ROOT / ".ci" / "run").read_text().rstrip().splitlines()[-1] == README_COMMANDS[1]
    assert len(readme.splitlines()) <= 150


def test_readme_costs_are_the_measured_ones():
    """The UR5's cost per call the README quotes is the row bench_codegen.py wrote."""
    row = next(line for line in (ROOT / "docs" / "measured" / "codegen.md").read_text().splitlines()
               if line.startswith("| UR5 (6) | straight |"))
    dynamics, model = (cell.strip() for cell in row.split("|")[3:5])
    readme = " ".join((ROOT / "README.md").read_text().split())
    assert f"the UR5's M and h in {dynamics} ns, the model with its partials in {model} ns" in readme


def test_guides_mark_blocks_runnable():
    pages = {page for page, *_ in BLOCKS}
    assert len(BLOCKS) >= 8 and len(pages) >= 5, BLOCKS


@pytest.mark.parametrize("page, line, attrs, body", BLOCKS, ids=[f"{p}:{n}" for p, n, *_ in BLOCKS])
def test_runnable_block(page, line, attrs, body, tmp_path, fmu_dir):
    attrs = _attrs(attrs)
    script = body
    if attrs["quick"]:
        quick = attrs["quick"]
        assert " ".join(quick.split()[:2]) in body, f"{page}:{line}: the quick variant runs another command than the block"
        script = quick
    for name in ("examples", "psmc_cosim", "benchmarks", "docs"):
        (tmp_path / name).symlink_to(ROOT / name)
    done = subprocess.run(["bash", "-e", "-c", script], cwd=tmp_path, env=_env(fmu_dir), capture_output=True,
                          text=True, timeout=900)
    assert done.returncode == attrs["exit"], f"{page}:{line}: {script!r} exited {done.returncode}\n{done.stdout}\n{done.stderr}"


def _steady(text):
    """check.txt without the Lyapunov residual (a rounding-level number that may move with numpy)."""
    return [line for line in text.splitlines() if "lyap residual" not in line]


def test_measured_check_is_what_the_command_prints(tmp_path, fmu_dir):
    out = tmp_path / "check.txt"
    subprocess.run([sys.executable, str(DOCS / "scripts" / "measure.py"), "check", "--out", str(out)], check=True,
                   env=_env(fmu_dir), timeout=300)
    assert _steady(out.read_text()) == _steady((DOCS / "measured" / "check.txt").read_text())


def test_verdicts_guide_shows_each_verdict_with_its_command():
    """docs/measured/verdicts_*.md (`python docs/scripts/measure.py verdicts`): a proved check exits 0,
    a failing one names its point and exits 1, and `--at` at that point, rerun here, prints what the
    file holds; a k within the search's tolerance of the supremum is not proved on every rerun (exit 1),
    and one above the printed upper bound is proved."""
    guide = (DOCS / "guides" / "verdicts.md").read_text(encoding="utf-8")
    blocks = {}
    for kind in ("proved", "fails", "not_proved"):
        assert f'--8<-- "docs/measured/verdicts_{kind}.md"' in guide, kind
        text = (DOCS / "measured" / f"verdicts_{kind}.md").read_text(encoding="utf-8")
        blocks[kind] = re.findall(r"^\$ psmc (.*?)\n(.*?)^\(exit (\d+)\)$", text, re.M | re.S)
    (command, output, code), = blocks["proved"]
    assert code == "0" and "NOT PROVED" not in output and "FAILS" not in output and output.count("  proved  ") >= 5
    (command, output, code), (at_command, at_output, at_code) = blocks["fails"]
    point = re.search(r"fails at q = ([-\d.e]+), qd = ([-\d.e]+), t = ([-\d.e]+), u = ([-\d.e]+):", output)
    assert code == "1" and point and at_code == "0"
    q, qd, t, u = point.groups()
    assert at_command.endswith(f"--at q={q},qd={qd},u={u},t={t}"), at_command
    from psmc_cosim.cli import main
    import contextlib
    import io
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(shlex.split(at_command)) == 0
    assert printed.getvalue().strip() == at_output.strip()
    w = float(re.search(r"w = \(C2 \+ J2\)·d\s+\[(\S+)\]", at_output)[1])
    assert abs(abs(w) - float(re.search(r"W/k = (\S+),", output)[1])) < 1e-6 * abs(w)   # k = 1: |w| is W/k there
    (close, close_out, close_code), (above, above_out, above_code) = blocks["not_proved"]
    assert close_code == "1" and "not proved (gap" in close_out and "stopped by tolerance" in close_out
    upper = float(re.search(r"so W <= \[(\S+)\]", close_out)[1])
    k_close, k_above = (float(re.search(r"--k (\S+)", c)[1]) for c in (close, above))
    assert k_close < upper < k_above and above_code == "0" and "NOT PROVED" not in above_out
    # stopped by the tolerance, not the budget: a rerun prints the same verdict (the seconds aside)
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(shlex.split(close)) == 1
    def seconds_aside(text):
        return re.sub(r"in [\d.]+ s", "in _ s", next(ln for ln in text.splitlines() if "NOT PROVED   reaching" in ln))
    assert seconds_aside(printed.getvalue()) == seconds_aside(close_out)


def test_figure_script_draws_a_real_run(tmp_path, fmu_dir):
    out, numbers = tmp_path / "fig.png", tmp_path / "numbers.md"
    subprocess.run([sys.executable, str(DOCS / "scripts" / "make_figure.py"), "--stop", "1.2", "--out", str(out),
                    "--numbers", str(numbers)], check=True, env=_env(fmu_dir), timeout=600)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
    # max |e1| after 1 s on [1, 1.2] s is at most the full run's (committed) figure and of the same order
    full = dict(re.findall(r"\| k = (\S+) \| (\S+) m \|", (DOCS / "measured" / "sine_tracking.md").read_text()))
    short = dict(re.findall(r"\| k = (\S+) \| (\S+) m \|", numbers.read_text()))
    assert set(full) == set(short) == {"100000", "1"}
    for k in full:
        assert 0.05 * float(full[k]) < float(short[k]) <= float(full[k]) * (1 + 1e-12), k


# A number a command measured is included from the file the command wrote (docs/measured/), never
# typed. The rule, on every page's own text (an included file's rows are not in it), outside code
# fences: a table's body row types a measured number when a cell after the first (the first names
# the case: its numbers, e.g. a run's length, are the setup) holds a number with a unit of time or
# size, or holds a number under a header cell that names such a unit (`µs/step`, `s wall`). A table
# whose paragraph above, or a row that, says "(measured on DATE by `COMMAND`, not regenerated)" is
# a figure this machine cannot measure again, kept and marked. TYPED_ALLOWED: pages exempted while
# they are converted (docs/guides/urdf.md was, until it included its numbers; none is now).
TYPED_ALLOWED: set[str] = set()
UNIT = r"(?:s|ms|µs|us|ns|min|kB|KB|MB|MiB|GB|GiB)"  # not B alone: the papers' bound B
NUMBER_UNIT = re.compile(rf"(?<![\w.])\d+(?:\.\d+)?(?:e[-+]?\d+)?[ \u00a0]?{UNIT}(?![\w/])")
HEADER_UNIT = re.compile(rf"(?:^|[\s(\[])(?:{UNIT})(?=$|[\s)\]/,])")
NUMBER = re.compile(r"(?<![\w.])\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w])")
NOT_REGENERATED = re.compile(r"\(measured on \d{4}-\d{2}-\d{2} by `[^`]+`, not regenerated\)")


def _cells(row):
    """The cells of a Markdown table row (``\\|`` is a | inside a cell)."""
    return [c.strip() for c in re.split(r"(?<!\\)\|", row.strip())[1:-1]]


def typed_rows(text):
    """(line number, row) of every table row of ``text`` that types a measured number (the rule above)."""
    found, lines, fenced, i = [], text.splitlines(), False, 0
    while i < len(lines):
        if lines[i].lstrip().startswith("```"):
            fenced = not fenced
        if fenced or not lines[i].startswith("|"):
            i += 1
            continue
        start = i
        while i < len(lines) and lines[i].startswith("|"):
            i += 1
        above = "\n".join(lines[max(0, start - 6):start]).split("\n\n")[-1]
        header, body = _cells(lines[start]), lines[start + 2:i]
        for n, row in enumerate(body, start + 3):
            cells = _cells(row)[1:]
            units = [bool(HEADER_UNIT.search(h)) for h in header[1:]]
            typed = any(NUMBER_UNIT.search(c) or (unit and NUMBER.search(c)) for c, unit in zip(cells, units))
            if typed and not NOT_REGENERATED.search(above) and not NOT_REGENERATED.search(row):
                found.append((n, row))
    return found


def test_no_page_types_a_measured_number_in_a_table():
    typed = {}
    for page in sorted(DOCS.rglob("*.md")):
        name = page.relative_to(ROOT).as_posix()
        if name.startswith("docs/measured/") or name in TYPED_ALLOWED:
            continue
        rows = typed_rows(page.read_text(encoding="utf-8"))
        if rows:
            typed[name] = rows
    assert not typed, "measured numbers typed in tables (include the file their command writes instead):\n" + \
        "\n".join(f"{p}:{n}: {row}" for p, rows in typed.items() for n, row in rows)


def test_the_typed_number_rule_catches_typed_tables():
    """Rows as the guides typed them before their numbers were included: each is caught."""
    header_unit = ("| path | µs/step | × floor |\n|---|---|---|\n| C floor, FMI 3 / FMI 2 | 0.34 / 0.33 | 1.00 |\n"
                   "| Python master (fmpy), FMI 3 | 4.7 | 14 |\n")
    cell_unit = ("| case | measured |\n|---|---|\n| `stop = 1e12` | exit 2 in 0.8 s: `a run of 1e+17 steps` |\n"
                 "| 1e8 Monte Carlo draws | exit 2 in 1.0 s, 125 MB |\n| first row | 2.1–2.3 s |\n")
    assert [n for n, _ in typed_rows(header_unit)] == [3, 4]
    assert [n for n, _ in typed_rows(cell_unit)] == [3, 4, 5]
    assert typed_rows("Intro.\n\n" + header_unit.replace("0.34 / 0.33", "fast").replace("4.7", "slow")
                      .replace("| 1.00 |", "| x |").replace("| 14 |", "| y |")) == []
    # the setup in the first column, code, an include and a marked table are not typed numbers
    assert typed_rows("| run | verdict |\n|---|---|\n| 0.05 s of the sine, h = 1e-5 s | identical |\n") == []
    assert typed_rows("```\n" + cell_unit + "```\n") == []
    assert typed_rows('--8<-- "docs/measured/sizes.md"\n') == []
    marked = "Measured (measured on 2026-12-17 by `python benchmarks/bench_sizes.py`, not regenerated):\n"
    assert typed_rows(marked + cell_unit) == []
    assert len(typed_rows("Measured by `python benchmarks/bench_sizes.py`:\n" + cell_unit)) == 3


def test_measured_snippets_name_their_command():
    """Every Markdown file a command wrote for the guides ends with the line naming it."""
    line = re.compile(r"^Written by `[^`]+`.* on \d{4}-\d{2}-\d{2}, machine: \d+ cores, load ", re.M)
    for page in sorted((DOCS / "measured").glob("*.md")):
        if page.name not in SNIPPETS_WITHOUT_LINE:
            assert line.search(page.read_text(encoding="utf-8").strip().splitlines()[-1]), page.name


SNIPPETS_WITHOUT_LINE = {"sine_tracking.md"}  # docs/scripts/make_figure.py's numbers, named beside the figure


def test_snippet_helper_names_the_command_and_escapes_cells():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from _markdown import command_line, table

    argv = ["benchmarks/bench_x.py", "--repeat", "3", "--markdown", "docs/measured/x.md", "--json"]
    assert command_line(argv) == "python benchmarks/bench_x.py --repeat 3 --json"
    assert command_line(["benchmarks/bench_x.py", "--markdown=docs/measured/x.md"]) == "python benchmarks/bench_x.py"
    assert table(["a", "b"], [["1|2", " x \n y "]]) == "| a | b |\n|---|---|\n| 1\\|2 | x y |"


# ---------------------------------------------------------------- the site as a reader gets it
def test_site_has_the_four_parts_and_labels_are_page_titles():
    """mkdocs.yml names each page without a label, so each nav entry is the page's own first heading."""
    import yaml

    class Loader(yaml.SafeLoader):
        pass

    Loader.add_multi_constructor("tag:yaml.org,2002:python/", lambda loader, suffix, node: None)
    nav = yaml.load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"), Loader=Loader)["nav"]
    assert [next(iter(part)) for part in nav] == ["Getting started", "Guides", "Concepts", "Reference"]
    pages = [page for part in nav for page in next(iter(part.values()))]
    assert all(isinstance(page, str) for page in pages), [p for p in pages if not isinstance(p, str)]
    titles = []
    for page in pages:
        first = (DOCS / page).read_text(encoding="utf-8").lstrip().splitlines()[0]
        assert first.startswith("# ") or first.startswith("--8<--"), (page, first)
        titles.append(first)
    assert len(set(titles)) == len(titles), [t for t in titles if titles.count(t) > 1]   # no two labels alike
    assert "concepts/proofs.md" in pages and "gallery.md" in pages and "changelog.md" in pages


def test_no_page_cites_a_file_users_do_not_have():
    for page in sorted(DOCS.rglob("*.md")):
        assert "DESIGN" not in page.read_text(encoding="utf-8"), page


def test_landing_page_draws_the_loop_from_its_script(tmp_path):
    index = (DOCS / "index.md").read_text(encoding="utf-8")
    assert "(assets/loop.svg)" in index and "docs/scripts/draw_loop.py" in index
    for command in README_COMMANDS:
        assert f"```sh\n{command}\n```" in index, command
    out = tmp_path / "loop.svg"
    subprocess.run([sys.executable, str(DOCS / "scripts" / "draw_loop.py"), "--out", str(out)], check=True, capture_output=True)
    assert out.read_text(encoding="utf-8") == (DOCS / "assets" / "loop.svg").read_text(encoding="utf-8"), \
        "docs/assets/loop.svg is not what docs/scripts/draw_loop.py draws: run it"
    svg = out.read_text(encoding="utf-8")
    for box in ("Reference", "PSMC", "proxy", "PD coupling", "Plant", "Monitor"):
        assert f">{box}" in svg, box


def test_maths_and_links_in_the_built_pages(site):
    out, _ = site
    for page, at_least in (("concepts/controller.html", 20), ("concepts/bounds.html", 10), ("concepts/ndof.html", 8),
                           ("concepts/proofs.html", 8)):
        html = (out / page).read_text(encoding="utf-8")
        assert html.count("<math ") >= at_least, page
        assert 'class="arithmatex"' not in html, page     # every formula converted
    claims = (out / "guides" / "claims.html").read_text(encoding="utf-8")
    table = claims.split("how it is measured", 1)[1].split("</table>", 1)[0]
    assert table.count("<math ") >= 15 and "$" not in table, table[:2000]
    ndof = (out / "guides" / "ndof.html").read_text(encoding="utf-8")
    assert 'href="../files/examples/plants/arm2.toml.html"><code>' in ndof      # a copy in the site (below)
    cli = (out / "reference" / "cli.html").read_text(encoding="utf-8")
    assert "\\|" not in cli and "[--fmi {2,3}]" in cli
    notfound = (out / "404.html").read_text(encoding="utf-8")
    assert not re.search(r'\s(?:href|src)="/', notfound), re.findall(r'\s(?:href|src)="/[^"]*"', notfound)[:5]
    for page in ("index.html", "concepts/loop.html", "gallery.html", "changelog.html", "citing.html"):
        html = (out / page).read_text(encoding="utf-8")
        assert "fonts.googleapis" not in html and "unpkg.com" not in html and 'data-md-component="source"' not in html, page
    assert (out / "search" / "search_index.js").is_file()        # the offline plugin's index, for file://
    assert "Changelog" in (out / "changelog.html").read_text(encoding="utf-8")


# Characters that write maths in Unicode: a page's prose writes these as LaTeX ($...$), which the maths hook
# typesets. Not listed, as they also stand in plain prose: arrows (Reference → PSMC), × of counts (12 FMUs × 3),
# ± and ² of numbers with units (±10 %, rad/s²), dashes. Allowed: · between letters, a unit's product (N·m).
UNICODE_MATHS = "≤≥≻≺⪰⪯‖∈∉λκμβζωσγδΔπφ∂∑√≈≠∞∝⁻ᵀ₀₁₂₃ᵢⱼ̂̇̈−ṗṡėẋ"
UNIT_DOT = re.compile(r"(?<=[A-Za-z])·(?=[A-Za-z])")
PROSE_PAGES = [DOCS / "index.md", *sorted((DOCS / "guides").glob("*.md")), *sorted((DOCS / "concepts").glob("*.md"))]


def _prose(markdown):
    """A page's Markdown without what is not prose: fenced code, inline code, HTML comments, the included
    files (``--8<--`` lines: the measured files, written by scripts) and the LaTeX already between $ $."""
    text = re.sub(r"^[ \t]*(```|~~~).*?^[ \t]*\1", "", markdown, flags=re.M | re.S)
    text = re.sub(r"^[ \t]*--8<--.*$", "", text, flags=re.M)
    text = re.sub(r"<!--.*?-->", "", text, flags=re.S)
    text = re.sub(r"\$\$.*?\$\$", "", text, flags=re.S)
    text = re.sub(r"(`+).+?\1", "", text, flags=re.S)
    return re.sub(r"\$[^$\n]+\$", "", text)


def _unicode_maths(markdown):
    """The prose lines of a page that write maths in Unicode."""
    return [line.strip() for line in UNIT_DOT.sub("", _prose(markdown)).splitlines() if any(c in line for c in UNICODE_MATHS)]


def test_prose_maths_is_latex():
    """Every formula of the guides, concepts and landing page is LaTeX: no Unicode maths in their prose."""
    found = {page.relative_to(ROOT).as_posix(): lines for page in PROSE_PAGES
             if (lines := _unicode_maths(page.read_text(encoding="utf-8")))}
    assert not found, found


def test_the_prose_maths_rule_catches_unicode():
    assert _unicode_maths("## The error: κ‖g‖₁\n") == ["## The error: κ‖g‖₁"]
    assert _unicode_maths("- q ∈ [min q_d − δq, max q_d + δq]\n") != []
    assert _unicode_maths("holds if h ≤ D/P\n") == ["holds if h ≤ D/P"]
    assert _unicode_maths("a torque of 40 N·m, Reference → PSMC, 12 FMUs × 3, ±10 %\n") == []
    assert _unicode_maths("`h ≤ D/P` and $h \\le D/P$ and $$\n\\lambda\n$$\n```sh\necho ≤\n```\n") == []
    assert _unicode_maths('--8<-- "docs/measured/proofs.md"\n<!-- λ -->\n') == []


# The pages written by hand whose prose may hold a formula: the guides, concepts and landing page, the gallery
# and the reference pages not generated (the CLI's is the parser's text, the API's the docstrings').
FORMULA_PAGES = [*PROSE_PAGES, DOCS / "gallery.md",
                 *(p for p in sorted((DOCS / "reference").glob("*.md")) if p.name != "cli.md")]
IMAGE_OR_LINK_TARGET = re.compile(r"!\[[^\]]*\]|\]\([^)]*\)|^\|.*$", re.M)   # alt texts, link targets, table rows


def _ascii_maths(markdown):
    """[(rule, text)] of the formulas a page's prose writes in ASCII (tests/ascii_maths.py's rules)."""
    return ascii_maths(IMAGE_OR_LINK_TARGET.sub(" ", _prose(markdown)))


def test_prose_maths_is_not_ascii():
    """No formula in ASCII in the pages' prose (``h = 1e-5 s``, ``n <= 4``, ``max |e1|``): LaTeX is typeset."""
    found = {page.relative_to(ROOT).as_posix(): hits for page in FORMULA_PAGES
             if (hits := _ascii_maths(page.read_text(encoding="utf-8")))}
    assert not found, found
    assert not {page.relative_to(ROOT).as_posix(): lines for page in FORMULA_PAGES
                if (lines := _unicode_maths(page.read_text(encoding="utf-8")))}


def test_the_ascii_maths_rule_sees_formulas_outside_code_images_and_tables():
    assert [k for k, _ in _ascii_maths("with k = 1e5 at h = 1e-5 s, (n <= 4), max |e1| and 4.4x\n")] == \
        ["comparison", "relation", "relation", "factor", "absolute value"]
    assert _ascii_maths("![max |e1| over c1](a.png) `k = 1` $k = 1$ [a](b.md#x=1)\n| a = 1 | b |\n"
                        "Reference -> PSMC, a <- b, rad/s\n\n    stop = 2.0\n") == []


def test_built_pages_typeset_the_prose_maths(site):
    """In the built guides, concepts and landing page: every $...$ became MathML (no $ or \\( left in the text
    outside code and maths), and a page that includes no measured file holds no Unicode maths in its text."""
    for page in PROSE_PAGES:
        name = page.relative_to(DOCS).with_suffix(".html").as_posix()
        body = (site[0] / name).read_text(encoding="utf-8").split("<article", 1)[1].split("</article>", 1)[0]
        text = re.sub(r"<[^>]+>", "", re.sub(r"<pre\b.*?</pre>|<code\b.*?</code>|<math\b.*?</math>", " ", body, flags=re.S))
        text = UNIT_DOT.sub("", html_module.unescape(text))
        assert 'class="arithmatex"' not in body and "\\(" not in text, name
        assert "$" not in text, (name, [text[max(0, m.start() - 60):m.start() + 60] for m in re.finditer(r"\$", text)][:3])
        if "--8<--" not in page.read_text(encoding="utf-8"):
            assert not [c for c in UNICODE_MATHS if c in text], (name, [c for c in UNICODE_MATHS if c in text])
    bounds = (site[0] / "concepts" / "bounds.html").read_text(encoding="utf-8")
    toc = bounds.split('href="#the-tracking-error-kappa-g_1" class="md-nav__link">', 1)[1].split("</a>", 1)[0]
    assert "<math " in toc and "\\(" not in toc, toc     # a heading's formula typeset in the table of contents too


def test_file_mentions_link_to_copies_in_the_site(site):
    """A small text file a page names links to its page in the site's source view (its text, escaped) and
    the copy of the file beside it, byte for byte; a folder links to its listing there."""
    import html as html_lib

    out, _ = site
    for page, path in (("guides/ndof.html", "examples/plants/arm2.toml"), ("concepts/proofs.html", "tests/robots/arm3.urdf"),
                       ("citing.html", "CITATION.cff"), ("guides/ndof.html", "benchmarks/bench_ndof.py")):
        text = (out / page).read_text(encoding="utf-8")
        up = "../" * page.count("/")
        assert f'href="{up}files/{path}.html"><code>' in text, (page, path)
        assert (out / "files" / path).read_bytes() == (ROOT / path).read_bytes(), path
        view = (out / "files" / f"{path}.html").read_text(encoding="utf-8")
        assert html_lib.escape((ROOT / path).read_text(encoding="utf-8")) in view, path
        assert f'href="{"../" * (path.count("/") + 1)}index.html"' in view and "http" not in view.split("</header>")[1]
    contributing = (out / "guides" / "contributing.html").read_text(encoding="utf-8")
    assert 'href="../files/docs/hooks/index.html"><code>' in contributing   # a folder: its listing
    listing = (out / "files" / "docs" / "hooks" / "index.html").read_text(encoding="utf-8")
    assert 'href="offline.py.html"' in listing and 'href="source_view.py.html"' in listing


def test_every_file_link_of_the_site_opens_a_file_of_the_site(site):
    """Every link of every built page into the source view (a mention, the header's link, a listing's
    row, a file page's folders) names a file of the site, and its #anchor an id of that file; no page
    names the placeholder addresses that the site used before (the project has none)."""
    out, _ = site
    # the site's pages: mkdocs's, and the view's listings and file pages (not its copies of the repository's .html files)
    pages = [p for p in out.rglob("*.html") if "/files/" not in p.as_posix() or p.name == "index.html" or p.with_suffix("").is_file()]
    checked, broken = 0, []
    for page in pages:
        text = page.read_text(encoding="utf-8")
        if "/files/" not in page.as_posix():     # the view's copies of the tests hold the names themselves
            assert "psmc-cosim.github.io" not in text and "github.com/psmc-cosim" not in text, page
        for link in re.findall(r'href="([^"#:]*files/[^"]*)"', text) + (
                re.findall(r'href="([^":]+)"', text) if "/files/" in page.as_posix() else []):
            target, _, anchor = link.partition("#")
            resolved = (page.parent / urllib.parse.unquote(target)).resolve()
            checked += 1
            if not resolved.is_file() or (anchor and f'id="{html_module.escape(urllib.parse.unquote(anchor))}"'
                                          not in resolved.read_text(encoding="utf-8", errors="replace")):
                broken.append((page.relative_to(out).as_posix(), link))
    assert checked > 1000 and not broken, broken[:10]
    header = (out / "guides" / "ndof.html").read_text(encoding="utf-8")
    assert re.search(r'<a href="\.\./files/index\.html" title="[^"]*" class="md-source">', header)
    # a binary file (no copy) is a row of its folder's listing
    png = (out / "files" / "docs" / "assets" / "index.html").read_text(encoding="utf-8")
    assert '<tr id="sine_tracking.png"><td>sine_tracking.png</td>' in png and "not copied" in png


def test_file_links_go_to_a_copy_a_listing_or_a_row():
    sys.path.insert(0, str(DOCS / "hooks"))
    import offline
    import source_view

    mentioned = {}
    linked = offline.link_repo_files("<p><code>examples/plants/arm2.toml</code> and <code>examples/plants</code>, "
                                     "<code>docs/assets/sine_tracking.png</code>, <code>no/such/file.txt</code>, "
                                     "<code>build/fmus</code></p>", "a/b.html", mentioned)
    assert linked == ('<p><a class="psmc-repo-file" href="../files/examples/plants/arm2.toml.html"><code>'
                      'examples/plants/arm2.toml</code></a> and <a class="psmc-repo-file" '
                      'href="../files/examples/plants/index.html"><code>examples/plants</code></a>, '
                      '<a class="psmc-repo-file" href="../files/docs/assets/index.html#sine_tracking.png"><code>'
                      'docs/assets/sine_tracking.png</code></a>, <code>no/such/file.txt</code>, <code>build/fmus</code></p>')
    assert mentioned == {"examples/plants/arm2.toml": False, "examples/plants": True, "docs/assets/sine_tracking.png": False}
    assert source_view.copied("pyproject.toml") and not source_view.copied("docs/assets/sine_tracking.png")   # binary
    assert not source_view.copied("examples/plants")
    assert not source_view.in_view("build/fmus/x.fmu") and not source_view.in_view(".git/config")
    assert source_view.in_view(".ci/run")


# ---------------------------------------------------------------- the API reference (docs/reference/api/)
API_AREAS = ("cosim", "plants", "robots", "analysis", "sweep", "tune", "report", "errors")
# Modules whose docstrings still hold a reST "::" marker (it shows on the page as "::"): to be emptied.
STRAY_MARKER_ALLOWED = set()
# Docstrings that write a bare <tag> outside a code span (the page swallows it as HTML): to be emptied.
BARE_TAG_ALLOWED = set()


def _api_hook():
    sys.path.insert(0, str(DOCS / "hooks"))
    import api

    return api


def test_api_pages_show_every_listed_name_in_the_table_and_below(site):
    """Each area page: a summary table with one row per name its ::: blocks list, then each name's
    entry (its anchor); a name without a docstring is listed too (scenarios.get, SCENARIOS)."""
    api = _api_hook()
    total = 0
    for area in API_AREAS:
        markdown = (DOCS / "reference" / "api" / f"{area}.md").read_text(encoding="utf-8")
        html = (site[0] / "reference" / "api" / f"{area}.html").read_text(encoding="utf-8")
        table = html.split("<table>", 1)[1].split("</table>", 1)[0]
        listed = [(module, name) for module, names in api.blocks(markdown) for name in names]
        assert len(listed) >= 2, area
        for module, name in listed:
            assert f'id="{module}.{name}"' in html, (area, module, name)
            assert f'href="#{module}.{name}"' in table, (area, module, name)
        assert table.count("<tr>") == len(listed) + 1, area     # the header and one row per name
        total += len(listed)
    assert total >= 150, total
    cosim = (site[0] / "reference" / "api" / "cosim.html").read_text(encoding="utf-8")
    for anchor in ("psmc_cosim.cosim.scenarios.get", "psmc_cosim.cosim.scenarios.SCENARIOS",
                   "psmc_cosim.cosim.scenarios.Scenario.system",
                   "psmc_cosim.cosim.scenarios.Scenario.name", "psmc_cosim.cosim.system.System.component"):
        # the last two: members of a listed class with no docstring of their own (show_if_no_docstring)
        assert f'id="{anchor}"' in cosim, anchor


def test_api_pages_have_types_sections_and_dataclass_fields(site):
    html = (site[0] / "reference" / "api" / "analysis.html").read_text(encoding="utf-8")
    for field in ("omega_n", "zeta", "hurwitz", "bound_e1", "reaching"):
        assert f'id="psmc_cosim.analysis.result.StabilityResult.{field}"' in html, field
    entry = re.split(r"<h[1-4] ", html.split('id="psmc_cosim.analysis.bounds.sampled_bound"', 1)[1], maxsplit=1)[0]
    assert "doc-signature" in entry and "float" in entry             # the signature on its own, with its types
    assert "Parameters:" in entry and "Returns:" in entry and "The sample time (s)." in entry
    assert entry.count("<tr") >= 5                                  # h, k, lam, W and the return value
    assert html.count("<math ") >= 4 and 'class="arithmatex"' not in html   # stability's (11) and its norms, typeset


def test_api_pages_typeset_every_formula_of_the_docstrings(site):
    """Each $...$ of a docstring became MathML: no arithmatex span left, and no $ in the text outside
    code and maths (a formula arithmatex did not see, e.g. with a space before its closing $).
    tests/test_api_docstrings.py checks that the docstrings write their maths as $...$."""
    for area in API_AREAS:
        html = (site[0] / "reference" / "api" / f"{area}.html").read_text(encoding="utf-8")
        body = html.split("<article", 1)[1].split("</article>", 1)[0]
        text = re.sub(r"<[^>]+>", "", re.sub(r"<pre\b.*?</pre>|<code\b.*?</code>|<math\b.*?</math>", "", body, flags=re.S))
        assert 'class="arithmatex"' not in body, area
        assert "$" not in text, (area, [text[max(0, m.start() - 80):m.start() + 80] for m in re.finditer(r"\$", text)][:3])
    analysis = (site[0] / "reference" / "api" / "analysis.html").read_text(encoding="utf-8")
    entry = analysis.split('id="psmc_cosim.analysis.result.StabilityResult.zeta"', 1)[1].split("<h4", 1)[0]
    assert "<math " in entry and "ζ" not in re.sub(r"<math\b.*?</math>", "", entry, flags=re.S), entry[:1500]


def test_api_pages_hide_the_internals(site):
    pages = "".join((site[0] / "reference" / "api" / f"{area}.html").read_text(encoding="utf-8") for area in API_AREAS)
    for internal in ("psmc_cosim.cosim.master.check_recording", "psmc_cosim.tune.execute.tell",
                     "psmc_cosim.tune.execute.row_of", "psmc_cosim.cosim.master._"):
        assert f'id="{internal}' not in pages, internal
    assert "check_recording" not in pages


def test_api_summary_takes_the_first_sentence_and_escapes_pipes_outside_code():
    api = _api_hook()
    assert api._first_sentence("Max |e1| of `|q - q_d|` here. More text.\n\nBody.") == \
        "Max \\|e1\\| of `|q - q_d|` here."
    assert api._first_sentence("One line\nwrapped (e.g. 2.5 s).") == "One line wrapped (e.g. 2.5 s)."
    text = "::: psmc_cosim.errors\n    options:\n      members: [PsmcError, check_number]\n\n::: psmc_cosim.figures\n"
    assert api.blocks(text) == [("psmc_cosim.errors", ["PsmcError", "check_number"]), ("psmc_cosim.figures", [])]


def test_api_docstrings_hold_no_rest_literal_markers():
    """A reST ``text::`` marker renders as "::" on the page; the docstrings write Markdown (a fenced
    block, or $$LaTeX$$ for an equation). STRAY_MARKER_ALLOWED lists the modules not converted yet."""
    import griffe

    api = _api_hook()
    package = griffe.load("psmc_cosim", search_paths=[str(ROOT)], resolve_aliases=False)
    modules = {module for area in API_AREAS
               for module, _ in api.blocks((DOCS / "reference" / "api" / f"{area}.md").read_text(encoding="utf-8"))}
    found, tags = set(), {}
    for path in modules:
        module = package[path.split(".", 1)[1]]
        objects = [module, *(m for n, m in module.members.items() if not m.is_alias and not n.startswith("_"))]
        objects += [m for o in list(objects) if o.is_class for n, m in o.members.items()
                    if not m.is_alias and not n.startswith("_")]
        if any(o.docstring and re.search(r"::\s*$", o.docstring.value, re.M) for o in objects):
            found.add(path)
        for o in objects:   # a bare <style> or <svg> in a docstring is raw HTML on the page: it swallows the rest
            text = re.sub(r"`+[^`]*`+", "", re.sub(r"```.*?```", "", o.docstring.value if o.docstring else "", flags=re.S))
            if re.search(r"</?[a-zA-Z][\w-]*>", text):
                tags[o.path] = re.findall(r"</?[a-zA-Z][\w-]*>", text)
    assert found <= STRAY_MARKER_ALLOWED, sorted(found - STRAY_MARKER_ALLOWED)
    assert STRAY_MARKER_ALLOWED <= found, f"converted, drop from the list: {sorted(STRAY_MARKER_ALLOWED - found)}"
    assert set(tags) <= BARE_TAG_ALLOWED, {k: v for k, v in tags.items() if k not in BARE_TAG_ALLOWED}


def test_guides_link_to_the_api(site):
    for guide, at_least in (("quickstart", 3), ("sweeps", 3), ("verdicts", 4), ("plant-spec", 2), ("urdf", 3),
                            ("tuning", 2), ("other-tools", 3), ("report", 2), ("claims", 2), ("ndof", 1)):
        html = (site[0] / "guides" / f"{guide}.html").read_text(encoding="utf-8")
        links = re.findall(r'href="\.\./reference/api/(\w+)\.html#(psmc_cosim[\w.]*)"', html)
        assert len(links) >= at_least, (guide, links)
        for page, anchor in links:      # each link lands on an entry of that page
            assert f'id="{anchor}"' in (site[0] / "reference" / "api" / f"{page}.html").read_text(encoding="utf-8"), anchor


COMPONENT_NAMES = {"Reference", "Plant", "PSMC", "SMC", "PID", "Monitor", "Envelope"}   # the FMUs, not the classes


def _unlinked_api_names(html, entries):
    """The code spans of a built page's article, outside links, headings and code blocks, that name an
    entry of the API pages: a dotted name whose tail is an entry (``spec.load``, ``psmc_cosim.x.y``), a
    call (``simulate(...)``), or a class's bare name (``System``; not an FMU's name, ``Envelope``)."""
    tails = {}
    for full in entries:
        parts = full.split(".")
        for i in range(1, len(parts)):
            tails.setdefault(".".join(parts[i:]), full)
    body = html.split("<article", 1)[1].split("</article>", 1)[0]
    body = re.sub(r"<a\b.*?</a>|<pre\b.*?</pre>|<h[1-6]\b.*?</h[1-6]>", " ", body, flags=re.S)
    found = []
    for code in re.findall(r"<code>(.*?)</code>", body, flags=re.S):
        m = re.fullmatch(r"(?:psmc_cosim\.)?([A-Za-z_][\w.]*)(\(.*\))?", html_module.unescape(re.sub(r"<[^>]+>", "", code)).strip())
        if not m or m.group(1) not in tails:
            continue
        name, call = m.group(1), m.group(2) is not None
        if call or "." in name or (name[0].isupper() and name not in COMPONENT_NAMES and not name.isupper()
                                   and tails[name].rsplit(".", 1)[-1] == name and "_" not in name):
            found.append(code)
    return found


def test_guides_link_every_api_name_they_write(site):
    """A guide, concepts page or hand-written reference page that names an API entry links to it."""
    api = _api_hook()
    entries = [f"{ident}.{m}" for page in sorted((DOCS / "reference" / "api").glob("*.md"))
               for ident, members in api.blocks(page.read_text(encoding="utf-8")) for m in members]
    assert _unlinked_api_names("<article><code>spec.load</code> <a href='#'><code>System</code></a> <code>System</code> "
                               "<code>Envelope</code> <code>simulate(x)</code> <code>load</code></article>",
                               ["psmc_cosim.sweep.spec.load", "psmc_cosim.cosim.system.System", "psmc_cosim.report.Envelope",
                                "psmc_cosim.cosim.master.simulate", "psmc_cosim.plants.load.load"]) == \
        ["spec.load", "System", "simulate(x)"]
    out = site[0]
    pages = [*(out / "guides").glob("*.html"), *(out / "concepts").glob("*.html"), out / "index.html", out / "gallery.html",
             out / "reference" / "layout.html", out / "reference" / "fmus.html"]
    found = {p.relative_to(out).as_posix(): names for p in pages
             if (names := _unlinked_api_names(p.read_text(encoding="utf-8"), entries))}
    assert not found, found


def test_claims_formulas_typeset_by_the_hook():
    sys.path.insert(0, str(DOCS / "hooks"))
    import maths

    text = maths.typeset_claims((DOCS / "measured" / "claims.md").read_text(encoding="utf-8").strip())
    rows = [line for line in text.splitlines()[2:] if line.startswith("|")]
    how = [re.split(r"(?<!\\)\|", row)[3] for row in rows]
    assert sum("$" in cell for cell in how) >= 10, how
    for cell in how:   # every formula closes (an even number of $) and holds no bare pipe
        assert cell.count("$") % 2 == 0 and "|" not in cell.replace("\\|", ""), cell
    assert maths.typeset_claims("| a | how it is measured |\n|---|---|\n| x | sup \\|s\\| |") == \
        "| a | how it is measured |\n|---|---|\n| x | $\\sup \\vert s\\vert$ |"


def test_citation_file_validates_against_the_schema():
    jsonschema = pytest.importorskip("jsonschema")
    import json

    import yaml

    schema = json.loads((ROOT / "tests" / "citation" / "schema-1.2.0.json").read_text(encoding="utf-8"))
    citation = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    jsonschema.validators.validator_for(schema)(schema).validate(citation)
    import tomllib

    assert citation["version"] == tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    paper = citation["preferred-citation"]
    assert paper["title"].startswith("Proxy-based Sliding Mode Stabilization")
    assert [a["family-names"] for a in paper["authors"]] == ["Ding", "Huang", "Hu", "Guan"]
    assert "doi" not in paper   # the paper's copy gives none: not invented
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({**citation, "cff-version": "9"}, schema)


def test_gallery_pareto_front_is_the_non_dominated_set():
    sys.path.insert(0, str(DOCS / "scripts"))
    import numpy as np
    from gallery import _front

    points = np.array([[1.0, 5.0], [2.0, 2.0], [3.0, 3.0], [5.0, 1.0], [2.0, 2.0], [1.0, 6.0]])
    # [3, 3] is beaten by [2, 2]; [1, 6] by [1, 5]; the two equal [2, 2] do not beat each other
    assert _front(points) == [0, 1, 3, 4]


def test_gallery_shows_each_figure_of_the_paper_from_the_report():
    """The report's figures of Figs. 2-9 get one picture each, named from the plot's title or its
    section, and the gallery shows every one of them (drawn, in docs/assets/gallery/)."""
    sys.path.insert(0, str(DOCS / "scripts"))
    from gallery import REPORT_FIGURES, figure_names

    figures = [(0, "Figs. 2-3: sinusoidal tracking", "Fig. 2: position"), (1, "Figs. 2-3: sinusoidal tracking", "Fig. 3: error"),
               (2, "Fig. 4: proxy vs plant", "k = 1e+06"), (3, "Robustness", "Fig. 9: not a section of the paper's"),
               (4, "Figs. 6-7: square wave", "square wave tracking")]
    assert figure_names(figures) == {0: "report_fig2.png", 1: "report_fig3.png", 2: "report_fig4.png", 4: "report_figs6-7.png"}
    gallery = (DOCS / "gallery.md").read_text(encoding="utf-8")
    for name in REPORT_FIGURES:
        assert f"](assets/gallery/{name})" in gallery and (DOCS / "assets" / "gallery" / name).stat().st_size > 10_000, name
