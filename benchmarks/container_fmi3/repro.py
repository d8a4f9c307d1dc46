"""Why fmpy's container FMU costs ~10x more per internal step as FMI 3 than as FMI 2.

Builds containers of this project's FMUs (psmc_cosim.cosim.container.build_container), runs
each through fmpy.simulate_fmu with an output interval of 100 internal steps (as
benchmarks/bench_cosim.py does) and prints µs per internal step (run(N) - run(100),
divided by N - 100; median of R runs):

1. scaling: the same container as FMI 2 and as FMI 3 with 0, 4 and 7 connections
   (Reference alone; Reference -> PSMC; the full sine loop). The FMI 3 excess grows
   with the number of connections, i.e. with the number of fmi3Get/SetFloat64 calls
   the container makes per internal step, not with the number of components.
2. workarounds on the full loop, built from our side without touching fmpy:
   * ``fmi3 container, fmi2 components``: the container's interface is FMI 3 but its
     nested FMUs are the FMI 2 builds (container.json "fmiMajorVersion": "2"), so the
     connections go through fmi-rs's FMU2 getReal/setReal, which format their log
     message only when logging is on;
   * ``fmi3, grouped connections``: FMI 3 components, but adjacent connections between
     the same pair of components merged into one Connection with several connectors
     (one get and one set of n values instead of n gets and n sets);
   * ``fmi2 container``: what bench_cosim.py's container_us already measures.
   Every variant's final plant.q is compared with the FMI 2 container's.

    .venv/bin/python benchmarks/container_fmi3/repro.py [--steps N] [--repeat R]

Default N = 20000, R = 3 (about 10 s in all).
"""
from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path
from unittest import mock

from fmpy import simulate_fmu

import psmc_cosim.cosim.container as container
from psmc_cosim.cosim import scenarios
from psmc_cosim.building.build import ensure_fmu
from psmc_cosim.cosim.system import System

H = 1e-5
OUTPUT_STEPS = 100


def build(system, out, fmi_version, fmu_dir, component_version=None, group=False):
    """build_container, optionally with FMUs of another FMI version inside, or with
    adjacent connections between the same two components merged into one."""
    patches = []
    if component_version is not None:
        patches.append(mock.patch.object(container, "ensure_fmu",
                                         lambda name, _v, d=None: ensure_fmu(name, component_version, d)))
    if group:
        real_config = container.Configuration

        def grouped(**kw):
            merged = []
            for c in kw["connections"]:
                last = merged[-1] if merged else None
                if last is not None and last.startElement is c.startElement and last.endElement is c.endElement:
                    last.startConnectors += c.startConnectors
                    last.endConnectors += c.endConnectors
                else:
                    merged.append(container.Connection(c.startElement, list(c.startConnectors),
                                                       c.endElement, list(c.endConnectors)))
            return real_config(**{**kw, "connections": merged})
        patches.append(mock.patch.object(container, "Configuration", grouped))
    for p in patches:
        p.start()
    try:
        return container.build_container(system, H, out, fmi_version=fmi_version, fmu_dir=fmu_dir)
    finally:
        for p in reversed(patches):
            p.stop()


def us_per_step(path, steps, repeat, probe):
    def run(n):
        res = simulate_fmu(str(path), stop_time=n * H, step_size=OUTPUT_STEPS * H,
                           output_interval=OUTPUT_STEPS * H)
        return float(res[probe][-1])
    run(OUTPUT_STEPS)  # warm the page cache / imports
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        run(OUTPUT_STEPS)
        t1 = time.perf_counter()
        value = run(steps)
        t2 = time.perf_counter()
        times.append(((t2 - t1) - (t1 - t0)) / (steps - OUTPUT_STEPS) * 1e6)
    return statistics.median(times), value


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)

    sine = scenarios.get("sine").system()
    systems = {
        "Reference only (0 connections)": System({"reference": "Reference"}, []),
        "Reference -> PSMC (4 connections)": System(
            {"reference": "Reference", "controller": "PSMC"},
            [c for c in sine.connections if c[0].startswith("reference.")]),
        "sine loop (7 connections)": sine,
    }
    with tempfile.TemporaryDirectory(prefix="container_fmi3_") as tmp:
        tmp = Path(tmp)
        fmu_dir = tmp / "fmus"
        print(f"µs per internal step (h = {H:g}), {args.steps} steps, median of {args.repeat}\n")
        print("1. scaling with the number of connections")
        print(f"{'system':<36} {'FMI 2':>7} {'FMI 3':>7} {'FMI 3 - FMI 2':>14}")
        for i, (label, system) in enumerate(systems.items()):
            probe = "plant.q" if "plant" in system.instances else "reference.q_d"
            us = {v: us_per_step(build(system, tmp / f"s{i}_{v}.fmu", v, fmu_dir), args.steps,
                                 args.repeat, probe)[0] for v in (2, 3)}
            print(f"{label:<36} {us[2]:7.3f} {us[3]:7.3f} {us[3] - us[2]:14.3f}")

        print("\n2. workarounds, sine loop")
        variants = {
            "fmi3 container, fmi3 components": dict(fmi_version=3),
            "fmi3 container, fmi2 components": dict(fmi_version=3, component_version=2),
            "fmi3, grouped connections (3)": dict(fmi_version=3, group=True),
            "fmi3 c., fmi2 comp., grouped": dict(fmi_version=3, component_version=2, group=True),
            "fmi2 container, fmi2 components": dict(fmi_version=2),
        }
        results = {}
        for j, (label, kw) in enumerate(variants.items()):
            results[label] = us_per_step(build(sine, tmp / f"w{j}.fmu", fmu_dir=fmu_dir, **kw),
                                         args.steps, args.repeat, "plant.q")
        ref_q = results["fmi2 container, fmi2 components"][1]
        base = results["fmi3 container, fmi3 components"][0]
        print(f"{'variant':<34} {'µs/step':>8} {'vs fmi3':>8}  final plant.q (rel. diff to fmi2 container)")
        for label, (us, q) in results.items():
            print(f"{label:<34} {us:8.3f} {us / base:7.2f}x  {q:.17g} ({abs(q - ref_q) / abs(ref_q):.1e})")


if __name__ == "__main__":
    main()
