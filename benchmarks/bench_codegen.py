"""Cost per call of the generated C (not a test): PYTHONPATH=$PWD python benchmarks/bench_codegen.py
[--markdown docs/measured/codegen.md]

Compiles each chain's plant.c and model.c with a timing main (python -m ziglang cc -O2) and
prints the nanoseconds per plant_dynamics and per plant_model_eval call, averaged over 2e4
calls at states that change on every call (so nothing is hoisted out of the loop). The C is the
straight-line one (codegen_c; the "method" column says so: the C loops over dual numbers it was
measured against are gone, see docs/measured/codegen.md for their last figures)."""
from __future__ import annotations

import argparse
import importlib.metadata
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path[:0] = [str(Path(__file__).parent), str(Path(__file__).resolve().parents[1] / "tests" / "robots")]
import harness  # noqa: E402
from _markdown import Snippet, add_option  # noqa: E402

from psmc_cosim.robots import urdf  # noqa: E402

MAIN = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "plant_dynamics.h"
#include "plant_model.h"
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
int main(void) {
    double q[N_DOF], qd[N_DOF], sink = 0.0;
    PlantDynamics d; PlantModel m;
    const int calls = 20000;
    for (int i = 0; i < N_DOF; ++i) { q[i] = 0.1 * (i + 1); qd[i] = 0.2 - 0.05 * i; }
    double t0 = now();
    for (int c = 0; c < calls; ++c) { q[c % N_DOF] += 1e-7; plant_dynamics(NULL, 0.0, q, qd, &d); sink += d.f[0]; }
    double t1 = now();
    for (int c = 0; c < calls; ++c) { q[c % N_DOF] += 1e-7; plant_model_eval(NULL, q, qd, &m); sink += m.df_dx1[0]; }
    double t2 = now();
    printf("%.0f %.0f %g\n", 1e9 * (t1 - t0) / calls, 1e9 * (t2 - t1) / calls, sink);
    return 0;
}
"""
def _robots():
    """example-robot-data's robots/ folder (a test dependency)."""
    dist = importlib.metadata.distribution("example-robot-data")
    urdf_file = next(f for f in dist.files if f.name == "ur5_robot.urdf")
    return Path(dist.locate_file(urdf_file)).parents[2]


ROBOTS = _robots()
CHAINS = {"double pendulum (2)": ROBOTS / "double_pendulum_description/urdf/double_pendulum.urdf",
          "arm3 (3)": Path(__file__).resolve().parents[1] / "tests" / "robots" / "arm3.urdf",
          "UR5 (6)": ROBOTS / "ur_description/urdf/ur5_robot.urdf",
          "Panda (7, fingers locked)": ROBOTS / "panda_description/urdf/panda.urdf"}
OPTIONS = {"Panda (7, fingers locked)": dict(tip="panda_link7", lock_branches=True)}
HEADER = ["chain (joints)", "method", "plant_dynamics (M, h) [ns]", "plant_model_eval (M̂, ĥ, partials) [ns]",
          "C [kB]", "compile [s]"]


def measure(label, path):
    """[label, "straight", ns of plant_dynamics, ns of plant_model_eval, C size kB, compile s]."""
    model = urdf.load(path, **OPTIONS.get(label, {}))
    with tempfile.TemporaryDirectory() as folder:
        sources = harness.write_sources(folder, model)
        t0 = time.perf_counter()
        (Path(folder) / "main.c").write_text(MAIN)
        exe = Path(folder) / "bench"
        subprocess.run([sys.executable, "-m", "ziglang", "cc", *harness.FLAGS, f"-I{folder}", *map(str, sources),
                        str(Path(folder) / "main.c"), "-o", str(exe), "-lm"], check=True)
        seconds = time.perf_counter() - t0
        dyn, mod, _ = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()
        return [label, "straight", dyn, mod, f"{sum(p.stat().st_size for p in sources) / 1e3:.0f}", f"{seconds:.1f}"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_option(parser)
    args = parser.parse_args(argv)
    snippet, rows = Snippet.start(), []
    for label, path in CHAINS.items():
        rows.append(measure(label, path))
        print(f"{rows[-1][0]}: plant_dynamics {rows[-1][2]} ns, plant_model_eval (with partials) "
              f"{rows[-1][3]} ns; C {rows[-1][4]} kB, compiled in {rows[-1][5]} s", flush=True)
    if args.markdown:
        snippet.write(args.markdown, HEADER, rows, note="zig cc -O2, 2e4 calls at changing states, one run")
    return 0


if __name__ == "__main__":
    sys.exit(main())
