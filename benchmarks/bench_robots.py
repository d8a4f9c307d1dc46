"""The import's default gains on real arms (issue 29 item 5): PYTHONPATH=$PWD python benchmarks/bench_robots.py

example-robot-data's UR5 (6 joints) and Panda (7 joints, fingers locked, tip panda_link7), and
two arms that neither the tests nor the rule's measurements used (held out: Unitree's Z1, 6
joints up to link06 with the gripper locked, and the asr two-joint arm TwoDofs), the
controller's model with every chain link's mass 20 % high (``--model-set LINK.mass=1.2·m``), for
h = 1e-3 s and 1e-4 s. Per robot and step: ``psmc plant import`` (its default margins,
uncertainty and proved k, about a minute; ``--sampled-k`` passes that flag on for quick runs),
then ``psmc simulate sine`` over 4 s with the default gains and with the same spec edited
to the full bandwidth σ = γ = 1 and k = 1 (``spec_writer.set_bandwidth``): max |q − q_d|
over every joint and the whole run, max |u|, and their ratio (the target: the default gains
within 2x of σ = 1, k = 1). The σ, γ column is the rule's pair (ωn = σ·ωn(1), ωc = γ·σ·ωc(1)).
``--check`` adds ``psmc check --plant`` of the default spec (its last line and exit code).
``--markdown DIR`` writes the table as DIR/robots.md for docs/guides/urdf.md.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np
from lxml import etree

sys.path[:0] = [str(Path(__file__).parent), str(Path(__file__).resolve().parents[1])]
from _markdown import Snippet, add_option, table  # noqa: E402
from bench_codegen import CHAINS, OPTIONS, ROBOTS as ROBOT_FILES  # noqa: E402

from psmc_cosim.cli import main as psmc  # noqa: E402
from psmc_cosim.cosim.results import read_result  # noqa: E402

ROBOTS = {"UR5": "UR5 (6)", "Panda": "Panda (7, fingers locked)", "Z1": "Z1 (6, held out)", "TwoDofs": "TwoDofs (2, held out)"}
HELD_OUT = {"Z1 (6, held out)": ("z1_description/urdf/z1.urdf", dict(tip="link06", lock_branches=True)),
            "TwoDofs (2, held out)": ("asr_twodof_description/urdf/TwoDofs.urdf", {})}
CHAINS = CHAINS | {label: ROBOT_FILES / path for label, (path, _) in HELD_OUT.items()}
OPTIONS = OPTIONS | {label: options for label, (_, options) in HELD_OUT.items() if options}
STEPS = (1e-3, 1e-4)
STOP = 4.0
ERROR = 1.2
HEADER = ["robot, h [s]", "σ, γ", "k (min..max)", "default: max |q − q_d| [rad]", "max |u|", "σ = 1, k = 1: max |q − q_d|",
          "max |u|", "ratio", "psmc check"]


def timed(argv):
    out, start = io.StringIO(), time.perf_counter()
    with contextlib.redirect_stdout(out):
        code = psmc([str(a) for a in argv])
    return code, out.getvalue(), time.perf_counter() - start


def link_masses(urdf):
    """{link: mass} of every link of the URDF with an <inertial> mass > 0."""
    root = etree.parse(str(urdf)).getroot()
    return {link.get("name"): float(m.get("value")) for link in root.iter("link")
            if (m := link.find("inertial/mass")) is not None and float(m.get("value")) > 0}


def import_spec(folder, robot, step, quick=False, more=()):
    from psmc_cosim.robots import urdf

    path, options = CHAINS[ROBOTS[robot]], OPTIONS.get(ROBOTS[robot], {})
    chain = urdf.load(path, **options)
    masses = link_masses(path)
    sets = [x for j in chain.joints if j.link in masses for x in ("--model-set", f"{j.link}.mass={ERROR * masses[j.link]!r}")]
    extra = [x for key, value in (("--tip", options.get("tip")),) if value for x in (key, value)]
    extra += ["--lock-branches"] if options.get("lock_branches") else []
    spec = folder / f"{robot.lower()}_h{step:g}.toml"
    code, _, _ = timed(["plant", "import", path, "--out", spec, *sets, *extra, "--step", f"{step:g}",
                         *(["--sampled-k"] if quick else []), *more])
    assert code == 0, f"psmc plant import exited {code}"
    return spec


def full_bandwidth_k1(spec):
    from psmc_cosim.plants.load import load
    from psmc_cosim.design import spec_writer

    data = spec_writer.set_bandwidth(tomllib.loads(spec.read_text()), load(spec).dynamics.robot_model, 1.0)
    out = spec.with_name(spec.stem + "_sigma1_k1.toml")
    out.write_text(spec_writer.to_toml(data))
    return out


def tracking(spec, step):
    csv = spec.with_suffix(".csv")
    code, _, _ = timed(["simulate", "sine", "--plant", spec, "--step", f"{step:g}", "--stop", STOP, "--out", csv])
    if code != 0:
        return float("nan"), float("nan")
    frame = read_result(csv)
    n = len(tomllib.loads(spec.read_text())["q"])
    e = max(float(np.max(np.abs(frame[f"plant.q[{i}]"] - frame[f"reference.q_d[{i}]"]))) for i in range(1, n + 1))
    u = max(float(np.max(np.abs(frame[f"controller.u[{i}]"]))) for i in range(1, n + 1))
    return e, u


def row(folder, robot, step, check, quick=False):
    spec = import_spec(folder, robot, step, quick)
    ctrl = tomllib.loads(spec.read_text())["controller"]
    sigma = np.sqrt(ctrl["c1"][0]) / min(50.0, 0.05 / step)
    gamma = 2.0 * ctrl["P"][0] / ctrl["D"][0] / (sigma * min(100.0, 0.1 / step))    # ωc = 2P/D = γ·σ·ωc(σ = 1)
    e, u = tracking(spec, step)
    e1, u1 = tracking(full_bandwidth_k1(spec), step)
    verdict = ""
    if check:
        code, text, seconds = timed(["check", "--plant", spec])
        verdict = f"{text.strip().splitlines()[-1].split(':')[0]} (exit {code}, {seconds:.0f} s)"
    return [f"{robot}, {step:g}", f"{sigma:g}, {gamma:g}", f"{min(ctrl['k']):.3g}..{max(ctrl['k']):.3g}", f"{e:.3g}", f"{u:.3g}",
            f"{e1:.3g}", f"{u1:.3g}", f"{e / e1:.2f}", verdict]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", default=",".join(ROBOTS), help=f"comma list of {', '.join(ROBOTS)}")
    parser.add_argument("--steps", default=",".join(f"{s:g}" for s in STEPS), help="comma list of h [s]")
    parser.add_argument("--check", action="store_true", help="also psmc check --plant each default spec")
    parser.add_argument("--sampled-k", dest="sampled_k", action="store_true",
                        help="import with --sampled-k (no proved pass: quick, but not the default k)")
    add_option(parser)
    args = parser.parse_args(argv)
    snippet, rows = Snippet.start(), []
    with tempfile.TemporaryDirectory() as tmp:
        for robot in args.robots.split(","):
            for step in (float(s) for s in args.steps.split(",")):
                rows.append(row(Path(tmp), robot, step, args.check, args.sampled_k))
                print(" | ".join(rows[-1]), flush=True)
    print(table(HEADER, rows))
    if args.markdown:
        snippet.write(args.markdown / "robots.md", HEADER, rows,
                      note=f"every chain link's mass {ERROR:g}x in the model; max over joints and the whole {STOP:g} s sine")
    return 0


if __name__ == "__main__":
    sys.exit(main())
