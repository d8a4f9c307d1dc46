r"""The import's proved pass (``psmc plant import``'s default; ``--sampled-k`` skips it): k from a proved reaching bound.

`spec_writer.choose_gains` settles $k = K_{\mathrm{MARGIN}} (W^{\mathrm{smooth}} + h X k)$: the need on the u box
without the switching's step, plus that step's own need taken as $\hat M z$ (`gain_rule`). The spec the import
writes states that set (``[operating_range] switching = true``: the smooth box, the step $\hat M(q) z$,
$\lvert z_j \rvert \le h k_j$ beside it), and ``psmc check`` proves over it. No k below the `box_floor` is
written: $k_i \ge K_{\mathrm{MARGIN}} W_i^{\mathrm{sampled}}$ over the `proof_box` (the smooth box, the step's
need $h X k$ added; without the entry the u box that holds its own step Δ as a box, to the fixed point, whose
need was 3.2-3.4 times the settled k's W on the Panda and the Z1 at 1 ms); a (σ, γ) where that floor's chatter
does not fit the effort limits is skipped (`floor_gains`). `prove_gains` then takes one proved pass there:
$W_i^{\mathrm{proved}}$, a rigorous upper bound of $\sup \lvert ((C_2 + J_2) d)_i \rvert$ over the tube's q and
$\dot q$ boxes, that u box (with the entry: plus $\hat M(q) Z$ at the floor's k) and every plant of the stated
uncertainty (`verdicts.robot_sets.proved_reaching_on`, branch and bound within ``budget`` seconds), and per coordinate

- $k_i = K_{\mathrm{MARGIN}} \max(W_i^{\mathrm{proved}}, W_i^{\mathrm{sampled}})$ where the proof gave a finite bound
  within LOOSE times the sample (with the entry raised by $K_{\mathrm{MARGIN}} h X (k - k^{\mathrm{floor}})$ to a fixed
  point, `raise_for_step`: the larger k's step needs more),
- $k_i$ = the floor's $k_i$ where it gave $\infty$ (not bounded in the budget) or a bound above
  LOOSE times the sample (too loose to follow): the fallback, which the import reports with a one-line
  warning (`ProvedPass.warnings`).

In both cases k is at least the settled k. Without the entry the u box is then widened to hold the new
switching step Δ (`gain_rule.swing`); the torque fit is checked once (`spec_writer.torque_fits`); the result
says which coordinates used which bound (`ProvedPass.lines`, the spec's header). W over the widened box is
larger than the proved W over the fixed point's box; K_MARGIN's 25 % covers that step (measured on arm3 at
1 ms: the proved W on the widened box is 0.80-0.91 k; docs/guides/urdf.md), and ``psmc check`` proves it or
says "not proved".
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..verdicts.robot_sets import proved_reaching_on
from ..verdicts.robot_uncertainty import Uncertainty as ProvedUncertainty
from .gain_rule import BANDWIDTHS, K_MARGIN, swing, switching_gains
from .spec_writer import FIXED_POINT, SETTLED, choose_gains, torque_fits, u_tube, written_step
from .tube_bounds import sampled_coupling

PROOF_TRIES = 3
"""The most proved passes `choose_proved_gains` takes (one per bandwidth pair tried)."""
LOOSE = 10.0
"""A proved $W_i$ above LOOSE times the sampled $W_i$ is not used for k (the sampled k is kept, with a warning):
a bound that loose (the UR5's within 60 s: about 1000 times) would give a k whose chatter the plant cannot
follow (measured: the UR5 at 1 ms diverged at t = 3.7 s with k up to 4.8e6), while a tight one is 1.6-2.9 times
the sample on arm3."""
UNCOVERED = ("warning: at every bandwidth pair the switching's step grows the reaching need over the u box as fast as k "
             "grows (no fixed point): the k written does not cover the need over its own u box, so psmc check will "
             "find the reaching condition failing; a smaller --step or the joints' effort limits let it settle")
"""The import's warning when no pair's `proof_box` settled."""
DEFAULT_BUDGET = 60.0
"""[s] of branch and bound for the proved pass (shared by the coordinates): on arm3 at 1 ms the proved
W is 2.7-7x the sample at 15 s, 1.6-2.9x at 60 s (the tighter the bound, the smaller k)."""


@dataclass
class ProvedPass:
    """What the proved pass found: the sampled and proved W (n,), the k written, whether the torque
    with its chatter fits the effort limits, and the coordinates' names."""
    names: list
    sampled: np.ndarray
    proved: np.ndarray
    k: list
    fits: bool
    budget: float
    covered: bool = True      # whether the u box's need settled (`proof_box`): else the k cannot cover its own box

    def used(self):
        """(n,) bool: where the proved W sets k (finite and at most LOOSE times the sampled W)."""
        return usable(self.proved, self.sampled)

    def proved_names(self):
        return [name for name, ok in zip(self.names, self.used()) if ok]

    def sampled_names(self):
        return [name for name, ok in zip(self.names, self.used()) if not ok]

    def lines(self):
        """The header's lines: the rule, which coordinates used which bound, the fit."""
        proved, sampled = self.proved_names(), self.sampled_names()
        out = [f"k (proved, budget {self.budget:g} s): k_i = {K_MARGIN:g}*max(proved W_i, sampled W_i) at the proof's "
               f"u box, where the proof bounds W_i within {LOOSE:g}x the sample; {K_MARGIN:g}*(sampled W_i) there where it does not",
               f"  proved bound: {', '.join(proved) or 'none'}; sampled need (no usable proved bound): {', '.join(sampled) or 'none'}",
               "  W proved / sampled: " + ", ".join(f"{n} {p:.4g}/{s:.4g}" for n, p, s in zip(self.names, self.proved, self.sampled))]
        return out + ["  " + line for line in self.warnings()]

    def warnings(self):
        """The import's one-line warnings (stderr): the coordinates whose k fell back to the sampled
        need, and a chatter that leaves the effort limits."""
        out = []
        if self.sampled_names():
            out.append(f"warning: no proved reaching bound within {LOOSE:g}x the sampled need in the budget {self.budget:g} s "
                       f"for {', '.join(self.sampled_names())}: k from the sampled need there (a lower estimate; a larger "
                       "--budget may prove it)")
        if not self.fits:
            out.append("warning: with this k the torque's chatter leaves the effort limits (the plant will clip it)")
        if not self.covered:
            out.append(UNCOVERED)
        return out


def proof_box(data, inputs):
    """The u box the proof is taken over: the one that holds the switching's step Δ of its own sampled
    need as a box (k = K_MARGIN·W(u box holding Δ(k)) from the settled k, to a fixed point within
    `spec_writer.FIXED_POINT` rounds), so that the proved k widens it little; the settled box when
    that does not settle (the box's need grows as fast as k: the proof could not give a k that fits).
    Returns (box, whether it settled)."""
    ctrl, ranges = data["controller"], data["operating_range"]
    settled = np.asarray(ranges["u"], float)
    if inputs.switching:          # the smooth box: the step is M̂(q)·z beside it (`box_floor`)
        return settled, True
    k = np.asarray(ctrl["k"], float)
    for _ in range(FIXED_POINT):
        box = u_tube(data, inputs, swing(inputs.estimate, ranges["q"], k, ctrl["sample_time"]))
        before, k = k, np.maximum(k, switching_gains(inputs.reaching(inputs, box, ctrl["c2"], ctrl["D"])))
        if np.all(k <= (1.0 + SETTLED) * before):
            return box, True
    return settled, False


def box_floor(data, inputs):
    r"""The k no pass may go below, for ``data``'s settled gains: $k_i = \max(\text{settled } k_i,
    K_{\mathrm{MARGIN}} W_i^{\mathrm{sampled}})$, $W^{\mathrm{sampled}}$ the sampled need (``inputs.reaching``) over the
    `proof_box`, the u box that holds its own switching step: the set the spec writes and ``psmc check``
    takes its lower estimate over (module docstring). Returns (u box, $W^{\mathrm{sampled}}$, k, whether the
    torque with k's chatter fits the effort limits, whether the box settled: `proof_box`)."""
    ctrl = data["controller"]
    u_box, settled = proof_box(data, inputs)
    sampled = np.asarray(inputs.reaching(inputs, u_box, ctrl["c2"], ctrl["D"]), float)
    if inputs.switching:          # the need over the smooth box + M̂(q)·Z: + h·X·k (the settled k's own)
        sampled = sampled + step_coupling(data, inputs) @ np.asarray(ctrl["k"], float)
    k = np.maximum(np.asarray(ctrl["k"], float), switching_gains(sampled))
    return u_box, sampled, k, fits_with(data, inputs, k), settled


def fits_with(data, inputs, k):
    """Whether the torque with the chatter of ``k`` fits the effort limits (`spec_writer.torque_fits`)."""
    ctrl = data["controller"]
    step = swing(inputs.estimate, data["operating_range"]["q"], k, ctrl["sample_time"])
    return torque_fits(data, inputs, step, np.asarray(ctrl["lambda"], float) * ctrl["sample_time"])


def floor_gains(data, inputs, start=0):
    """`spec_writer.choose_gains` from the pair ``start`` of `gain_rule.BANDWIDTHS` on, then the next pairs
    until the `box_floor` fits the effort limits and its box settled (the last pair otherwise): no proof can
    give a k below that floor, and none covers a box whose need grows as fast as k, so such a pair is
    skipped without a proof. Returns (index, `box_floor`)."""
    index = choose_gains(data, inputs, start)
    while True:
        floor = box_floor(data, inputs)
        if (floor[3] and floor[4]) or index == len(BANDWIDTHS) - 1:
            return index, floor
        index = choose_gains(data, inputs, index + 1)


def prove_gains(data, inputs, budget=DEFAULT_BUDGET, floor=None):
    """Raise ``data``'s settled k (after `spec_writer.choose_gains`) to K_MARGIN times the proved reaching
    bound at the `proof_box`, where usable, and to the `box_floor` (``floor``; None: computed here)
    elsewhere (module docstring); set [operating_range] u to hold the new chatter. Returns the `ProvedPass`."""
    ctrl = data["controller"]
    u_box, sampled, least, _, covered = box_floor(data, inputs) if floor is None else floor
    proved = proved_need(inputs, u_box, ctrl, budget, least)
    finite = usable(proved, sampled)
    raised = np.asarray(switching_gains(np.maximum(np.where(finite, proved, 0.0), sampled)), float)
    if inputs.switching:          # the k above ``least`` needs h·X·(k − least) more (`raise_for_step`)
        raised = raise_for_step(raised, least, step_coupling(data, inputs))
    k = np.where(finite, np.maximum(raised, ctrl["k"]), least)
    fits = fits_with(data, inputs, k)
    return ProvedPass(list(data["q"]), sampled, proved, write_k(data, inputs, k), fits, budget, covered)


def proved_need(inputs, u_box, ctrl, budget, k):
    """The proved upper bounds of W_i (n,) over the tube, ``u_box`` (its slices') and the plant set; with
    ``inputs.switching`` over u_box + M̂(q)·Z, |z_j| <= h·``k``_j (`verdicts.switching_set`)."""
    unc = ProvedUncertainty(inputs.uncertainty.mass, inputs.uncertainty.payload)
    step = {"switching": ctrl["sample_time"] * np.asarray(k, float)} if inputs.switching else {}
    return np.asarray(proved_reaching_on(inputs.plants[0], inputs.estimate, *inputs.boxes, u_box, ctrl["c2"], ctrl["D"],
                                         uncertainty=unc, budget=budget, **slice_keyword(inputs, u_box), **step), float)


def step_coupling(data, inputs):
    """h·X (n, n): the need of the switching's step per unit of k (`tube_bounds.chatter_coupling`, sampled)."""
    ctrl = data["controller"]
    return ctrl["sample_time"] * sampled_coupling(inputs, ctrl["c2"], ctrl["D"])


def raise_for_step(raised, least, coupling):
    r"""k with $k = \max(\text{raised}, K_{\mathrm{MARGIN}} (\text{raised}/K_{\mathrm{MARGIN}} + h X (k - \text{least})))$ to a
    fixed point (FIXED_POINT rounds): ``raised`` covers the need at the step of ``least``, and each unit of k above
    it needs ``coupling`` = h·X more (sampled)."""
    raised, least = np.asarray(raised, float), np.asarray(least, float)
    k = raised
    for _ in range(FIXED_POINT):
        k = np.maximum(raised, raised + K_MARGIN * coupling @ np.maximum(k - least, 0.0))
    return k


def slice_keyword(inputs, u_box):
    """{"slices": the tube's `plants.slices.Slices` with the u box ``u_box``} when the import cuts its tube
    (``inputs.slicing``); else {} (the proof over the whole box)."""
    if inputs.slicing is None:
        return {}
    return {"slices": inputs.slicing.boxes(u_box)}


def sampled_gains(data, inputs):
    """``--sampled-k``: `floor_gains` and its k, without a proof; [operating_range] u holds k's chatter.
    Returns (the k written, whether its box settled: else the k cannot cover its own u box)."""
    _, (_, _, k, _, covered) = floor_gains(data, inputs)
    return write_k(data, inputs, k), covered


def write_k(data, inputs, k):
    """Write ``k`` into ``data``'s [controller] and the u box that holds its chatter into [operating_range];
    returns the k written (floats)."""
    ctrl = data["controller"]
    ctrl["k"] = [float(x) for x in k]
    step = swing(inputs.estimate, data["operating_range"]["q"], k, ctrl["sample_time"])
    data["operating_range"]["u"] = [list(map(float, r)) for r in u_tube(data, inputs, written_step(inputs, step))]
    return ctrl["k"]


def usable(proved, sampled):
    """(n,) bool: the proved W that set k: finite and at most LOOSE times the sampled W (module docstring)."""
    proved, sampled = np.asarray(proved, float), np.asarray(sampled, float)
    with np.errstate(invalid="ignore"):
        return np.isfinite(proved) & (proved <= LOOSE * np.maximum(sampled, 0.0))


def choose_proved_gains(data, inputs, budget=DEFAULT_BUDGET, tries=PROOF_TRIES):
    """The import's default gains: `floor_gains` (the sampled rule at the first (σ, γ) of `gain_rule.BANDWIDTHS`
    whose `box_floor` fits), then `prove_gains`; where the proved k's chatter leaves the effort limits, the
    next pair whose floor fits is proved again, at most ``tries`` proofs (σ shrinks only when the chatter
    does not fit). Returns the last `ProvedPass`."""
    index, floor = floor_gains(data, inputs)
    for attempt in range(tries):
        found = prove_gains(data, inputs, budget, floor)
        if found.fits or attempt == tries - 1 or index == len(BANDWIDTHS) - 1:
            return found
        index, floor = floor_gains(data, inputs, index + 1)
    return found
