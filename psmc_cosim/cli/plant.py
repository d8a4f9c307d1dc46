"""``psmc plant import ROBOT.urdf --out ARM.toml``: a plant spec from a robot's URDF.

The spec names the URDF (it does not copy its contents): ``[plant] urdf`` is a path relative
to the spec's folder and must stay inside it. When ROBOT.urdf is already inside the folder of
ARM.toml it is named where it is; otherwise the file is copied beside ARM.toml under its own
name (an existing different file of that name is refused, never overwritten), since a spec
must not point outside its folder. Meshes are never read nor copied.

The spec's defaults (a sine per joint within the URDF's limits, the operating set the reference's
tube with ``--margin`` cut in time slices (``slices = N``, `plants.slices`), the gain rule for the
sample time ``--step`` and the plant's stated
``--uncertainty``) are `design.spec_writer`'s; ``--model-set LINK.mass=KG`` gives the
controller's model its mismatch. k is proved by default: after the sampled rule, one proved pass
(`design.proved_gains`, ``--budget SECONDS`` of branch and bound, default 60) takes k from a
rigorous reaching bound where it is finite, and from the sampled need elsewhere, with a one-line
warning naming those joints; the header says which rule gave each k. Either way k is at least 1.25
times the sampled need over the u box the spec writes (the set psmc check takes it over). ``--sampled-k``
skips the proved pass (a quick import whose k is a lower estimate). The written spec is read back
by the spec reader (the same checks as ``--plant``) before the command reports success.

Then the import runs its spec's premise run, the one of ``psmc check --plant`` (`design.premise_margins`). Without
``--margin``, the default margins are first fitted to the loop: a first run with the sampled gains, then each q
and q̇ side's margin narrowed to 1.5 times the deviation that run showed (at least a tenth of the default). Where
a coordinate leaves its slices, it widens that side's margin (q, q̇ per joint and side; u the global relative
margin), re-derives the tube and the gains, and runs again, at most `premise_margins.ROUNDS` widenings; each
widening is printed and written into the header with the premise's state, and a warning says when the last
run still leaves. ``--no-premise-run`` skips it (the spec as without it, bit for bit).
"""
from __future__ import annotations

import argparse
import copy
import filecmp
import os
import shutil
import sys
from pathlib import Path

from ..building.paths import check_output_file
from ..errors import ParameterError
from .common import EXIT_OK, number


def add(sub):
    """Register ``psmc plant import`` on the subparsers ``sub``."""
    plant = sub.add_parser("plant", help="plant specs from other descriptions: psmc plant import ROBOT.urdf")
    actions = plant.add_subparsers(dest="plant_command", required=True, parser_class=type(plant))
    p = actions.add_parser(
        "import", help="write a plant spec (TOML) from a robot's URDF: a serial chain of up to 7 joints",
        description=__doc__.split("\n\n")[1].replace("``", ""))
    p.add_argument("urdf", metavar="ROBOT.urdf", help="the robot description (expanded: no xacro)")
    p.add_argument("--out", required=True, metavar="ARM.toml", help="the plant spec to write")
    p.add_argument("--base", metavar="LINK", help="the chain's first link (default: the root link)")
    p.add_argument("--tip", metavar="LINK", help="the chain's last link (default: the end of the only moving chain "
                                                 "that carries mass)")
    p.add_argument("--gravity", nargs=3, metavar=("X", "Y", "Z"), default=None,
                   help="gravity in the base frame [m/s^2] (default 0 0 -9.81)")
    p.add_argument("--model-set", dest="model_set", action="append", default=[], metavar="LINK.mass=KG",
                   help="the controller's model: this link's mass (kg; its inertia scaled alike), e.g. a payload "
                        "error (repeatable)")
    p.add_argument("--step", default="1e-3", metavar="H",
                   help="the sample time h [s] the default gains are chosen for (default 1e-3)")
    p.add_argument("--margin", default=None, metavar="q=RAD,qd=RAD_PER_S,u=FRACTION",
                   help="the operating set's margins about the reference's tube (default q=0.01,qd=0.1,u=0.1): q and "
                        "qd absolute (rad or m, rad/s or m/s), u relative to the largest torque along the reference "
                        "(besides the uncertain plants' extra torque and the switching's step of k); given, they are "
                        "kept (widened only where the premise run leaves them); by default q and qd are fitted to a "
                        "first run (1.5x its deviation)")
    p.add_argument("--uncertainty", default=None, metavar="mass=FRACTION,payload=KG",
                   help="the plant's stated uncertainty the default k covers (default mass=0.1,payload=0): each "
                        "body's mass and inertia within ±mass, a payload of 0..payload kg on the last body")
    p.add_argument("--sampled-k", dest="sampled_k", action="store_true",
                   help="a quick import: k from the sampled reaching need only, without the proved pass (k is then a "
                        "lower estimate that psmc check may not prove)")
    p.add_argument("--budget", default=None, metavar="SECONDS",
                   help="seconds > 0 of branch and bound for the proved reaching bound of k (default 60; not with "
                        "--sampled-k)")
    p.add_argument("--prove-k", dest="prove_k", action="store_true", help=argparse.SUPPRESS)   # the default now
    p.add_argument("--no-premise-run", dest="no_premise_run", action="store_true",
                   help="write the spec without running its premise run (psmc check --plant's loop) and without widening "
                        "the margins where the loop leaves the tube's slices (quicker; the premise is then not verified)")
    p.add_argument("--lock-branches", action="store_true",
                   help="hold moving joints off the chain at q = 0 (e.g. a gripper) instead of refusing them")
    p.set_defaults(func=run_import)


def run_import(args):
    # here, not at the top: sympy (~0.4 s), lxml and the robot's dynamics stay out of psmc --help
    import numpy as np

    from ..plants import tube
    from ..plants.load import load
    from ..design import premise_margins, spec_writer, tube_bounds
    from ..robots import urdf

    step = number("--step", args.step, 0.0)
    gravity = None if args.gravity is None else [number("--gravity", g) for g in args.gravity]
    changes = spec_writer.parse_model_set(args.model_set)
    margins = tube.parse_margins(args.margin, base=spec_writer.ROBOT_MARGINS) if args.margin is not None else spec_writer.ROBOT_MARGINS
    uncertainty = (tube_bounds.parse_uncertainty(args.uncertainty) if args.uncertainty is not None
                   else tube_bounds.Uncertainty())
    if args.sampled_k and (args.budget is not None or args.prove_k):
        raise ParameterError(f"{'--budget' if args.budget is not None else '--prove-k'}: not with --sampled-k (which "
                             "skips the proved pass)")
    budget = number("--budget", args.budget, 0.0) if args.budget is not None else None
    out = check_output_file(args.out)
    if out.suffix != ".toml":
        raise ParameterError(f"--out {args.out}: a plant spec is a .toml file")
    source = Path(args.urdf)
    options = dict(base=args.base, tip=args.tip, gravity=gravity, lock_branches=args.lock_branches)
    robot = urdf.load(source, **options)
    estimate = urdf.load(source, overrides=changes, **options) if changes else robot
    out.parent.mkdir(parents=True, exist_ok=True)
    relative = _place(source, out)
    base = spec_writer.spec_data(robot, relative, step=step, model_model=estimate, model_set=changes,
                                 lock_branches=args.lock_branches, margins=margins)
    limits = spec_writer.joint_limits(robot) | {"u": np.stack([base["actuator"]["u_min"], base["actuator"]["u_max"]], axis=1)}

    warned = []

    def derive(widening, sampled=args.sampled_k):   # the set of ``widening`` and its gains; the last one's warnings in ``warned``
        data = widening.apply(copy.deepcopy(base), limits)
        inputs = spec_writer.tube_inputs(data, robot, estimate, uncertainty, widening.margins, {"u": limits["u"]})
        lines, warned[:] = _sampled_lines(data, inputs) if sampled else _prove(data, inputs, budget)
        return data, inputs, lines

    def write(data, widening, lines):
        header = _header(source, robot, step, spec_writer.tube_comment(widening.margins, uncertainty), lines)
        out.write_text(spec_writer.to_toml(data, header), encoding="utf-8")

    widening = premise_margins.Widening(margins)
    if args.no_premise_run:
        data, _, lines = derive(widening)
        write(data, widening, lines)
    else:
        first = None if args.margin is not None else (lambda w: derive(w, sampled=True))   # default margins: fitted
        _premise_runs(widening, derive, write, out, limits, first)
    for line in warned:
        print(line, file=sys.stderr)
    spec = load(out)
    print(f"{out}: plant {spec.name}, {spec.n} joints ({', '.join(spec.coordinates)}), URDF {relative}")
    print(f"try: psmc simulate sine --plant {out} --step {step:g} --stop 4 --out {out.with_suffix('.csv').name}")
    return EXIT_OK


def _header(source, robot, step, tube_text, lines):
    """The spec's header: the source, the rule, the tube's comment ``tube_text`` and the gains' (and premise run's) ``lines``."""
    return (f"Written by psmc plant import from {source.name}: {robot.n} joints, {robot.base} -> {robot.tip}.\n"
            "Every value below may be edited; the reader checks them (see docs/guides/urdf.md).\n"
            f"The default gains are the rule of psmc_cosim/design/gain_rule.py for h = {step:g} s.\n"
            + tube_text + "".join("\n" + line for line in lines))


def _premise_runs(widening, derive, write, out, limits, first=None):
    """`design.premise_margins.settle` (with ``first``: the default margins fitted to a first run first): the
    widenings on stdout as they are made, the outcome's last line, and the warning on stderr when the last run still
    left its slices."""
    from ..design import premise_margins

    outcome = premise_margins.settle(widening, derive, write, out, limits, first=first)
    print(outcome.lines()[-1].strip())
    warning = outcome.warning()
    if warning:
        print(warning, file=sys.stderr)


def _prove(data, inputs, budget):
    """`design.proved_gains.choose_proved_gains`: (the header's lines, the warnings for stderr)."""
    from ..design import proved_gains

    found = proved_gains.choose_proved_gains(data, inputs, proved_gains.DEFAULT_BUDGET if budget is None else budget)
    return found.lines(), found.warnings()


def _sampled_lines(data, inputs):
    """`design.proved_gains.sampled_gains` (``--sampled-k``: the sampled rule, no proof): (the header's lines, the
    warnings for stderr)."""
    from ..design import gain_rule, proved_gains

    _, covered = proved_gains.sampled_gains(data, inputs)
    warned = [] if covered else [proved_gains.UNCOVERED]
    return [f"k (--sampled-k): k_i = {gain_rule.K_MARGIN:g}*(the sampled reaching need W_i on the u box that holds k's own "
            "chatter), a lower estimate of the supremum: no proved pass"] + ["  " + line for line in warned], warned


def _place(source, out):
    """The URDF's path relative to the spec's folder, copying it there when it is outside."""
    folder = Path(os.path.realpath(out.parent))
    real = Path(os.path.realpath(source))
    try:
        return real.relative_to(folder).as_posix()
    except ValueError:
        pass
    target = folder / real.name
    if target.exists() and not filecmp.cmp(real, target, shallow=False):
        raise ParameterError(f"--out {out}: {target} exists and differs from {source}: the spec needs the URDF "
                             "beside it (move one of them)")
    if not target.exists():
        shutil.copyfile(real, target)
    return real.name
