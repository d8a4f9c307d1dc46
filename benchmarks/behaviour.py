"""Capture what the commands write, to compare a refactoring bit for bit: ``python benchmarks/behaviour.py OUT``.

Runs ``psmc simulate`` of every built-in scenario and of every shipped spec (FMI 3 and 2), ``psmc check``
of the paper's surface and of every shipped spec (text and ``--json``), the quick report, and short
sweeps and tunes of the examples, writing each result into the folder OUT. Two such folders are then
compared with ``python benchmarks/behaviour.py --compare A B``: files byte for byte, Parquet row by row
(time-like columns excepted), report tables cell by cell (benchmarks/compare_reports.py).
"""
import argparse
import pathlib
import subprocess
import sys

import pandas as pd

ROOT = pathlib.Path(__file__).resolve().parents[1]
SPECS = ["arm2", "arm3", "duffing", "maglev", "underwater"]
SCENARIOS = ["sine", "square", "gap", "sensor_noise", "actuator_loss", "contact"]
# Columns that measure the machine, not the loop.
VOLATILE = ("wall", "seconds", "elapsed", "started", "finished", "datetime", "duration", "worker", "host", "step_us")


def jobs(out):
    """(name, argv) of every command whose output is captured."""
    for sc in SCENARIOS:
        yield f"sim_{sc}", ["simulate", sc, "--step", "1e-5", "--stop", "0.05", "--out", str(out / f"sim_{sc}.csv")]
    yield "sim_sine_fmi2", ["simulate", "sine", "--step", "1e-5", "--stop", "0.05", "--fmi", "2", "--out", str(out / "sim_sine_fmi2.csv")]
    yield "sim_sine_container", ["simulate", "sine", "--step", "1e-5", "--stop", "0.05", "--engine", "container",
                                 "--out", str(out / "sim_sine_container.csv")]
    yield "check", ["check", "--c1", "1e4", "--c2", "10"]
    for spec in SPECS:
        path = f"examples/plants/{spec}.toml"
        yield f"sim_{spec}", ["simulate", "sine", "--step", "1e-4", "--stop", "0.2", "--plant", path, "--out", str(out / f"sim_{spec}.csv")]
        yield f"sim_{spec}_fmi2", ["simulate", "sine", "--step", "1e-4", "--stop", "0.1", "--fmi", "2", "--plant", path,
                                   "--out", str(out / f"sim_{spec}_fmi2.csv")]
        yield f"check_{spec}", ["check", "--plant", path]
        yield f"check_{spec}_json", ["check", "--plant", path, "--json"]
        yield f"check_{spec}_norun", ["check", "--plant", path, "--no-run"]
    yield "report_quick", ["report", "--quick", "--no-progress", "--out", str(out / "report_quick.html")]
    for name in ("sweep", "sweep_arm2"):
        yield name, ["sweep", f"examples/{name}.toml", "--out", str(out / f"{name}.parquet"), "--no-progress", "--workers", "2"]
    for name in ("tune", "tune_arm2", "tune_maglev"):
        yield name, ["tune", f"examples/{name}.toml", "--out", str(out / f"{name}.parquet"), "--trials", "4",
                     "--no-progress", "--workers", "2"]


def capture(out, only):
    out.mkdir(parents=True, exist_ok=True)
    for name, argv in jobs(out):
        if only and not any(name.startswith(o) for o in only):
            continue
        run = subprocess.run([sys.executable, "-m", "psmc_cosim.cli", *argv], cwd=ROOT, capture_output=True, text=True)
        text = f"$ psmc {' '.join(argv)}\nexit {run.returncode}\n{run.stdout}"
        (out / f"{name}.out").write_text(text.replace(str(out), "OUT"))
        print(f"{name}: exit {run.returncode}", flush=True)


def same_parquet(a, b):
    """Row for row, in the order of the ``run`` (or ``trial``) column: the workers finish in any order."""
    da, db = pd.read_parquet(a), pd.read_parquet(b)
    keep = [c for c in da.columns if not any(v in c.lower() for v in VOLATILE)]
    if list(da.columns) != list(db.columns):
        return False
    key = next((c for c in ("run", "trial", "number") if c in keep), None)
    if key is not None:
        da, db = da.sort_values(key, kind="stable"), db.sort_values(key, kind="stable")
    return da[keep].reset_index(drop=True).equals(db[keep].reset_index(drop=True))


def compare(a, b):
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import compare_reports

    bad = 0
    for fa in sorted(a.iterdir()):
        fb = b / fa.name
        if not fb.exists():
            print(f"missing in {b}: {fa.name}")
            bad += 1
            continue
        if fa.suffix == ".parquet":
            ok = same_parquet(fa, fb)
        elif fa.suffix == ".html":
            ok = compare_reports.main(str(fa), str(fb)) == 0
        elif fa.name.startswith(("report_quick", "sweep", "tune")) and fa.suffix in (".out", ".study"):
            ok = True  # their stdout and Optuna journal hold timings; their Parquet rows are compared
        else:
            ok = fa.read_bytes() == fb.read_bytes()
        print(f"{'same' if ok else 'DIFFERS'}: {fa.name}")
        bad += not ok
    print(f"{bad} differ")
    return 1 if bad else 0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=pathlib.Path, nargs="+")
    parser.add_argument("--compare", action="store_true", help="compare two captured folders")
    parser.add_argument("--only", action="append", default=[], help="capture only the jobs whose name starts so")
    args = parser.parse_args()
    if args.compare:
        return compare(*args.out[:2])
    capture(args.out[0].resolve(), args.only)
    return 0


if __name__ == "__main__":
    sys.exit(main())
