"""benchmarks/bench_proofs.spec_tube: the plant-spec guide's [operating_range] rule for a hand-written spec,
and examples/plants/arm3.toml written with it.

Hand-worked for arm3 (references offset a + a·sin(2πt/4 − π/2), a = (0.3, 0.2, 0.15), default margins
q=0.05, qd=0.2, u=0.3): q ∈ [−0.05, 2a + 0.05], q̇ ∈ ±(2π·a/4 + 0.2) = ±(0.67124, 0.51416, 0.43562). The
u box holds the first step's u = 0 (the proxy starts at the plant) and the torque that holds the arm at
q0 = 0 (stretched out horizontally): shoulder g·(m1·lc1 + m2·(l1 + lc2) + m3·(l1 + l2 + lc3)) = 9.81·2.39 =
23.4459 for the plant (m3 = 0.8), 9.81·2.6 = 25.506 for the model (m̂3 = 1); wrist g·m3·lc3 = 1.1772 and 1.4715.
"""
from __future__ import annotations

import math
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_proofs import spec_tube  # noqa: E402

from psmc_cosim.plants.load import load  # noqa: E402

ARM3 = ROOT / "examples" / "plants" / "arm3.toml"


def test_the_tube_of_arm3_is_the_hand_worked_box():
    box = spec_tube(load(ARM3))
    a = np.array([0.3, 0.2, 0.15])
    np.testing.assert_allclose(box["q"], np.stack([np.full(3, -0.05), 2 * a + 0.05], axis=1), atol=1e-12)
    v = 2 * math.pi * a / 4 + 0.2
    np.testing.assert_allclose(box["qd"], np.stack([-v, v], axis=1), rtol=1e-9)
    u = box["u"]
    for i, held in ((0, (23.4459, 25.506)), (2, (1.1772, 1.4715))):
        assert u[i, 0] < 0.0 < u[i, 1]                              # the first step's u = 0
        assert u[i, 0] < min(held) and max(held) < u[i, 1]          # both forms' hold at q0
    assert np.all(u[:, 1] <= 60.0) and np.all(u[:, 0] >= -60.0)     # cut to the actuator limits


def test_arm3_spec_range_is_its_tube_rounded_outward():
    spec = load(ARM3)
    box = spec_tube(spec)
    for key in ("q", "qd", "u"):
        written, rule = np.asarray(spec.ranges[key], float), np.asarray(box[key], float)
        assert np.all(written[:, 0] <= rule[:, 0]) and np.all(written[:, 1] >= rule[:, 1]), key
        assert np.all(np.abs(written - rule) <= 1e-3 + 1e-12), key
