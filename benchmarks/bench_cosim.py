"""Cost of one communication step of the sine scenario (h = 1e-5 s, default parameters),
measured side by side in one run:

* ``C floor, FMI 3`` / ``FMI 2`` (``floor_us``, ``floor_fmi2_us``): benchmarks/floor.c, a C
  master making the same FMI calls per step as psmc_cosim.cosim.master's Gauss-Seidel loop on
  the same FMU binaries. The time of its stepping loop only, divided by the step count:
  what the FMUs themselves cost, the lower bound for any master.
* ``Python master, FMI 3`` / ``FMI 2`` (``python_master_fmi3_us``, ``python_master_fmi2_us``):
  psmc_cosim.cosim.master.simulate through fmpy, record_every=1. Wall time of simulate() for N
  steps minus that for 1 step, divided by N - 1: everything that grows with N (the FMI
  calls via ctypes, the recording, building the DataFrame), without the fixed cost of
  extracting and instantiating the FMUs.
* ``Python master, FMI 3, every 10th`` (``python_master_fmi3_every10_us``): the same with
  record_every=10, to show what recording costs.
* ``container`` (``container_us`` FMI 2, ``container_fmi3_us`` FMI 3): the same FMUs
  inside fmpy's container FMU (psmc_cosim.cosim.container, Gauss-Seidel connection order,
  internal step h) run by fmpy.simulate_fmu with an output interval of 100 h; the same
  subtraction (against a 100-step run).
* ``sweep run`` (``sweep_us``): one run of psmc sweep (psmc_cosim.sweep.runner.run): the
  loop and the Monitor FMU in one FMI 2 container FMU, stepped in chunks of 5000 steps, the
  Monitor's metrics read at the end; the row's own step_us (stepping and metrics, without
  extracting and instantiating the container).
* ``... gcc-built`` (``floor_gcc_us``, ``container_gcc_us``): the C floor (FMI 3) and the FMI 2
  container on FMUs whose binaries the system compiler (``--compiler system``: $CC, cc, gcc
  or clang) built, beside the same paths on the default zig-built ones; ``zig_vs_gcc_*`` are
  the ratios zig / gcc (the target: within 5 %). Skipped when there is no system compiler.
* ``plain-Python oracle`` (``numpy_us``): tests/oracle.py, the same closed loop in plain
  Python (numpy arrays for the output), no FMU; same subtraction.
* ``report_s``: wall time of ``psmc report`` (``psmc report --quick`` with --quick), one run.
* ``sweep_runs_per_s_1`` / ``_2``: runs per second of a sweep of SWEEP_RUNS runs of the sine
  (SWEEP_STOP s each) on a local Dask cluster of 1 and of 2 worker processes, started before
  the clock starts (median of R); ``sweep_speedup`` is their ratio. --no-sweep skips them.

Every number is in µs per communication step, the median of R runs; the ratio column is
relative to the FMI 3 C floor. The floor's final plant q (t = N h) must equal the Python
master's to 1e-12 relative, for both FMI versions (and the gcc-built floor's the zig-built
one's), or the script exits with status 1. The FMUs are built for this machine's platform by
zig (the default), the floor host too.

    python benchmarks/bench_cosim.py [--steps N] [--repeat R] [--quick] [--json] [--no-report] [--no-sweep]

--quick: N = 20000, R = 1. --no-report skips the report timing. --json prints one JSON
object instead of the table.
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from psmc_cosim.cosim import scenarios
from fmpy import simulate_fmu

from psmc_cosim.building.build import build_all
from psmc_cosim.building.toolchain import compile_program, native_platform, system_compiler
from psmc_cosim.cosim.container import build_container
from psmc_cosim.cosim.master import simulate

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
import oracle  # noqa: E402
from _markdown import Snippet, add_option  # noqa: E402

H = 1e-5
MODELS = ("Reference", "PSMC", "Plant")
Q_TOLERANCE = 1e-12
FLOOR_KEY = {3: "floor_us", 2: "floor_fmi2_us"}


def _extract(fmu_dir, xdir, versions=(2, 3)):
    for v in versions:
        for name in MODELS:
            with zipfile.ZipFile(fmu_dir / f"fmi{v}" / f"{name}.fmu") as zf:
                zf.extractall(xdir / f"fmi{v}" / name)


def prepare(tmp):
    """Build and extract the FMUs (zig; and with the system compiler when there is one),
    compile floor.c; returns (floor executable, FMU dir, extracted dir, gcc FMU dir or None,
    gcc extracted dir or None)."""
    native = (native_platform(),)
    fmu_dir, xdir = tmp / "fmus", tmp / "extracted"
    build_all(fmu_dir, names=MODELS, platforms=native)
    _extract(fmu_dir, xdir)
    gcc_dir = gcc_xdir = None
    if system_compiler():
        gcc_dir, gcc_xdir = tmp / "fmus-gcc", tmp / "extracted-gcc"
        build_all(gcc_dir, names=MODELS, platforms=native, compiler="system")
        _extract(gcc_dir, gcc_xdir)
    exe = compile_program([HERE / "floor.c"], tmp / "floor", native[0])
    return exe, fmu_dir, xdir, gcc_dir, gcc_xdir


def run_floor(exe, xdir, version, n):
    proc = subprocess.run([str(exe), str(version), str(xdir / f"fmi{version}"), str(n)],
                          capture_output=True, text=True)
    if proc.returncode:
        sys.exit(f"floor (FMI {version}) failed:\n{proc.stderr}")
    out = dict(line.split(None, 1) for line in proc.stdout.splitlines())
    return float(out["us_per_step"]), float(out["q"])


def stepping_time(run, n, n0=1):
    """µs per step of run(n) with the fixed cost (run(n0)) subtracted, and run(n)'s final q."""
    t0 = time.perf_counter()
    run(n0)
    t1 = time.perf_counter()
    q = run(n)
    t2 = time.perf_counter()
    return ((t2 - t1) - (t1 - t0)) / (n - n0) * 1e6, q


def master_run(system, version, fmu_dir, record_every=1):
    return lambda n: simulate(system, n * H, H, fmi_version=version, fmu_dir=fmu_dir,
                              record_every=record_every)["plant.q"].iloc[-1]


CONTAINER_OUTPUT_STEPS = 100


def container_run(path):
    def run(n):
        res = simulate_fmu(str(path), stop_time=n * H, step_size=CONTAINER_OUTPUT_STEPS * H,
                           output_interval=CONTAINER_OUTPUT_STEPS * H)
        return float(res["plant.q"][-1])
    return run


def report_time(quick):
    cmd = ["psmc", "report", "--no-progress", "--out", str(Path(tempfile.gettempdir()) / "bench_report.html")]
    t0 = time.perf_counter()
    subprocess.run(cmd + (["--quick"] if quick else []), check=True, capture_output=True)
    return time.perf_counter() - t0


def sweep_run(system, fmu_dir):
    from psmc_cosim.sweep import runner, spec
    from psmc_cosim.cosim.system import with_monitor

    def run(n):
        k = {"controller.k": system.get("controller.k")}
        metrics = spec.METRIC_GROUPS["tracking"]  # the default metrics of a sweep
        sweep = spec.Sweep(Path("bench"), with_monitor(system, groups=()), n * H, H, metrics, tuple(k), runs=[k])
        row = runner.run(runner.build_loop(sweep, sweep.step, fmu_dir), 0, k)
        return row["step_us"], row["max_e1"]
    return run


SWEEP_RUNS, SWEEP_STOP = 32, 5.0  # runs of 5 s: the paper's scenarios run 4 to 10 s


def sweep_throughput(workers, fmu_dir):
    """Runs per second of a SWEEP_RUNS-run sweep on a local cluster of ``workers`` processes."""
    from distributed import Client, LocalCluster

    from psmc_cosim.sweep import execute

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "sweep.toml"
        gains = ", ".join(str(1e5 * (1 + i / SWEEP_RUNS)) for i in range(SWEEP_RUNS))
        path.write_text(f'scenario = "sine"\nstop = {SWEEP_STOP}\n[grid]\n"controller.k" = [{gains}]\n')
        with LocalCluster(n_workers=workers, threads_per_worker=1, dashboard_address=None) as cluster, \
                Client(cluster):
            t0 = time.perf_counter()
            rows = execute.run(path, scheduler=cluster.scheduler_address, fmu_dir=fmu_dir)
            elapsed = time.perf_counter() - t0
    assert len(rows) == SWEEP_RUNS and not rows["diverged"].any()
    return SWEEP_RUNS / elapsed


def oracle_run(n):
    return oracle.simulate(n * H, H)["q"][-1]


def rel_diff(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


def measure(steps, repeat, sweep=True):
    system = scenarios.get("sine").system()
    with tempfile.TemporaryDirectory(prefix="bench_cosim_") as tmp:
        exe, fmu_dir, xdir, gcc_dir, gcc_xdir = prepare(Path(tmp))
        loops = {v: build_container(system, H, Path(tmp) / f"loop{v}.fmu", fmi_version=v, fmu_dir=fmu_dir)
                 for v in (2, 3)}
        gcc_paths = {} if gcc_dir is None else {
            "floor_gcc_us": lambda: run_floor(exe, gcc_xdir, 3, steps),
            "container_gcc_us": lambda: stepping_time(container_run(
                build_container(system, H, Path(tmp) / "loop2-gcc.fmu", fmi_version=2, fmu_dir=gcc_dir)),
                steps, CONTAINER_OUTPUT_STEPS),
        }
        paths = {
            "floor_us": lambda: run_floor(exe, xdir, 3, steps),
            **{k: v for k, v in gcc_paths.items() if k == "floor_gcc_us"},  # beside its zig twin
            "floor_fmi2_us": lambda: run_floor(exe, xdir, 2, steps),
            "python_master_fmi3_us": lambda: stepping_time(master_run(system, 3, fmu_dir), steps),
            "python_master_fmi2_us": lambda: stepping_time(master_run(system, 2, fmu_dir), steps),
            "python_master_fmi3_every10_us": lambda: stepping_time(master_run(system, 3, fmu_dir, 10), steps),
            "container_us": lambda: stepping_time(container_run(loops[2]), steps, CONTAINER_OUTPUT_STEPS),
            **{k: v for k, v in gcc_paths.items() if k == "container_gcc_us"},
            "container_fmi3_us": lambda: stepping_time(container_run(loops[3]), steps, CONTAINER_OUTPUT_STEPS),
            "sweep_us": sweep_run(system, fmu_dir),
            "numpy_us": lambda: stepping_time(oracle_run, steps),
        }
        times = {key: [] for key in paths}
        q = {}
        for _ in range(repeat):  # interleaved, so that a slow spell hits every path alike
            for key, run in paths.items():
                us, q[key] = run(steps) if key == "sweep_us" else run()
                times[key].append(us)
        medians = {key: statistics.median(v) for key, v in times.items()}
        if gcc_paths:
            medians["zig_vs_gcc_floor"] = medians["floor_us"] / medians["floor_gcc_us"]
            medians["zig_vs_gcc_container"] = medians["container_us"] / medians["container_gcc_us"]
        if sweep:
            for workers in (1, 2):
                medians[f"sweep_runs_per_s_{workers}"] = statistics.median(
                    sweep_throughput(workers, fmu_dir) for _ in range(repeat))
            medians["sweep_speedup"] = medians["sweep_runs_per_s_2"] / medians["sweep_runs_per_s_1"]
    return medians, q


LABELS = {
    "floor_us": "C floor, FMI 3",
    "floor_fmi2_us": "C floor, FMI 2",
    "python_master_fmi3_us": "Python master (fmpy), FMI 3",
    "python_master_fmi2_us": "Python master (fmpy), FMI 2",
    "python_master_fmi3_every10_us": "Python master (fmpy), FMI 3, every 10th",
    "container_us": "fmpy container FMU, FMI 2",
    "container_fmi3_us": "fmpy container FMU, FMI 3",
    "sweep_us": "psmc sweep run (container + Monitor, FMI 2)",
    "numpy_us": "plain-Python oracle (tests/oracle.py)",
    "floor_gcc_us": "C floor, FMI 3, gcc-built FMUs",
    "container_gcc_us": "fmpy container FMU, FMI 2, gcc-built FMUs",
}


def write_markdown(snippet, args, us, diffs, report_s, size):
    """The printed table (µs per step, × the FMI 3 floor) and the lines under it, for the guides."""
    rows = [[label, f"{us[key]:.3f}", f"{us[key] / us['floor_us']:.2f}"] for key, label in LABELS.items() if key in us]
    lines = [f"Final plant q: the Python masters, the containers{' and the gcc-built binaries' if 'gcc' in diffs else ''} "
             f"agree with the C floor to {max(diffs.values()):.2g} relative (bound {Q_TOLERANCE:g})."]
    if "gcc" in diffs:
        lines.append(f"zig-built / gcc-built binaries: C floor {us['zig_vs_gcc_floor']:.2f}×, FMI 2 container "
                     f"{us['zig_vs_gcc_container']:.2f}×.")
    if "sweep_speedup" in us:
        lines.append(f"Sweep of {SWEEP_RUNS} runs of {SWEEP_STOP:g} s: {us['sweep_runs_per_s_1']:.2f} runs/s with 1 "
                     f"worker, {us['sweep_runs_per_s_2']:.2f} with 2 ({us['sweep_speedup']:.2f}×).")
    if report_s is not None:
        lines.append(f"`psmc report{' --quick' if args.quick else ''}`: {report_s:.1f} s wall.")
    snippet.write(args.markdown, ["path", "µs/step", "× floor (FMI 3)"], rows, extra="\n".join(f"- {x}" for x in lines),
                  note=f"sine, h = {H:g} s, {size[0]} steps a run, median of {size[1]}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, help="communication steps per run (default 100000; --quick 20000)")
    ap.add_argument("--repeat", type=int, help="runs per path, the median is reported (default 3; --quick 1)")
    ap.add_argument("--quick", action="store_true", help="N = 20000, R = 1")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    ap.add_argument("--no-report", action="store_true", help="do not time psmc report")
    ap.add_argument("--no-sweep", action="store_true", help="do not time the 1- and 2-worker sweeps")
    add_option(ap)
    args = ap.parse_args(argv)
    snippet = Snippet.start()
    steps = args.steps or (20000 if args.quick else 100000)
    repeat = args.repeat or (1 if args.quick else 3)
    if steps < 2 * CONTAINER_OUTPUT_STEPS or steps % CONTAINER_OUTPUT_STEPS or repeat < 1:
        ap.error(f"--steps must be a multiple of {CONTAINER_OUTPUT_STEPS} (>= {2 * CONTAINER_OUTPUT_STEPS}) "
                 "and --repeat >= 1")

    us, q = measure(steps, repeat, sweep=not args.no_sweep)
    diffs = {v: rel_diff(q[FLOOR_KEY[v]], q[f"python_master_fmi{v}_us"]) for v in (3, 2)}
    diffs["container"] = max(rel_diff(q["floor_us"], q[k]) for k in ("container_us", "container_fmi3_us"))
    if "floor_gcc_us" in q:
        diffs["gcc"] = max(rel_diff(q["floor_us"], q[k]) for k in ("floor_gcc_us", "container_gcc_us"))
    ok = all(d <= Q_TOLERANCE for d in diffs.values())
    report_s = None if args.no_report else report_time(args.quick)
    if args.markdown:
        write_markdown(snippet, args, us, diffs, report_s, (steps, repeat))

    if args.json:
        print(json.dumps({**us, "steps": steps, "report_s": report_s, "report_quick": args.quick}))
    else:
        print(f"sine scenario, h = {H:g} s, {steps} steps (t = {steps * H:g} s), median of {repeat} run(s)\n")
        width = max(map(len, LABELS.values()))
        print(f"{'path':<{width}}  {'µs/step':>9}  {'× floor':>8}")
        for key, label in ((k, v) for k, v in LABELS.items() if k in us):
            print(f"{label:<{width}}  {us[key]:9.3f}  {us[key] / us['floor_us']:8.2f}")
        print()
        for v in (3, 2):
            print(f"final plant.q, FMI {v}: floor {q[FLOOR_KEY[v]]:.17g}, "
                  f"Python master {q[f'python_master_fmi{v}_us']:.17g}, relative difference {diffs[v]:.3g}")
        print(f"final plant.q, containers: FMI 2 {q['container_us']:.17g}, FMI 3 {q['container_fmi3_us']:.17g}, "
              f"largest relative difference to the floor {diffs['container']:.3g}")
        print(f"final plant.q, oracle: {q['numpy_us']:.17g} "
              f"(relative difference to the FMI 3 master {rel_diff(q['numpy_us'], q['python_master_fmi3_us']):.3g})")
        if "gcc" in diffs:
            print(f"zig-built / gcc-built binaries: C floor {us['zig_vs_gcc_floor']:.3f}, container "
                  f"{us['zig_vs_gcc_container']:.3f} (final q: largest relative difference {diffs['gcc']:.3g})")
        else:
            print("no system C compiler: the gcc-built comparison is skipped")
        if "sweep_speedup" in us:
            print(f"sweep of {SWEEP_RUNS} runs of {SWEEP_STOP:g} s: {us['sweep_runs_per_s_1']:.2f} runs/s with 1 worker, "
                  f"{us['sweep_runs_per_s_2']:.2f} with 2 ({us['sweep_speedup']:.2f}x)")
        if report_s is not None:
            print(f"psmc report{' --quick' if args.quick else ''}: {report_s:.1f} s wall")
    if not ok:
        print(f"error: the C floor and the Python master disagree on the final q (> {Q_TOLERANCE:g} relative)",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":  # the guard also keeps Dask's worker processes from running main
    sys.exit(main())
