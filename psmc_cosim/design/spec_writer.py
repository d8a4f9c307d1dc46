r"""The plant-spec data of a robot read from a URDF (what ``psmc plant import ROBOT.urdf --out
ARM.toml`` writes, read back by `plants.urdf_spec`): a plain dict and its TOML text. The spec
names the URDF rather than holding its contents: ``[plant] urdf = "..."``, a path relative to the
spec file's folder that must stay inside it (`urdf.resolve_urdf`; the import copies a URDF from
elsewhere beside the spec), with ``base``, ``tip``, ``gravity`` (and ``lock_branches``);
``[model]`` is the same URDF with the controller's mismatch ``set = {"link3.mass" = 1.2}`` (or
another URDF). The coordinates are ``q = [joint names]`` as in any vector spec.

Per joint i (coordinate = the joint's name; units rad, rad/s, N m or m, m/s, N for prismatic):
- the limits of q: the URDF's [lower, upper]; none given (continuous, or $\mathrm{lower} = \mathrm{upper}$):
  $[-\pi, \pi]$ (revolute) or [-1, 1] m (prismatic); of $\dot q$: $\pm$velocity; none given: $\pm 3$ rad/s or $\pm 1$ m/s;
- actuator limits: $\pm$effort; none given: no limit;
- the operating range: the reference's tube (`plants.tube`) within those limits: q and $\dot q$ in
  `spec_data` with the margins (ROBOT_MARGINS by default), u in `choose_gains` (it holds the chatter of k),
  cut in SLICES time slices (``slices``, `plants.slices`: the need W is taken slice by slice);
- reference: a sine of period $T = 2$ s about the range's centre, with amplitude
  $\min(0.2 \cdot \text{half-width}, 0.3\ \mathrm{rad} \text{ or } 0.05\ \mathrm{m}, 0.5\, v_{\max} T / (2\pi))$: inside
  the range, at most half the velocity limit, starting at its bottom (phase $-\pi/2$: $q_d = c - a$,
  $\dot q_d = 0$ at $t = 0$); the initial state is there, at rest: $q_0$ = the reference at $t = 0$ ($= c - a$),
  $\dot q_0 = 0$, checked to lie
  within the joint's limits (`initial_state`).

The default gains: `gain_rule` (``choose_gains`` and ``set_bandwidth`` below apply it to the
spec's data, with `tube_inputs`: the plant set of the stated uncertainty, the reference's samples);
`tube_comment` is the header that states the rule, the margins and the uncertainty.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import PsmcError
from ..plants import tube
from . import tube_bounds
from ..robots.dynamics import Data, gravity
from .gain_rule import BANDWIDTHS, gains, holding_proxy, swing, switching_gains

if TYPE_CHECKING:
    from collections.abc import Iterable

    from ..robots.model import Model

PERIOD = 2.0
DEFAULT_RANGE = {False: math.pi, True: 1.0}       # by prismatic
DEFAULT_SPEED = {False: 3.0, True: 1.0}
MAX_AMPLITUDE = {False: 0.3, True: 0.05}
UNITS = {False: ("rad", "rad/s", "N.m"), True: ("m", "m/s", "N")}
FIXED_POINT, SETTLED = 16, 0.02   # at most 16 rounds of (k, u box) in settle, until k grows by < 2 %
ROBOT_MARGINS = tube.Margins(q=0.01, qd=0.1, u=0.1)
"""The import's default margins (``--margin``), thin enough for the slices (`SLICES`) to be thin, wide enough
for the premise run to hold. The rule: each margin at least 1.3 times the largest deviation the premise runs
of default imports showed (example-robot-data's UR5, double pendulum and TwoDofs, h = 1 ms and 0.1 ms, the
model's link masses 1.2x; ``--sampled-k``; 10 s): max |q − q_d| = 0.0036 rad (the double pendulum; UR5 0.0023,
TwoDofs 1e-4), so q = 0.01; max |q̇ − q̇_d| = 0.074 rad/s (the double pendulum's start at 1 ms; 0.062 at
0.1 ms, UR5 0.045, TwoDofs 0.004), so qd = 0.1; max |u − u_ref| after the first slice against the u margin
without its relative part (the uncertain plants' torque and the switching's step, which grow with the
error and k): within 1.43x of it on the double pendulum at 0.1 ms (0.129 N·m of 0.185) and 1.48x on the
UR5's wrist 1 at 0.1 ms (2.19 of 3.24), so u = 0.1 (of max |u_ref|) brings the least ratio to 1.6. At t = 0
u is the start's hold, which slice 0 holds. The earlier defaults q = 0.05, qd = 0.2, u = 0.3 made each slice
several times thicker than what the loop visits. Measured again with these defaults and the proved pass
(benchmarks/bench_margins.py): every premise held, slices included, on the three arms at both steps; the
largest |q̇ − q̇_d| was 0.075 rad/s (the double pendulum at 1 ms: 1.33x below qd), and the u margin was at
least 1.6 times max |u − u_ref| after the first slice (the double pendulum at 1 ms). They are the start: unless
``--margin`` is given, the import fits q and qd to a first run of each arm (`premise_margins.fit`)."""
SLICES = 256
"""The time slices the import cuts its tube into (``[operating_range] slices``, `plants.slices`): the operating
set is the union of their boxes, each the reference's hull over its slice widened by the margins, where the
box hull of the whole window holds every combination of the joints' extremes that the loop never visits.
256, not 64: with the fitted margins (`premise_margins.fit`: q about 0.001-0.003 rad) the reference's own motion
over a slice is what widens it, and on the Panda at 1 ms (order-2 forms, the switching set; `python
benchmarks/bench_panda.py --spec SPEC --slices '' --whole 150`, margins q 0.004, qd 0.03) the bound of max_i W_i/k_i
after 150-220 s of CPU was 2.42 over 64 slices, 1.07 over 128 and 0.88 over 256 (1.00 with the switching set's
term), its estimate 0.72-0.77. The earlier measurement at 64, before the fit: on the UR5 at h = 1 ms (1.2x link
masses, margins q = 0.01 rad, qd = 0.05 rad/s, the nominal plant):
over 64 slices of the 2 s period the proved reaching enclosure is within 5 % of its sampled estimate in 10 s,
over the whole hull it stays 3-10x above k after 60 s. A slice is 31 ms, 1/64 of the period: its hull moves
q_d by at most 2π·a/64 = 0.03 rad (a = 0.3 rad), the same order as those margins, so finer slices hardly thinned
them then."""
SWITCHING = True
r"""Whether the import writes ``[operating_range] switching = true`` (`plants.slices`): u's set is each slice's
smooth torque box plus $\hat M(q) Z$, $\lvert z_j \rvert \le h k_j$, the switching's step as the rule takes it
(`gain_rule`), so the k that settles there is the k ``psmc check`` proves; without it the written box holds the step
$\Delta$ as a box, whose need is larger (measured on the Panda at 1 ms: 3x, `proved_gains`)."""
_SET = re.compile(r"^([A-Za-z_][A-Za-z0-9_\-]*)\.(mass)=(.+)$")


class SpecWriteError(PsmcError):
    """A bad option of the import (a --model-set item, the model's joints)."""


def parse_model_set(items: Iterable[str] | None) -> dict[str, dict[str, float]]:
    """["link3.mass=1.2", ...] -> {"link3": {"mass": 1.2}}.

    Args:
        items: The --model-set items, LINK.mass=VALUE (kg) each, or None.

    Returns:
        {link: {"mass": value}}.

    Raises:
        SpecWriteError: An item is malformed or its mass is not a finite number $> 0$ (naming the item).
    """
    out = {}
    for item in items or ():
        match = _SET.match(item.replace(" ", ""))
        if not match:
            raise SpecWriteError(f"--model-set {item!r}: expected LINK.mass=VALUE (kg)")
        try:
            value = float(match.group(3))
        except ValueError:
            raise SpecWriteError(f"--model-set {item!r}: {match.group(3)!r} is not a number") from None
        if not (math.isfinite(value) and value > 0):
            raise SpecWriteError(f"--model-set {item!r}: the mass must be a finite number > 0")
        out.setdefault(match.group(1), {})[match.group(2)] = value
    return out


def _ranges(joint):
    p = joint.prismatic
    lo, hi = (joint.lower, joint.upper) if joint.lower is not None else (-DEFAULT_RANGE[p], DEFAULT_RANGE[p])
    speed = joint.velocity or DEFAULT_SPEED[p]
    return (lo, hi), (-speed, speed), ((-joint.effort, joint.effort) if joint.effort else None)


def joint_limits(model):
    """{"q", "qd"}: the hard limits (n, 2) of ``model``'s joints that the operating set lies within (module docstring)."""
    ranges = [_ranges(j) for j in model.joints]
    return {key: np.array([r[k] for r in ranges], float) for k, key in enumerate(("q", "qd"))}


def initial_state(reference, names, q_limits):
    r"""[initial]: q0 = the reference at t = 0 (the Reference FMU's formulas, `tube.evaluate`), at
    rest ($\dot q_0 = 0$); SpecWriteError naming the joint when q0 lies outside its limits ``q_limits``
    ((lo, hi) per joint), where the Plant would start against its stops."""
    q0 = tube.evaluate(tube.parameters(reference, len(names)), [0.0])[0][:, 0]
    for name, x, (lo, hi) in zip(names, q0, q_limits):
        if not lo <= x <= hi:
            raise SpecWriteError(f"[initial] q0 of joint {name!r} = {x:g} (the reference at t = 0) lies outside its "
                                 f"limits [{lo:g}, {hi:g}]")
    return {"q0": [float(x) for x in q0], "qd0": [0.0] * len(names)}


def set_bandwidth(data, estimate, scale, coupling=1.0):
    r"""data["controller"]'s gains for the bandwidth scale $\sigma$ = ``scale`` and the coupling scale
    $\gamma$ = ``coupling`` (k = K) and the proxy p0 that holds the arm with its P; returns data."""
    ctrl = data["controller"]
    ctrl.update(gains(estimate, data["operating_range"]["q"], ctrl["sample_time"], scale, coupling))
    ctrl["p0"] = holding_proxy(estimate, data["initial"]["q0"], ctrl["P"])
    return data


@dataclass
class TubeInputs:
    r"""What the u tube and k are computed from: the model, the plant set, the margins, the
    reference's samples, the hard u limits, the torques the u box must hold, and the reaching
    need. ``reaching(inputs, u_box, c2, D)`` -> W (n,), the need $W_i = \sup \lvert ((C_2 + J_2) d)_i \rvert$ on the
    tube (``boxes``: q and $\dot q$ (n, 2) each; ``u_box`` (n, 2)) over the plant set of
    ``uncertainty``: the sampled lower estimate `tube_bounds.sampled_need` by default; a proved
    upper bound with the same signature is swapped in by passing it to `tube_inputs`."""
    estimate: object
    plants: list
    margins: tube.Margins
    limits: dict
    points: np.ndarray          # (n, m): the holds at t = 0 (ĝ(q0) and each plant's g(q0))
    spread: np.ndarray          # (n,): max |τ_plant − τ̂| along the reference
    states: tuple = ()          # (q, q̇) sampled on the tube
    boxes: tuple = ()           # the tube's q and q̇ boxes, (n, 2) each
    uncertainty: tube_bounds.Uncertainty = tube_bounds.Uncertainty()
    reaching: object = tube_bounds.sampled_need
    slicing: tube_bounds.Slicing | None = None   # the tube's slices (``[operating_range] slices``), or None
    switching: bool = False     # ``[operating_range] switching``: u's set is the smooth box + M̂(q)·Z (`written_step`)


def tube_inputs(data, model, estimate, uncertainty, margins, limits, reaching=tube_bounds.sampled_need):
    """The `TubeInputs` of a spec's data (its reference, q0 and [operating_range] q, qd);
    ``reaching`` the need W's function (`TubeInputs`)."""
    n = model.n
    plants = tube_bounds.plant_set(model, uncertainty)
    _, q_d, qd_d, qdd_d = tube.reference_hull(data["reference"], n)
    q0 = np.asarray(data["initial"]["q0"], float)
    points = np.stack([gravity(m, Data(m), q0) for m in [estimate, *plants]], axis=1)
    spread = tube_bounds.torque_spread(estimate, plants, q_d, qd_d, qdd_d)
    boxes = (data["operating_range"]["q"], data["operating_range"]["qd"])
    count = data["operating_range"].get("slices")
    switching = bool(data["operating_range"].get("switching", False))
    if count is None:
        return TubeInputs(estimate, plants, margins, limits, points, spread, tube_bounds.tube_states(*boxes, (q_d, qd_d)),
                          boxes, uncertainty, reaching, switching=switching)
    slicing = tube_bounds.Slicing(count, data["reference"], tube_bounds.inverse(estimate), points[:, :2],
                                  *(np.asarray(b, float) for b in boxes))
    states, index = tube_bounds.slice_states(slicing)
    return TubeInputs(estimate, plants, margins, limits, points, spread, states, boxes, uncertainty, reaching,
                      replace(slicing, index=index), switching)


def written_step(inputs, swing):
    r"""The step the written u box holds: ``swing`` ($\Delta$, gain_rule.swing), or 0 with ``inputs.switching``,
    where the spec's ``[operating_range] switching = true`` states the step as $\hat M(q) z$, $\lvert z_j \rvert
    \le h k_j$, beside the smooth box (`plants.slices`)."""
    return np.zeros_like(np.asarray(swing, float)) if inputs.switching else swing


def u_tube(data, inputs, swing, relative=None):
    r"""The tube's u box (n, 2): the model's torque along the reference and the start's holds $\pm$
    ($u \max \lvert u_{\mathrm{ref}} \rvert$ + the plants' spread + ``swing``, the switching's step
    $\Delta = h \max_q \sum_j \lvert \hat M_{ij} \rvert k_j$,
    which holds both the first sample's step from the hold and the chatter amplitude $a \le \Delta$:
    gain_rule), within the effort limits. ``relative`` replaces the margin u (0: unclipped)."""
    margins = inputs.margins if relative is None else replace(inputs.margins, u=relative)
    found = tube.operating_set(data["reference"], len(data["q"]), tube_bounds.inverse(inputs.estimate), margins,
                               None if relative is not None else inputs.limits, need=inputs.spread + swing,
                               points=inputs.points)
    return found["u"]


def torque_fits(data, inputs, swing, lam_h):
    r"""The torque the loop needs lies within the effort limits (gain_rule): the model's along the
    reference and the start's holds $\pm$ (the plants' spread + the chatter amplitude
    $a = (1 + \lambda h)/2 \cdot$ ``swing``), and the first step from the model's hold $\hat g(q_0) \pm$ ``swing``."""
    need = u_tube(data, inputs, 0.5 * (1.0 + lam_h) * swing, relative=0.0)
    hold = inputs.points[:, 0]
    lo, hi = np.asarray(data["actuator"]["u_min"], float), np.asarray(data["actuator"]["u_max"], float)
    return bool(np.all((lo <= need[:, 0]) & (need[:, 1] <= hi) & (lo <= hold - swing) & (hold + swing <= hi)))


def settle(data, inputs):
    r"""k and the switching's step $\Delta$ (gain_rule.swing) of the gains in ``data`` to a fixed point of
    $k = K_{\mathrm{MARGIN}} (W + h X k)$: W the need on the smooth u box (the tube without $\Delta$), X the
    switching's own coupling (`tube_bounds.chatter_coupling`), until k grows by less than SETTLED (at
    most FIXED_POINT rounds). Returns (k, $\Delta$, fits): fits is False when the torque with that chatter
    leaves the effort limits (`torque_fits`; $\Delta$ only grows over the rounds) or k did not settle (the
    spectral radius of $K_{\mathrm{MARGIN}} h X$ is not below 1)."""
    ctrl = data["controller"]
    q_r, h = data["operating_range"]["q"], ctrl["sample_time"]
    lam_h = np.asarray(ctrl["lambda"], float) * h
    need = np.asarray(inputs.reaching(inputs, u_tube(data, inputs, np.zeros(len(data["q"]))), ctrl["c2"], ctrl["D"]), float)
    coupling = h * tube_bounds.sampled_coupling(inputs, ctrl["c2"], ctrl["D"])
    k = np.asarray(switching_gains(need))
    for _ in range(FIXED_POINT):
        step = swing(inputs.estimate, q_r, k, h)
        if not torque_fits(data, inputs, step, lam_h):
            return k, step, False
        before, k = k, np.asarray(switching_gains(need + coupling @ k))
        if np.all(k <= (1.0 + SETTLED) * before):
            step = swing(inputs.estimate, q_r, k, h)
            return k, step, torque_fits(data, inputs, step, lam_h)
    return k, swing(inputs.estimate, q_r, k, h), False


def choose_gains(data: dict[str, Any], inputs: TubeInputs, start: int = 0) -> int:
    r"""Set ``data["controller"]``'s gains and ``data["operating_range"]["u"]`` by the rule.

    For $(\sigma, \gamma)$ in BANDWIDTHS from the index ``start`` on, the gains for them, then k and the u box to
    a fixed point (`settle`), until the torque tube with that chatter fits the effort limits
    (`torque_fits`; the last pair otherwise).

    Args:
        data: The spec's data (`spec_data`), changed in place.
        inputs: What the u tube and k are computed from.
        start: The index in BANDWIDTHS of the first pair tried (`proved_gains.choose_proved_gains`
            passes the one after a pair whose proved k did not fit).

    Returns:
        The index in BANDWIDTHS of the pair chosen.
    """
    ctrl = data["controller"]
    index = start = min(start, len(BANDWIDTHS) - 1)
    for index in range(start, len(BANDWIDTHS)):
        set_bandwidth(data, inputs.estimate, *BANDWIDTHS[index])
        k, step, fits = settle(data, inputs)
        ctrl["k"] = [float(x) for x in k]
        data["operating_range"]["u"] = [list(map(float, r)) for r in u_tube(data, inputs, written_step(inputs, step))]
        if fits:
            break
    return index


def tube_comment(margins, uncertainty):
    """The spec's header lines that state the operating set's rule, its margins and the uncertainty."""
    step = ("), with the start's hold; within the limits. switching = true: u's set is\n"
            "that box + M̂(q)·z with |z_j| <= h·k_j, the switching's step (psmc_cosim/plants/slices.py).\n" if SWITCHING else
            " + the switching's step h·Σ|M̂|k), with the start's hold; within\nthe limits. ")
    return ("[operating_range] is the reference's tube (psmc_cosim/plants/tube.py): q = the span of q_d ± q,\n"
            "qd = the span of qd_d ± qd, u = the hull of the model's torque along the reference ± (u·max|u_ref|\n"
            f"+ the uncertain plants' extra torque{step}slices = N cuts it in N time slices of the period: the operating\n"
            "set is the union of their boxes, each the reference's hull over its slice ± the same margins.\n"
            f"{tube.margins_line(margins)}\n"
            f"uncertainty: {uncertainty.text()}   (the plant's body masses and inertias ± mass, a payload of 0..payload kg\n"
            "on the last body: the rule's k covers every plant of that set; the spec itself holds the nominal plant)")


def _name(model):
    text = re.sub(r"[^A-Za-z0-9]", "", model.name) or "Robot"
    text = text[0].upper() + text[1:]
    return (text if text[0].isalpha() else "Robot" + text)[:32]


def spec_data(model: Model, urdf_text: str, *, step: float, model_model: Model | None = None,
              model_set: dict[str, dict[str, float]] | None = None, model_urdf: str | None = None,
              lock_branches: bool = False, margins: tube.Margins | None = None) -> dict[str, Any]:
    """The spec as a plain dict.

    [operating_range] q and qd are the reference's tube with ``margins`` within the URDF's limits
    (u: `choose_gains` sets it with k).

    Args:
        model: The true robot (the plant).
        urdf_text: The path written into ``[plant] urdf`` (relative to the spec's folder).
        step: The sample time h [s].
        model_model: The controller's model (None: ``model``); the gains are computed from it.
        model_set: The parsed --model-set (`parse_model_set`), or None.
        model_urdf: The path written into ``[model] urdf`` (None: ``urdf_text``).
        lock_branches: Whether the plant holds the joints off the base-to-tip chain at $q = 0$ (`urdf.load`).
        margins: The tube's margins (None: ROBOT_MARGINS).

    Returns:
        The spec's tables as nested dicts and lists (`to_toml` writes it).

    Raises:
        SpecWriteError: The controller's model has other joints than the plant.
    """
    estimate = model_model or model
    if estimate.names != model.names:
        raise SpecWriteError(f"the controller's model has the joints {estimate.names}, the plant {model.names}")
    ranges = [_ranges(j) for j in model.joints]
    q_r, qd_r, u_r = (list(x) for x in zip(*ranges))
    reference = {"shape": "sine", "period": [PERIOD] * model.n, "amplitude": [], "offset": [],
                 "phase": [-math.pi / 2] * model.n}
    for joint, (lo, hi), (_, vmax) in zip(model.joints, q_r, qd_r):
        amp = min(0.2 * (hi - lo) / 2, MAX_AMPLITUDE[joint.prismatic], 0.5 * vmax * PERIOD / (2 * math.pi))
        reference["amplitude"].append(amp)
        reference["offset"].append(0.5 * (lo + hi))
    data = {
        "name": _name(model),
        "description": f"{model.name} from {Path(model.source).name}: {model.n} joints, {model.base} to {model.tip}",
        "q": list(model.names),
        "units": {key: [UNITS[j.prismatic][k] for j in model.joints] for k, key in enumerate(("q", "qd", "u"))},
        "plant": {"urdf": urdf_text, "base": model.base, "tip": model.tip, "gravity": [float(g) for g in model.gravity],
                  **({"lock_branches": True} if lock_branches else {})},
        "model": {"urdf": model_urdf or urdf_text,
                  "set": {f"{link}.{key}": value for link, changes in (model_set or {}).items() for key, value in changes.items()}},
        "operating_range": {**{k: [list(map(float, r)) for r in box] for k, box in
                               tube.operating_set(reference, model.n, margins=margins or ROBOT_MARGINS,
                                                  limits={"q": q_r, "qd": qd_r}).items() if k in ("q", "qd")},
                            "slices": SLICES, "switching": SWITCHING},
        "reference": reference,
        "initial": initial_state(reference, model.names, q_r),
        "controller": {"sample_time": step},
    }
    set_bandwidth(data, estimate, 1.0)
    data["actuator"] = {"u_min": [u[0] if u else -math.inf for u in u_r], "u_max": [u[1] if u else math.inf for u in u_r]}
    return data


def _value(x):
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, str):
        return '"' + x.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(x, int | np.integer):
        return str(int(x))
    if isinstance(x, float | np.floating):
        x = float(x)
        return ("inf" if x > 0 else "-inf") if math.isinf(x) else repr(x)
    if isinstance(x, list | tuple):
        return "[" + ", ".join(_value(v) for v in x) + "]"
    if isinstance(x, dict):
        return "{" + ", ".join(f"{_value(k)} = {_value(v)}" for k, v in x.items()) + "}"
    raise TypeError(f"no TOML for {type(x).__name__}")


def to_toml(data: dict[str, Any], header: str = "") -> str:
    r"""TOML text of ``data``: top-level scalars first, then one [table] per dict.

    Values are exact: floats by repr, $\pm\infty$ as TOML's inf.

    Args:
        data: The spec's data (`spec_data`).
        header: Comment lines put first (each prefixed with ``#``).

    Returns:
        The TOML text, ending with a newline.
    """
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    lines += [f"{k} = {_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for key, table in data.items():
        if isinstance(table, dict):
            lines += ["", f"[{key}]"] + [f"{k if re.match(r'^[A-Za-z0-9_-]+$', k) else _value(k)} = {_value(v)}"
                                          for k, v in table.items()]
    return "\n".join(lines) + "\n"
