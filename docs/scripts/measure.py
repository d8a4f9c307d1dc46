"""Write the measured numbers the guides include (docs/measured/), from the commands that measure them.

    python docs/scripts/measure.py check     # docs/measured/check.txt: `psmc check --c1 1e4 --c2 10`
    python docs/scripts/measure.py check --plant examples/plants/arm2.toml   # check_arm2.txt
    python docs/scripts/measure.py verdicts  # verdicts_*.md: a proved, a failing and a not proved `psmc check`
    python docs/scripts/measure.py robot-verdict  # verdicts_robot.md: a URDF arm's default import, proved
    python docs/scripts/measure.py premises  # premises.md: `psmc check --plant` of the three scalar specs
    python docs/scripts/measure.py claims    # docs/measured/claims.md: the claims table of `psmc report`
    python docs/scripts/measure.py claims --quick --plant examples/plants/arm2.toml   # claims_arm2.md
    python docs/scripts/measure.py report    # report.md: wall, CPU, memory and size of `psmc report` (--quick too)
    python docs/scripts/measure.py sweep     # sweep.md: the wall time of the shipped sweep
    python docs/scripts/measure.py tune-maglev   # tune_maglev.md: 30 trials of examples/tune_maglev.toml
    python docs/scripts/measure.py model-exchange   # model_exchange.md: the CVode errors the ME tests print
    python docs/scripts/measure.py fuzz --runs 20000   # fuzz.md: the fuzzer's summary line, every target
    python docs/scripts/measure.py claims --quick --out /tmp/claims.md   # the --quick report's table

The guides include these files (pymdownx.snippets), so a number on the site is the file a
command wrote, not a copy. Each Markdown file ends with the line naming the command, the date and
the machine's load (benchmarks/_markdown.py, shared with the benchmarks' --markdown option).
tests/test_docs.py reruns `check` and compares it with the committed file.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))
from _markdown import Snippet, cell  # noqa: E402

MEASURED = ROOT / "docs" / "measured"
CHECK_ARGS = ["check", "--c1", "1e4", "--c2", "10"]
PREMISE_SPECS = ("underwater", "maglev", "duffing")
PREMISE_COLUMNS = (("range_q", "q"), ("range_qd", "q̇"), ("range_u", "u"), ("sampled_bound", "sup|s| vs B"),
                   ("no_divergence", "diverged"))


def _psmc(args):
    """(exit code, stdout) of ``psmc ARGS`` in this process."""
    from psmc_cosim.cli import main

    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        code = main(args)
    return code, text.getvalue()


def _me(args):
    """This script's own command line for the snippet's line."""
    return " ".join(["python docs/scripts/measure.py", *args])


def check(out, plant=None):
    args = CHECK_ARGS if plant is None else ["check", "--plant", plant]
    code, text = _psmc(args)
    out.write_text(f"$ psmc {' '.join(args)}\n{text.rstrip()}\n(exit {code})\n")
    return out


# The verdicts guide's three examples: (file, psmc arguments, the follow-up command's arguments from
# the first's output, or None). The failing one is followed by `psmc check --at POINT` at the point its
# verdict prints, the one not proved by the same command with a k above its upper bound. Quick (--no-run: no
# FMU built, seconds each).
UNDERWATER = ["check", "--plant", "examples/plants/underwater.toml"]
VERDICT_CASES = (
    ("verdicts_proved.md", ["check", "--plant", "examples/plants/arm2.toml", "--no-run"], None),
    ("verdicts_fails.md", [*UNDERWATER, "--k", "1", "--no-run"],
     lambda text: [*UNDERWATER, "--k", "1", "--at", at_point(text)]),
    ("verdicts_not_proved.md", [*UNDERWATER, "--k", "42.52", "--no-run"],
     lambda text: [*UNDERWATER, "--k", "42.55", "--no-run"]),
)
FAILS_AT = re.compile(r"fails at (.*?): ")


def verdict_lines(text):
    """The plant's conditions of a `psmc check --plant` output (its "plant SPEC:" block) and its last
    line, the overall verdict; the surface's lines and the premises' block left out. Any other
    output (`--at`'s) as it is."""
    lines = text.rstrip().splitlines()
    start = next((i for i, line in enumerate(lines) if line.startswith("plant ")), None)
    if start is None:
        return lines
    end = next((i for i in range(start + 1, len(lines)) if not lines[i].startswith("  ")), len(lines))
    return lines[start:end] + ([lines[-1]] if end < len(lines) else [])


def at_point(text):
    """The POINT of the first "fails at q = …, qd = …, t = …, u = …" of ``text`` as `--at` takes it
    (``q=…,qd=…,u=…,t=…``, tuples as comma lists)."""
    found = FAILS_AT.search(text)
    if not found:
        raise SystemExit(f"measure: no 'fails at' verdict in:\n{text[-2000:]}")
    pairs = dict(re.findall(r"(\w+) = (\([^)]*\)|[^,\s]+)", found[1]))
    return ",".join(f"{key}={pairs[key].strip('()').replace(' ', '')}" for key in ("q", "qd", "u", "t") if key in pairs)


def verdicts(folder):
    """docs/measured/verdicts_*.md: each case's commands, their conditions and verdict as printed, their exit codes."""
    written = []
    for name, args, follow in VERDICT_CASES:
        snippet, block, commands = Snippet.start(), [], []
        while args:
            code, text = _psmc(args)
            block += ([""] if block else []) + [f"$ psmc {' '.join(args)}", *verdict_lines(text), f"(exit {code})"]
            commands.append(f"psmc {' '.join(args)}")
            args, follow = (follow(text) if follow else None), None
        body = "```text\n" + "\n".join(block) + "\n```\n\n"
        body += "The surface's lines (`coordinate q[i]: ...`) and the premises' block are left out.\n\n"
        out = folder / name
        out.write_text(body + snippet.line(" && ".join(commands), via=_me(["verdicts"])) + "\n", encoding="utf-8")
        written.append(out)
    return ", ".join(str(p) for p in written)


def robot_verdict(folder):
    """docs/measured/verdicts_robot.md: `psmc plant import` of tests/robots/arm3.urdf with its defaults (k
    proved on the tube within the default budget), then `psmc check --plant` of that spec (--no-run)."""
    snippet = Snippet.start()
    with tempfile.TemporaryDirectory(prefix="psmc-measure-") as tmp:
        spec = Path(tmp) / "arm3.toml"
        steps = (["plant", "import", "tests/robots/arm3.urdf", "--out", str(spec), "--step", "1e-3"],
                 ["check", "--plant", str(spec), "--no-run"])
        block = []
        for args in steps:
            code, text = _psmc(args)
            shown = [line.replace(str(spec), "arm3.toml").replace(tmp, ".") for line in verdict_lines(text)]
            block += ([""] if block else []) + [f"$ psmc {' '.join(args).replace(str(spec), 'arm3.toml')}", *shown, f"(exit {code})"]
        header = [line for line in spec.read_text(encoding="utf-8").splitlines() if line.startswith("# k ")]
    body = "```text\n" + "\n".join(block) + "\n```\n\n"
    body += f"The spec's header says how k was set: `{header[0] if header else '(no k line)'}`.\n\n"
    out = folder / "verdicts_robot.md"
    commands = "psmc plant import tests/robots/arm3.urdf --out arm3.toml --step 1e-3 && psmc check --plant arm3.toml --no-run"
    out.write_text(body + snippet.line(commands, via=_me(["robot-verdict"])) + "\n", encoding="utf-8")
    return str(out)


def premises(out):
    """`psmc check --c1 1e4 --c2 10 --plant SPEC --json` of each scalar spec: the sign condition, each
    premise's verdict and detail, the exit code and the wall time, one row a spec."""
    snippet, rows = Snippet.start(), []
    for name in PREMISE_SPECS:
        t0 = time.perf_counter()
        code, text = _psmc([*CHECK_ARGS, "--plant", f"examples/plants/{name}.toml", "--json"])
        wall = time.perf_counter() - t0
        found = json.loads(text)
        sign = next(c for c in found["plant_conditions"] if c["key"] == "sign")
        by_key = {p["key"]: p for p in found["premises"]}
        cells = [f"{'holds' if by_key[k]['holds'] else 'FAILS'}: {by_key[k]['detail']}" for k, _ in PREMISE_COLUMNS]
        rows.append([name, sign["detail"], *cells, code, f"{wall:.1f} s"])
    header = ["spec", "b/b̂", *(label for _, label in PREMISE_COLUMNS), "exit", "wall"]
    return snippet.write(out, header, rows, command="psmc check --c1 1e4 --c2 10 --plant examples/plants/NAME.toml --json",
                         via=_me(["premises"]), note="T = 10 s, h = 1e-5 s")


def claims(out, quick, plant=None):
    from psmc_cosim.report import write_report

    snippet = Snippet.start()
    with tempfile.TemporaryDirectory() as tmp:
        _, rows = write_report(Path(tmp) / "validation.html", quick=quick, progress=False, plant=plant)
    table = [[c.claim, c.where, c.how, c.number, c.verdict] for c in rows]
    flags = (["--quick"] if quick else []) + (["--plant", plant] if plant else [])
    return snippet.write(out, ["claim", "where", "how it is measured", "measured", "verdict"], table,
                         command=f"psmc report{''.join(' ' + f for f in flags)}", via=_me(["claims", *flags]))


def _env():
    """This process's environment with the checkout first on PYTHONPATH (for `python -m psmc_cosim.cli`)."""
    return dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, (str(ROOT), os.environ.get("PYTHONPATH")))))


def report(out):
    """Wall time, CPU time, peak RSS (/usr/bin/time) and file size of `psmc report` and of `psmc report --quick`."""
    snippet, rows = Snippet.start(), []
    with tempfile.TemporaryDirectory() as tmp:
        for flags in ([], ["--quick"]):
            html = Path(tmp) / f"report{'_quick' if flags else ''}.html"
            args = ["report", "--no-progress", *flags, "--out", html.name]
            done = subprocess.run(["/usr/bin/time", "-f", "%e %U %S %M", sys.executable, "-m", "psmc_cosim.cli", *args],
                                  cwd=tmp, env=_env(), capture_output=True, text=True)
            wall, user, system, rss = done.stderr.strip().splitlines()[-1].split()
            rows.append([f"`psmc {' '.join(args)}`", f"{float(wall):.1f} s", f"{float(user) + float(system):.1f} s",
                         f"{int(rss) / 1024:.0f} MiB", f"{html.stat().st_size / 1e6:.2f} MB", done.returncode])
    return snippet.write(out, ["command", "wall", "CPU (user + system)", "peak RSS", "file size", "exit"], rows,
                         command=_me(["report"]), note="/usr/bin/time, one run each, the FMUs built before")


def sweep(out):
    """The wall time of the shipped sweep with its HTML page (the local cluster's start included) and
    the estimate `psmc sweep` prints before it starts."""
    snippet = Snippet.start()
    args = ["sweep", "examples/sweep.toml", "--out", "sweep.parquet", "--html", "sweep.html", "--no-progress"]
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "examples").symlink_to(ROOT / "examples")
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "psmc_cosim.cli", *args], cwd=tmp, env=_env(), capture_output=True,
                              text=True)
        wall = time.perf_counter() - t0
        import pandas as pd

        rows = len(pd.read_parquet(Path(tmp) / "sweep.parquet")) if done.returncode == 0 else 0
    estimate = next((line for line in done.stderr.splitlines() if re.match(r"psmc sweep: \d+ runs", line)), "")
    table = [[f"`psmc {' '.join(args)}`", rows, f"{wall:.1f} s", done.returncode]]
    return snippet.write(out, ["command", "rows", "wall (cluster start and HTML included)", "exit"], table,
                         command=_me(["sweep"]), extra=f"Its estimate on stderr: `{cell(estimate)}`")


def tune_maglev(out):
    """`psmc tune examples/tune_maglev.toml --trials 30 --workers 2 --json`: the counts and the best trial."""
    snippet = Snippet.start()
    args = ["tune", "examples/tune_maglev.toml", "--out", "m.parquet", "--trials", "30", "--workers", "2", "--json",
            "--no-progress"]
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "examples").symlink_to(ROOT / "examples")
        done = subprocess.run([sys.executable, "-m", "psmc_cosim.cli", *args], cwd=tmp, env=_env(), capture_output=True,
                              text=True)
    if done.returncode:
        raise SystemExit(f"measure: psmc {' '.join(args)} exited {done.returncode}: {done.stderr[-2000:]}")
    found = json.loads(done.stdout.strip().splitlines()[-1])
    best = found["best"] or {}
    metrics = (best.get("metrics") or {}).get("sine", {})
    row = [found["trials"], found["feasible"], found["rejected"], found["failed"], best.get("trial", "none"),
           ", ".join(f"{k} = {v:.4g}" for k, v in (best.get("params") or {}).items()),
           ", ".join(f"{k} = {metrics[k]:.3g}" for k in ("max_error", "peak_u") if metrics.get(k) is not None)]
    header = ["trials", "feasible", "rejected (analytic conditions)", "failed", "best trial", "its gains",
              "its sine metrics (max_error in m, peak_u in A²)"]
    return snippet.write(out, header, [row], command=f"psmc {' '.join(args[:-1])}",
                         via=_me(["tune-maglev"]))


ME_LINES = {  # what tests/test_model_exchange.py prints (-s): label, pattern, the test's bound (relative)
    "fmpy CVode (rtol 1e-12) driven by the recorded u vs co-simulation q, FMI {0}":
        (r"FMI (\d): max \|q_ME - q_CS\| = (\S+), max \|q\| = (\S+)", 1e-6),
    "master CVode (rtol 1e-12) vs co-simulation, sine, h = 1e-4, 0.05 s":
        (r"master CVode: ()max \|dq\| = (\S+), max \|q\| = (\S+)", 1e-4),
}


def model_exchange(out):
    """The CVode errors tests/test_model_exchange.py prints, one row a printed line."""
    snippet = Snippet.start()
    command = [sys.executable, "-m", "pytest", "-q", "-s", "-p", "no:cacheprovider", "tests/test_model_exchange.py",
               "-k", "cvode"]
    done = subprocess.run(command, cwd=ROOT, env=_env(), capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f"measure: the Model Exchange tests failed:\n{done.stdout[-3000:]}")
    rows = []
    for label, (pattern, bound) in ME_LINES.items():
        for version, error, scale in re.findall(pattern, done.stdout):
            rows.append([label.format(version), error, scale, f"{float(error) / float(scale):.2g}", f"{bound:g}"])
    return snippet.write(out, ["check", "max abs error of q", "max abs q", "relative", "the test's bound"], rows,
                         command="pytest -q -s tests/test_model_exchange.py -k cvode",
                         via=_me(["model-exchange"]))


def fuzz(out, runs):
    """`tests/fuzz/run.sh RUNS`: its last line `fuzz: T targets, E executions, C crashes`, and its wall time."""
    snippet, t0 = Snippet.start(), time.perf_counter()
    done = subprocess.run(["bash", "tests/fuzz/run.sh", str(runs)], cwd=ROOT, env=_env(), capture_output=True, text=True)
    wall = time.perf_counter() - t0
    found = re.findall(r"fuzz: (\d+) targets, (\d+) executions, (\d+) crashes", done.stdout + done.stderr)
    if not found:
        raise SystemExit(f"measure: tests/fuzz/run.sh {runs} printed no summary (exit {done.returncode}):\n"
                         f"{(done.stdout + done.stderr)[-3000:]}")
    targets, executions, crashes = found[-1]
    row = [f"`tests/fuzz/run.sh {runs}`", targets, executions, crashes, done.returncode, f"{wall:.0f} s"]
    return snippet.write(out, ["command", "targets", "executions", "crashes", "exit", "wall (build included)"], [row],
                         command=_me(["fuzz", "--runs", str(runs)]))


def default_out(what, plant):
    name = {"check": "check.txt", "claims": "claims.md"}.get(what, f"{what.replace('-', '_')}.md")
    if plant:
        stem, _, suffix = name.partition(".")
        name = f"{stem}_{Path(plant).stem}.{suffix}"
    return MEASURED / name


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("what", choices=("check", "verdicts", "robot-verdict", "premises", "claims", "report", "sweep", "tune-maglev",
                                         "model-exchange", "fuzz"))
    parser.add_argument("--quick", action="store_true", help="claims: the --quick report (short runs)")
    parser.add_argument("--plant", metavar="SPEC", help="check, claims: of this plant spec (psmc ... --plant SPEC)")
    parser.add_argument("--runs", type=int, default=2000, help="fuzz: executions per target (default 2000)")
    parser.add_argument("--out", type=Path, help="default: docs/measured/WHAT.txt or .md (_SPEC with --plant); "
                                                 "verdicts: the folder of its three files")
    args = parser.parse_args(argv)
    if args.plant and args.what not in ("check", "claims"):
        parser.error("--plant applies to check and claims only")
    out = args.out or default_out(args.what, args.plant)
    out.parent.mkdir(parents=True, exist_ok=True)
    run = {"check": lambda: check(out, args.plant), "verdicts": lambda: verdicts(args.out or MEASURED),
           "robot-verdict": lambda: robot_verdict(args.out or MEASURED),
           "premises": lambda: premises(out),
           "claims": lambda: claims(out, args.quick, args.plant), "report": lambda: report(out), "sweep": lambda: sweep(out),
           "tune-maglev": lambda: tune_maglev(out), "model-exchange": lambda: model_exchange(out),
           "fuzz": lambda: fuzz(out, args.runs)}
    print(f"measure: wrote {run[args.what]()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
