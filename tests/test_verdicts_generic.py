"""The per-coordinate checks of ``psmc report --plant`` (report/plant_claims.py) on small synthetic
n-DOF inputs: the tracking verdict (max |e1_i| below 1 % of coordinate i's amplitude, every i),
proxy vs plant chattering (C(p_i) > 10 C(q_i), every i), each at the boundary of its
comparison, and the rows of the sliding variable and input section (a coordinate's prefix for
n > 1, the actuator-limits row only for a coordinate with finite limits). Every expected
verdict and text is worked out here from the numbers given. No co-simulation.

benchmarks/mutate_checks.py runs this file with tests/test_verdicts.py."""
import math

import numpy as np
import pandas as pd
import pytest

from psmc_cosim import figures
from psmc_cosim.report import bound_claims, context, plant_claims
from psmc_cosim.report.records import FAILS, HOLDS, Outcome

T = np.linspace(0.0, 2.0, 21)
BASES = ("plant.q", "reference.q_d", "controller.p", "controller.s", "controller.u")


class FakeRun:
    """A run of an n-DOF plant report as the checks read it: its key and its System's values
    (one value per coordinate for a per-coordinate parameter)."""

    def __init__(self, key, values):
        self.key, self.controller, self._values = key, "PSMC", values

    def system(self, quick=False):
        return self._values


class Spec:
    """An n-DOF plant spec as the checks read it: coordinates, units, actuator limits."""

    def __init__(self, n, limits=None):
        self.n, self.coordinates = n, ("shoulder", "elbow", "wrist")[:n]
        self.units = {"q": "rad", "qd": "rad/s", "u": "N m"}
        self.actuator_limits = limits


def outcome(key, n, monitor, diverged_at=None):
    names = [b if n == 1 else f"{b}[{i + 1}]" for b in BASES for i in range(n)]
    frame = pd.DataFrame({c: np.zeros_like(T) for c in names}, index=pd.Index(T, name="time"))
    amplitude = 0.5 if n == 1 else [0.5, 2.0][:n]
    run = FakeRun(key, {"reference.amplitude": amplitude, "controller.k": 100.0})
    return Outcome(run, frame, diverged_at, monitor=dict(monitor))


def ctx_of(n, *outcomes, limits=None):
    return context.Context({o.run.key: o for o in outcomes}, quick=False, spec=Spec(n, limits))


@pytest.fixture(autouse=True)
def no_drawing():
    with figures.deferring() as calls:
        yield calls


def per_coordinate(base, values):
    return {f"{base}[{i + 1}]": v for i, v in enumerate(values)}


# ---------------------------------------------------------------- tracking, n = 2
# Amplitudes 0.5 and 2.0: the bounds are 1 % of each, 0.005 and 0.02 (0.01 * 0.5 and 0.01 * 2.0).
@pytest.mark.parametrize("e,expected", [
    ((0.0025, 0.01), HOLDS),                    # half of each bound
    ((0.01 * 0.5, 0.01), FAILS),                # the shoulder at its bound: not below it
    ((0.0025, 0.01 * 2.0), FAILS),              # the elbow at its bound
    ((math.nextafter(0.01 * 0.5, 0.0), math.nextafter(0.01 * 2.0, 0.0)), HOLDS),  # just below both
    ((0.0025, 0.03), FAILS),                    # the elbow above: one coordinate decides
])
def test_tracking_every_coordinate_below_one_percent_of_its_amplitude(e, expected):
    sine = outcome("sine", 2, per_coordinate("max_error", e))
    k1 = outcome("sine_k1", 2, per_coordinate("max_error", (0.1, 0.1)))
    claim, section = plant_claims.tracking(ctx_of(2, sine, k1))
    assert claim.verdict == expected
    assert len(section.rows) == 3 * 2  # max |e1| with k = 1e5 and k = 1, and their ratio, per coordinate


def test_tracking_names_the_worst_coordinate_relative_to_its_amplitude():
    """e / amplitude: shoulder 0.004 / 0.5 = 0.8 %, elbow 0.01 / 2 = 0.5 %: the shoulder is the worst,
    though its error is the smaller one."""
    sine = outcome("sine", 2, per_coordinate("max_error", (0.004, 0.01)))
    k1 = outcome("sine_k1", 2, per_coordinate("max_error", (0.1, 0.1)))
    claim, _ = plant_claims.tracking(ctx_of(2, sine, k1))
    assert claim.number.startswith("largest 0.8 % of the amplitude (shoulder): ")
    assert claim.verdict == HOLDS


def test_tracking_says_each_coordinate_only_for_n_above_one():
    scalar = context.Context({o.run.key: o for o in (outcome("sine", 1, {"max_error": 1e-4}),
                                                    outcome("sine_k1", 1, {"max_error": 1e-2}))}, quick=False)
    assert scalar.spec is None  # n = 1: the scalar text (0.01 * 0.5 = 0.005 > 1e-4: holds)
    one, _ = plant_claims.tracking(scalar)
    two, _ = plant_claims.tracking(ctx_of(2, outcome("sine", 2, per_coordinate("max_error", (1e-4, 1e-4))),
                                     outcome("sine_k1", 2, per_coordinate("max_error", (0.1, 0.1)))))
    assert one.verdict == two.verdict == HOLDS
    assert "each coordinate" not in one.how and one.how.endswith("t0 = 1.0 s")
    assert two.how.endswith("t0 = 1.0 s, each coordinate")


# ---------------------------------------------------------------- proxy vs plant chattering, n = 2
@pytest.mark.parametrize("ci_p,expected", [
    ((2.75, 2.75), HOLDS),                        # 11 C(q) on both (C(q) = 0.25)
    ((2.5, 2.75), FAILS),                         # the shoulder at 10 C(q) = 2.5 exactly: not above
    ((2.75, 2.5), FAILS),                         # the elbow at 10 C(q)
    ((math.nextafter(2.5, 3.0), math.nextafter(2.5, 3.0)), HOLDS),  # just above 10 C(q) on both
    ((0.25, 2.75), FAILS),                        # the shoulder's proxy no rougher than its plant
])
def test_proxy_chatters_more_than_ten_times_the_plant_on_every_coordinate(ci_p, expected):
    o = outcome("sine", 2, per_coordinate("chattering_p", ci_p) | per_coordinate("chattering_q", (0.25, 0.25)))
    claim, section = plant_claims.proxy_vs_plant_chattering(ctx_of(2, o))
    assert claim.verdict == expected
    assert claim.how.endswith("; k = 100, each coordinate")
    assert [label for label, _ in section.rows] == ["shoulder: chattering index of p", "shoulder: chattering index of q",
                                                    "elbow: chattering index of p", "elbow: chattering index of q"]


def steady_outcome(eps_p, eps_q, h=1e-3):
    """The sine of a 2-coordinate plant report whose Monitor found C(p) = C(q) (the reference's own
    index) and whose every-step steady stretch holds p = q_d + eps_p (-1)^k, q = q_d + eps_q (-1)^k
    about a 2 s sine of 0.3 rad, at step h (the Monitor's window: 100 steps, 101 samples)."""
    t = 0.9 + h * np.arange(501)
    qd = 0.3 * np.sin(np.pi * t)
    flip = (-1.0) ** np.arange(t.size)
    cols = {}
    for i in range(2):
        cols |= {f"reference.q_d[{i + 1}]": qd, f"plant.q[{i + 1}]": qd + eps_q[i] * flip,
                 f"controller.p[{i + 1}]": qd + eps_p[i] * flip}
    o = outcome("sine", 2, per_coordinate("chattering_p", (2.5e-3, 2.5e-3)) | per_coordinate("chattering_q", (2.5e-3, 2.5e-3)))
    o.windows, o.step = [(plant_claims.STEADY, pd.DataFrame(cols, index=pd.Index(t, name="time")))], h
    return o


@pytest.mark.parametrize("eps_p,expected", [((11e-6, 12e-6), HOLDS), ((9e-6, 12e-6), FAILS), ((12e-6, 1e-6), FAILS)])
def test_proxy_chattering_is_measured_with_the_reference_removed_on_the_steady_stretch(eps_p, expected):
    """An alternating +-eps at every step over a moving average of n = 101 samples has the index
    2 eps (1 - 1/n) / h exactly; a sine is linear in the residual, so removing q_d leaves that alone.
    C(q - q_d) = 2e-6 (100/101) / 1e-3 on both coordinates (eps_q = 1e-6); the Monitor's equal C(p),
    C(q) (the sine's own index at that window) would fail every case."""
    o = steady_outcome(eps_p, (1e-6, 1e-6))
    claim, section = plant_claims.proxy_vs_plant_chattering(ctx_of(2, o))
    assert claim.verdict == expected
    c = [2.0 * e * (100 / 101) / 1e-3 for e in (*eps_p, 1e-6)]
    assert claim.number.startswith(f"shoulder: C(p - q_d) = {c[0]:.3g} rad/s, C(q - q_d) = {c[2]:.3g} rad/s; "
                                   f"elbow: C(p - q_d) = {c[1]:.3g} rad/s, C(q - q_d) = {c[2]:.3g} rad/s; q_d removed, "
                                   "every step of t = 0.9-1.4 s, W = 0.1 s: C(q_d) alone is ")
    assert claim.number.endswith("the Monitor's C(p) = 0.0025 rad/s and C(q) = 0.0025 rad/s over the run measure the "
                                 "reference, which a moving average over W does not remove")
    assert ("shoulder: chattering index of p - q_d (steady stretch)", f"{c[0]:.3g} rad/s") in section.rows


def test_proxy_chattering_on_a_diverged_run_fails_without_a_section():
    o = outcome("sine", 2, {"chattering_p": 2.75, "chattering_q": 0.25, "max_error": 0.0}, diverged_at=0.4)
    claim, section = plant_claims.proxy_vs_plant_chattering(ctx_of(2, o))
    assert claim.verdict == FAILS and section is None and claim.number == "diverged at t = 0.4 s"


# ---------------------------------------------------------------- the section of s and u
SURFACE = {"reaching_time": 0.25, "sup_s": 0.5, "min_u": -2.0, "max_u": 3.0}


def surface_rows(n, limits):
    monitor = SURFACE if n == 1 else {f"{k}[{i + 1}]": v for k, v in SURFACE.items() for i in range(n)}
    return plant_claims.surface_and_input(ctx_of(n, outcome("sine", n, monitor), limits=limits)).rows


def test_surface_rows_of_one_coordinate_have_no_prefix():
    rows = surface_rows(1, None)
    assert [label for label, _ in rows] == ["reaching time t_r", "sup |s| after reaching", "u range over the run"]
    assert rows[2][1] == "[-2, 3] N"


@pytest.mark.parametrize("limits,rows_with_limits", [
    (None, {}),                                                         # no limits given
    ([[-math.inf, math.inf], [-5.0, 5.0]], {"elbow": "[-5, 5] N m"}),   # the shoulder unlimited
    ([[-1.0, 1.0], [-5.0, math.inf]], {"shoulder": "[-1, 1] N m"}),     # the elbow limited on one side only
    ([[-1.0, 1.0]], {"shoulder": "[-1, 1] N m"}),                       # fewer rows than coordinates
    ([[-1.0, 1.0], [-5.0, 5.0]], {"shoulder": "[-1, 1] N m", "elbow": "[-5, 5] N m"}),
])
def test_surface_rows_per_coordinate_and_the_finite_actuator_limits(limits, rows_with_limits):
    rows = surface_rows(2, None if limits is None else np.asarray(limits))
    expected = []
    for name in ("shoulder", "elbow"):
        expected += [f"{name}: reaching time t_r", f"{name}: sup |s| after reaching", f"{name}: u range over the run"]
        if name in rows_with_limits:
            expected.append(f"{name}: actuator limits")
    assert [label for label, _ in rows] == expected
    assert {label.split(":")[0]: value for label, value in rows if label.endswith("actuator limits")} == rows_with_limits
    assert dict(rows)["elbow: u range over the run"] == "[-2, 3] N m"


def test_the_plant_reports_claim_on_s_carries_the_section_of_s_and_u():
    """bound_claims.sampled_bound_s is the claim alone (no section, even for a plant spec);
    the plant report's check adds the section of s and u to that same claim."""
    monitor = {f"{k}[{i + 1}]": v for k, v in SURFACE.items() for i in range(2)}
    ctx = ctx_of(2, outcome("sine", 2, monitor))
    ctx.cache[bound_claims.bound_rows] = ([dict(key="sine (shoulder)", holds=True, sup_s=0.5, sampled=1.0),
                                          dict(key="sine (elbow)", holds=False, sup_s=2.0, sampled=1.0)], [])
    ctx.cache[bound_claims.literal_rows] = ([], [])   # no run of the literal surface: nothing said of it
    claim, section = bound_claims.sampled_bound_s(ctx)
    assert section is None and claim.verdict == FAILS
    assert claim.number == "1 of 2 (run, coordinate) rows within B; largest sup |s| / bound: shoulder 0.5, elbow 2"
    plant_claim, plant_section = plant_claims.sampled_bound_s_and_surface(ctx)
    assert plant_claim == claim and plant_section.anchor == "surface-input"
    assert plant_section.rows == plant_claims.surface_and_input(ctx).rows and len(plant_section.rows) == 6
    assert plant_claims.sampled_bound_s_and_surface in plant_claims.GENERIC_CHECKS
    assert bound_claims.sampled_bound_s not in plant_claims.GENERIC_CHECKS
