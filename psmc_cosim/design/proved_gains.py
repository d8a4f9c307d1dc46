r"""The import's proved pass (``psmc plant import``'s default; ``--sampled-k`` skips it): k from a proved reaching bound.

`spec_writer.choose_gains` settles $k = K_{\mathrm{MARGIN}} W$ with W the SAMPLED need on the tube (fast, a
lower estimate of the supremum). `prove_gains` then takes one proved pass at the u box of `proof_box`:
$W_i^{\mathrm{proved}}$, a rigorous upper bound of $\sup \lvert ((C_2 + J_2) d)_i \rvert$ over the tube's q and
$\dot q$ boxes, that u box and every plant of the stated uncertainty
(`verdicts.robot_enclosures.proved_reaching_on`, branch and bound within ``budget`` seconds), and per coordinate

- $k_i = K_{\mathrm{MARGIN}} \max(W_i^{\mathrm{proved}}, W_i^{\mathrm{sampled}})$ where the proof gave a finite bound
  within LOOSE times the sample,
- $k_i$ = the settled $k_i$ where it gave $\infty$ (not bounded in the budget) or a bound above
  LOOSE times the sample (too loose to follow): the fallback, which the import reports with a one-line
  warning (`ProvedPass.warnings`).

$W^{\mathrm{sampled}}$ here is the box's own sampled need (`tube_bounds.sampled_need` over that u box,
the switching's step included as a box), since the proof is over that box too. The u box is then widened
to hold the new switching step Δ (`gain_rule.swing`) and the torque fit is checked once
(`spec_writer.torque_fits`); the result says which coordinates used which bound (`ProvedPass.lines`,
the spec's header). W over the widened box is larger than the proved W over the settled one;
K_MARGIN's 25 % covers that step (measured on arm3 at 1 ms: the proved W on the widened box is
0.80-0.91 k; docs/guides/urdf.md), and ``psmc check`` proves it or says "not proved".
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..verdicts.robot_enclosures import proved_reaching_on
from ..verdicts.robot_uncertainty import Uncertainty as ProvedUncertainty
from .gain_rule import BANDWIDTHS, K_MARGIN, swing, switching_gains
from .spec_writer import FIXED_POINT, SETTLED, choose_gains, torque_fits, u_tube

PROOF_TRIES = 3
"""The most proved passes `choose_proved_gains` takes (one per bandwidth pair tried)."""
LOOSE = 10.0
"""A proved $W_i$ above LOOSE times the sampled $W_i$ is not used for k (the sampled k is kept, with a warning):
a bound that loose (the UR5's within 60 s: about 1000 times) would give a k whose chatter the plant cannot
follow (measured: the UR5 at 1 ms diverged at t = 3.7 s with k up to 4.8e6), while a tight one is 1.6-2.9 times
the sample on arm3."""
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
               "u box, where the proof bounds W_i within {LOOSE:g}x the sample; the sampled k_i where it does not",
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
        return out


def proof_box(data, inputs):
    """The u box the proof is taken over: the one that holds the switching's step Δ of its own sampled
    need as a box (k = K_MARGIN·W(u box holding Δ(k)) from the settled k, to a fixed point within
    `spec_writer.FIXED_POINT` rounds), so that the proved k widens it little; the settled box when
    that does not settle (the box's need grows as fast as k: the proof could not give a k that fits)."""
    ctrl, ranges = data["controller"], data["operating_range"]
    settled = np.asarray(ranges["u"], float)
    k = np.asarray(ctrl["k"], float)
    for _ in range(FIXED_POINT):
        box = u_tube(data, inputs, swing(inputs.estimate, ranges["q"], k, ctrl["sample_time"]))
        before, k = k, np.maximum(k, switching_gains(inputs.reaching(inputs, box, ctrl["c2"], ctrl["D"])))
        if np.all(k <= (1.0 + SETTLED) * before):
            return box
    return settled


def prove_gains(data, inputs, budget=DEFAULT_BUDGET):
    """Raise ``data``'s settled k (after `spec_writer.choose_gains`) to K_MARGIN times the proved reaching
    bound at the `proof_box`, where finite (module docstring); set [operating_range] u to hold the new
    chatter. Returns the `ProvedPass`."""
    ctrl, ranges = data["controller"], data["operating_range"]
    u_box = proof_box(data, inputs)
    sampled = np.asarray(inputs.reaching(inputs, u_box, ctrl["c2"], ctrl["D"]), float)
    unc = ProvedUncertainty(inputs.uncertainty.mass, inputs.uncertainty.payload)
    proved = np.asarray(proved_reaching_on(inputs.plants[0], inputs.estimate, *inputs.boxes, u_box, ctrl["c2"], ctrl["D"],
                                           uncertainty=unc, budget=budget), float)
    finite = usable(proved, sampled)
    raised = np.asarray(switching_gains(np.maximum(np.where(finite, proved, 0.0), sampled)), float)
    k = np.where(finite, np.maximum(raised, ctrl["k"]), ctrl["k"])
    step = swing(inputs.estimate, ranges["q"], k, ctrl["sample_time"])
    fits = torque_fits(data, inputs, step, np.asarray(ctrl["lambda"], float) * ctrl["sample_time"])
    ctrl["k"] = [float(x) for x in k]
    ranges["u"] = [list(map(float, r)) for r in u_tube(data, inputs, step)]
    return ProvedPass(list(data["q"]), sampled, proved, ctrl["k"], fits, budget)


def usable(proved, sampled):
    """(n,) bool: the proved W that set k: finite and at most LOOSE times the sampled W (module docstring)."""
    proved, sampled = np.asarray(proved, float), np.asarray(sampled, float)
    with np.errstate(invalid="ignore"):
        return np.isfinite(proved) & (proved <= LOOSE * np.maximum(sampled, 0.0))


def choose_proved_gains(data, inputs, budget=DEFAULT_BUDGET, tries=PROOF_TRIES):
    """The import's default gains: `spec_writer.choose_gains`, then `prove_gains`; where the proved k's
    chatter leaves the effort limits, the next (σ, γ) of `gain_rule.BANDWIDTHS` that fits is chosen and
    proved again, at most ``tries`` proofs (σ shrinks only when the proved chatter does not fit).
    Returns the last `ProvedPass`."""
    index = choose_gains(data, inputs)
    for attempt in range(tries):
        found = prove_gains(data, inputs, budget)
        if found.fits or attempt == tries - 1 or index == len(BANDWIDTHS) - 1:
            return found
        index = choose_gains(data, inputs, index + 1)
    return found
