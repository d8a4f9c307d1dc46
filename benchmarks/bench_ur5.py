"""The UR5 end to end (issue 22), as a user runs it: PYTHONPATH=$PWD python benchmarks/bench_ur5.py

Imports example-robot-data's UR5 with every link's mass 20 % high in the controller's model
(``psmc plant import ... --model-set LINK.mass=1.2·m``) for h = 1e-3 s and 1e-4 s, then per step:
``psmc check --plant`` (its verdict line, exit code and wall time), ``psmc simulate sine`` over 4 s
(max |q - q_d| per joint over the whole run, max |u|), and at 1e-3 ``psmc report --plant`` (its
claims) and a small ``psmc tune`` of the surface gains. ``--export`` adds ``psmc export sine`` (all
five platforms: about 12 minutes) and runs its container FMU with fmpy. ``--parts proof`` is the
6-joint proof figure of issue 29 "Speed": the 1 ms import (``--proof-import sampled`` skips its proved
pass) then ``psmc check --plant --no-run --budget B`` for each ``--proof-budgets`` B, with the reaching
line's verdict, its bound on max_i W_i/k_i and the CPU seconds (``--proof-order 2``: on quadratic forms). Prints the tables; with
``--markdown DIR`` writes them as DIR/ur5.md, ur5_report.md (and ur5_tune.md) for the guide.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path[:0] = [str(Path(__file__).parent), str(Path(__file__).resolve().parents[1]),
                str(Path(__file__).resolve().parents[1] / "tests")]
from _markdown import Snippet, add_option, table  # noqa: E402
from bench_codegen import CHAINS  # noqa: E402

from psmc_cosim.cli import main as psmc  # noqa: E402
from psmc_cosim.cosim.results import read_result  # noqa: E402

MASSES = {"shoulder_link": 3.7, "upper_arm_link": 8.393, "forearm_link": 2.275, "wrist_1_link": 1.219,
          "wrist_2_link": 1.219, "wrist_3_link": 0.1879}
STEPS = (1e-3, 1e-4)
STOP = 4.0
TUNE = """plant = "{plant}"
controller = "PSMC"
step = 1e-3
trials = {trials}
sampler = "tpe"
seed = 1

[search]
"controller.c1" = {{low = 50.0, high = 2500.0, log = true}}
"controller.c2" = {{low = 10.0, high = 100.0, log = true}}

[scenarios.sine]
stop = 2.5
monitor = {{t0 = 2.0}}

[[objectives]]
scenario = "sine"
metric = "max_e1"
direction = "minimize"
"""


def timed(argv):
    """(exit code, stdout, seconds) of ``psmc ARGV``."""
    out, start = io.StringIO(), time.perf_counter()
    with contextlib.redirect_stdout(out):
        code = psmc([str(a) for a in argv])
    return code, out.getvalue(), time.perf_counter() - start


def import_ur5(folder, step):
    spec = folder / f"ur5_h{step:g}.toml"
    sets = [x for link, m in MASSES.items() for x in ("--model-set", f"{link}.mass={1.2 * m!r}")]
    code, _, seconds = timed(["plant", "import", CHAINS["UR5 (6)"], "--out", spec, *sets, "--step", f"{step:g}"])
    assert code == 0, f"psmc plant import exited {code}"
    return spec, seconds


def tracking(csv):
    frame = read_result(csv)
    e = [float(np.max(np.abs(frame[f"plant.q[{i}]"] - frame[f"reference.q_d[{i}]"]))) for i in range(1, 7)]
    u = [float(np.max(np.abs(frame[f"controller.u[{i}]"]))) for i in range(1, 7)]
    return e, u


def full_bandwidth_k1(folder, spec):
    """The 1 ms spec with σ = 1 and k = 1 (the gains the rule refuses there): ``[controller]``
    edited as a user would, the rest unchanged."""
    import tomllib

    from psmc_cosim.plants.load import load
    from psmc_cosim.design import spec_writer

    data = spec_writer.set_bandwidth(tomllib.loads(spec.read_text()), load(spec).dynamics.robot_model, 1.0)
    out = folder / "ur5_h0.001_sigma1_k1.toml"
    out.write_text(spec_writer.to_toml(data))
    return out


def loop_row(spec, step, label, t_import):
    code, text, t_check = timed(["check", "--plant", spec])
    verdict = text.strip().splitlines()[-1].split(":")[0]
    csv = spec.with_suffix(".csv")
    sim, _, t_sim = timed(["simulate", "sine", "--plant", spec, "--step", f"{step:g}", "--stop", STOP, "--out", csv])
    assert sim == 0, f"psmc simulate exited {sim}"
    e, u = tracking(csv)
    return [label, f"{verdict} (exit {code}, {t_check:.0f} s)", *(f"{x:.2g}" for x in e),
            f"{max(u):.3g} (joint {int(np.argmax(u)) + 1})", f"{t_import:.0f} / {t_sim:.0f} s"]


def loop_rows(folder):
    rows = []
    for step in STEPS:
        spec, t_import = import_ur5(folder, step)
        rows.append(loop_row(spec, step, f"{step:g}, the default gains", t_import))
    edited = full_bandwidth_k1(folder, folder / "ur5_h0.001.toml")
    rows.append(loop_row(edited, 1e-3, "0.001, σ = 1 and k = 1 (edited)", 0.0))
    return rows


def proof_rows(folder, budgets, sampled):
    """The reaching proof of the 1 ms import at each budget: [budget, verdict, the bound of max_i W_i/k_i, the
    estimate, boxes, CPU s of psmc check]."""
    import re

    spec = folder / "ur5_proof.toml"
    sets = [x for link, m in MASSES.items() for x in ("--model-set", f"{link}.mass={1.2 * m!r}")]
    code, _, _ = timed(["plant", "import", CHAINS["UR5 (6)"], "--out", spec, *sets, "--step", "1e-3",
                        *(["--sampled-k"] if sampled else [])])
    assert code == 0, f"psmc plant import exited {code}"
    rows = []
    for budget in budgets:
        start = time.process_time()
        _, text, _ = timed(["check", "--plant", spec, "--no-run", "--budget", budget])
        cpu = time.process_time() - start
        line = next(x for x in text.splitlines() if "reaching" in x and ("proved" in x.lower()))
        found = re.search(r"between ([-\d.e+]+) and ([-\d.e+]+)", line)
        bound = re.search(r"≤ ([-\d.e+]+) < 1", line)
        boxes = re.search(r"(\d+) boxes", line)
        status = "proved" if line.strip().startswith("proved") else "not proved"
        hi = bound.group(1) if bound else (found.group(2) if found else "?")
        estimate = re.search(r"\(estimate ([-\d.e+]+)", line)
        lo = found.group(1) if found else (estimate.group(1) if estimate else "?")
        rows.append([f"{budget:g}", status, hi, lo, boxes.group(1) if boxes else "-", f"{cpu:.0f}"])
    return rows


def report_rows(folder):
    from psmc_cosim.report import write_report

    start = time.perf_counter()
    _, claims = write_report(folder / "ur5_report.html", plant=str(folder / "ur5_h0.001.toml"), progress=False)
    seconds = time.perf_counter() - start
    return [[c.claim, c.verdict, c.number] for c in claims], seconds


def tune_row(folder, trials):
    spec = folder / "tune_ur5.toml"
    spec.write_text(TUNE.format(plant=(folder / "ur5_h0.001.toml").as_posix(), trials=trials))
    code, text, seconds = timed(["tune", spec, "--out", folder / "trials.parquet", "--no-progress", "--workers", "1"])
    assert code == 0, f"psmc tune exited {code}"
    import pandas as pd

    return [tune_summary(pd.read_parquet(folder / "trials.parquet"), seconds)]


def tune_summary(rows, seconds):
    """The tune table's row of the trials ``rows`` (a DataFrame, the study's parquet): the best feasible
    trial's c1, c2 and max |e1|; when no trial was feasible, a row that says so with the trials'
    reasons counted by their kind (the reason's text up to its second colon, e.g. "rejected:
    reaching") and the detail of the most common kind's shortest reason, cut at 200 characters."""
    from collections import Counter

    done = rows[rows["feasible"].astype(bool)] if "feasible" in rows else rows
    rejected = int((rows["reason"].astype(str).str.startswith("rejected")).sum()) if "reason" in rows else 0
    if done.empty:
        reasons = [str(r) for r in rows["reason"] if str(r)] if "reason" in rows else []
        kind_of = {r: ":".join(r.split(":")[:2]).strip() for r in reasons}
        kinds = Counter(kind_of[r] for r in reasons)
        why = "; ".join(f"{n} × {kind}" for kind, n in kinds.most_common(3)) or "no reason recorded"
        if reasons:
            first = min((r for r in reasons if kind_of[r] == kinds.most_common(1)[0][0]), key=len)
            detail = first[len(kind_of[first]) + 1:].strip()
            why += f"; the shortest: {detail[:200]}{'…' if len(detail) > 200 else ''}" if detail else ""
        return [len(rows), rejected, "-", "-", f"no trial was feasible ({why})", f"{seconds:.0f} s"]
    best = done.sort_values("sine.max_e1").iloc[0]
    return [len(rows), rejected, f"{best['controller.c1']:.4g}", f"{best['controller.c2']:.4g}",
            f"{best['sine.max_e1']:.3g}", f"{seconds:.0f} s"]


def export_rows(folder, platforms):
    """``psmc export sine`` of the 1 ms spec (binaries for ``platforms``), its container FMU run by
    fmpy and its SSP by libcosim (fixed step 1 ms): max |q - q_d| per joint and the wall time."""
    from fmpy import simulate_fmu
    from test_interop import run_libcosim

    spec = folder / "ur5_h0.001.toml"
    if not spec.exists():
        import_ur5(folder, 1e-3)
    code, _, seconds = timed(["export", "sine", "--plant", spec, "--step", "1e-3", "--stop", STOP,
                              "--out", folder / "export", "--platforms", platforms])
    assert code == 0, f"psmc export exited {code}"
    keys = [f"{side}[{i}]" for i in range(1, 7) for side in ("plant.q", "reference.q_d")]
    start = time.perf_counter()
    fmu = simulate_fmu(str(folder / "export" / "sine_container.fmu"), stop_time=STOP, step_size=1e-3)
    t_fmu, start = time.perf_counter() - start, time.perf_counter()
    ssp = run_libcosim(folder / "export" / "sine.ssp", STOP, 1_000_000, keys)
    t_ssp = time.perf_counter() - start
    rows = []
    for label, result, wall in (("container FMU (fmpy)", fmu, t_fmu), ("SSP (libcosim)", ssp, t_ssp)):
        e = [float(np.max(np.abs(np.asarray(result[f"plant.q[{i}]"]) - np.asarray(result[f"reference.q_d[{i}]"]))))
             for i in range(1, 7)]
        rows.append([label, *(f"{x:.2g}" for x in e), f"{wall:.1f} s"])
    return rows, seconds


LOOP = ["h [s], gains", "psmc check --plant", "joint 1", "2", "3", "4", "5", "6", "max |u| (N·m)", "import / simulate"]


EXPORT = ["run of the export", "joint 1", "2", "3", "4", "5", "6", "wall"]
PARTS = ("loop", "report", "tune", "export", "proof")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--parts", default="loop,report,tune", help=f"comma list of {', '.join(PARTS)} "
                        "(default loop,report,tune; report, tune and export use the 1 ms spec)")
    parser.add_argument("--trials", type=int, default=8, help="tune trials (default 8)")
    parser.add_argument("--platforms", default="x86_64-linux", help="export: the binaries (default x86_64-linux)")
    parser.add_argument("--proof-budgets", default="60,300", help="proof: psmc check --budget values (default 60,300)")
    parser.add_argument("--proof-order", type=int, choices=(1, 2), default=1,
                        help="proof: the order of the reaching forms (robot_enclosures.ORDER; default 1, affine)")
    parser.add_argument("--proof-import", choices=("default", "sampled"), default="default",
                        help="proof: the import's k from its proved pass (default) or --sampled-k")
    add_option(parser)
    args = parser.parse_args(argv)
    parts = args.parts.split(",")
    snippet, out = Snippet.start(), args.markdown
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        if "loop" in parts:
            loop = loop_rows(folder)
            print(table(LOOP, loop))
            if out:
                snippet.write(out / "ur5.md", LOOP, loop, note="max |q - q_d| in rad over the whole 4 s sine")
        elif any(p in parts for p in ("report", "tune")):
            import_ur5(folder, 1e-3)
        if "report" in parts:
            claims, t_report = report_rows(folder)
            print(table(["claim", "verdict", "measured"], claims), f"\n(psmc report --plant: {t_report:.0f} s)")
            if out:
                snippet.write(out / "ur5_report.md", ["claim", "verdict", "measured"], claims,
                              note=f"psmc report --plant of the 1e-3 spec, {t_report:.0f} s")
        if "tune" in parts:
            header = ["trials", "rejected", "best c1", "best c2", "max |e1| after 2 s [rad]", "wall"]
            tune = tune_row(folder, args.trials)
            print(table(header, tune))
            if out:
                snippet.write(out / "ur5_tune.md", header, tune, note=f"{args.trials} trials of c1 and c2 (every joint)")
        if "proof" in parts:
            header = ["--budget [s]", "reaching", "bound of max W_i/k_i", "estimate", "boxes", "CPU [s]"]
            budgets = [float(b) for b in args.proof_budgets.split(",")]
            from psmc_cosim.verdicts import robot_enclosures
            robot_enclosures.ORDER = args.proof_order
            print(table(header, proof_rows(folder, budgets, args.proof_import == "sampled")))
        if "export" in parts:
            export, seconds = export_rows(folder, args.platforms)
            print(table(EXPORT, export), f"\n(psmc export: {seconds:.0f} s)")
            if out:
                snippet.write(out / "ur5_export.md", EXPORT, export,
                              note=f"max |q - q_d| in rad over 4 s; psmc export --platforms {args.platforms}: {seconds:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
