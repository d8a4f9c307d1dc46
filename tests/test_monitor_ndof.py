"""The Monitor of n coordinates (N_DOF = 2 and 3, built with a local config.h: tests/local_build.py):
each coordinate is a Monitor of one coordinate fed that coordinate's signals, to the last bit, at
every sample; the shared outputs (samples, divergence, first exit from the box) are the first
over the coordinates; the coupled disturbance term sup_gd_i = max sum_j |c2_i delta_ij + J2_ij| |d_j|
and sup_g_i against a numpy loop."""
import struct

import numpy as np
import pytest
from local_build import MESSAGES, Instance, compile_library, config_h, dims, slots

from psmc_cosim.analysis import metrics
from psmc_cosim.building import build
from psmc_cosim.building.components import load

H, STEPS = 1e-3, 2500
T = np.arange(STEPS) * H
SHAPE = dims("Monitor")
MONITOR = load("Monitor")
INPUTS = [v.name for v in MONITOR.of("input")]
OUTPUTS = [v.name for v in MONITOR.of("output")]
PER_COORDINATE = [name for name in OUTPUTS if SHAPE[name]]
SHARED = {"t0": 0.1, "reach_start": 0.05, "window": 0.4, "band": 0.05, "chatter_window": 0.011, "settle": 0.1,
          "fault_start": 1.5, "fault_end": 1.7}
TOKEN = "{monitor-ndof-test}"


@pytest.fixture(scope="module")
def libraries(tmp_path_factory):
    """{n: (library, {name: slots})} for n = 1 (the build's own config.h), 2 and 3."""
    out = {}
    for n in (1, 2, 3):
        folder = tmp_path_factory.mktemp(f"monitor{n}")
        text = config_h("Monitor", n, TOKEN)
        if n == 1:
            text = build.render(MONITOR, 2)["sources/config.h"].replace(MONITOR.token, TOKEN)
        out[n] = compile_library("Monitor", folder, text), slots("Monitor", n)[1]
    return out


def test_local_config_at_n_1_is_the_builds():
    """The local renderer's value references and table are the build's for n = 1 (so its n = 2 is
    today's layout sized, nothing else)."""
    def body(text):
        return text[text.index("enum {"):text.index("#endif")]

    assert body(config_h("Monitor", 1, MONITOR.token)) == body(build.render(MONITOR, 2)["sources/config.h"])


def _stream(rng, amp, period, phase, square):
    """One coordinate's inputs over T: a reference (square with jumps, or sine), a second-order
    response with overshoot, a sliding variable with sign changes, noise everywhere."""
    wave = np.sin(2 * np.pi * T / period + phase)
    q_d = amp * (np.sign(wave) if square else wave)
    q, v, w = np.zeros(STEPS), 0.0, 2 * np.pi / (0.15 * period)
    for k in range(1, STEPS):  # x'' = w^2 (q_d - x) - 2 zeta w x', zeta = 0.3, Euler
        v += H * (w * w * (q_d[k - 1] - q[k - 1]) - 0.6 * w * v)
        q[k] = q[k - 1] + H * v
    noise = lambda scale: scale * rng.standard_normal(STEPS)  # noqa: E731
    qd = np.gradient(q, H)
    qdd = np.gradient(qd, H)
    u = 3.0 * np.sin(2 * np.pi * T / (0.7 * period)) + noise(0.2) + 2.0 * T
    return dict(e1=q - q_d + noise(1e-3 * amp), s=np.sin(2 * np.pi * 5 * T / period + phase) + noise(0.05), u=u,
                q=q, q_d=q_d, p=q + noise(1e-3), qdd=qdd, qd=qd, fhat1=qdd + noise(0.5), f_smc=u + noise(0.3),
                pd=qd + noise(0.01), f_contact=np.where((T > 0.4 * period) & (T < 0.5 * period), 1.5 + noise(0.1), 0.0),
                u_applied=np.clip(u, -2.0, 2.0), q_meas=q + noise(1e-3), qd_meas=qd + noise(1e-2))


def _streams(square):
    rng = np.random.default_rng(21)
    x = [_stream(rng, 0.8, 0.9, 0.3, square), _stream(rng, 0.5, 0.55, 1.1, square)]
    x[0]["q"] = x[0]["q"] + 60.0 * np.maximum(T - 2.2, 0.0)  # both diverge, coordinate 2 first
    x[1]["q"] = x[1]["q"] + 80.0 * np.maximum(T - 2.0, 0.0)
    return x


def _parameters(x):
    """Per-coordinate parameters, each coordinate's own; the box: u of coordinate 1 leaves it
    after sample 1200 (u has a ramp), qd of coordinate 2 early (at half its largest value)."""
    return [dict(jump_threshold=1e-3, q_limit=3.0, c2=10.0, m_p=1.0, k=50.0, **{"lambda": 2.0}, s_limit=0.9,
                 box_u_high=float(np.max(x[0]["u"][:1200])), box_qd_low=-1e3),
            dict(jump_threshold=2e-3, q_limit=4.0, c2=25.0, m_p=0.5, k=80.0, **{"lambda": 5.0}, s_limit=1.0,
                 box_qd_high=0.5 * float(np.max(x[1]["qd"])), box_q_low=-5.0)]


def _j2(rng, n, coupled):
    """J2 over T, (STEPS, n, n): negative diagonal, off-diagonal 0 unless coupled."""
    j2 = 0.3 * rng.standard_normal((STEPS, n, n)) if coupled else np.zeros((STEPS, n, n))
    for i in range(n):
        j2[:, i, i] = -2.0 - (i + 1) * np.abs(np.sin(3 * T + i))
    return j2


def _run(library, n, params, inputs):
    """Every output at every sample, {name: (STEPS, slots)}; params {name: value or list},
    inputs {name: (STEPS, slots)}."""
    lib, vrs = library
    m = Instance(lib, "Monitor", TOKEN, vrs)
    out = {name: np.empty((STEPS, len(vrs[name]))) for name in OUTPUTS}
    try:
        m.set(SHARED | params)
        m.initialize()
        for k in range(STEPS):
            m.set({name: inputs[name][k] for name in INPUTS})
            for name, x in m.get(OUTPUTS).items():
                out[name][k] = x
            m.fmu.doStep(T[k], H)
    finally:
        m.free()
    return out


def _coordinate_inputs(x, j2):
    return {name: (j2.reshape(STEPS, -1) if name == "dfhat1_dx2" else np.stack([c[name] for c in x], axis=1))
            for name in INPUTS}


def _single(libraries, x, p, j2_diag):
    """The Monitor of one coordinate on stream x with parameters p."""
    inputs = {name: (j2_diag if name == "dfhat1_dx2" else x[name])[:, None] for name in INPUTS}
    return _run(libraries[1], 1, p, inputs)


def _bits(a):
    return np.ascontiguousarray(a).view(np.uint64)


def _both(libraries, square, coupled):
    x, rng = _streams(square), np.random.default_rng(3)
    p, j2 = _parameters(x), _j2(rng, 2, coupled)
    params = {name: [p[0].get(name, MONITOR.variable(name).start), p[1].get(name, MONITOR.variable(name).start)]
              for name in {*p[0], *p[1]}}
    two = _run(libraries[2], 2, params, _coordinate_inputs(x, j2))
    ones = [_single(libraries, x[i], p[i], j2[:, i, i]) for i in range(2)]
    return x, p, j2, two, ones


@pytest.mark.parametrize("coupled", [False, True])
def test_each_coordinate_is_a_monitor_of_one_coordinate_to_the_last_bit(libraries, coupled):
    """Jumps of q_d, faults, noise, box exits and divergence on both coordinates, each with its
    own parameters: every per-coordinate output of the two-coordinate Monitor at every sample is
    the one-coordinate Monitor's on that coordinate's signals (fed J2_ii), bit for bit; coupled:
    all but sup_g and sup_gd, which see the off-diagonal J2_ij."""
    x, _, _, two, ones = _both(libraries, square=True, coupled=coupled)
    assert ones[0]["jumps"][-1, 0] >= 4 and ones[1]["jumps"][-1, 0] >= 6
    assert ones[0]["fault_end_time"][-1, 0] > 0 and ones[0]["recovery_force"][-1, 0] > 0
    coupled_outputs = {"sup_g", "sup_gd"} if coupled else set()
    for name in PER_COORDINATE:
        for i in range(2):
            if name in coupled_outputs:
                assert not np.array_equal(two[name][:, i], ones[i][name][:, 0]), name
            else:
                assert np.array_equal(_bits(two[name][:, i]), _bits(ones[i][name][:, 0])), (name, i)
    np.testing.assert_array_equal(two["samples"][:, 0], np.arange(1, STEPS + 1))


def test_shared_outputs_are_the_first_over_the_coordinates(libraries):
    """diverged_at: the first coordinate past its q_limit (coordinate 2 here, at an earlier time
    than coordinate 1); box_exit_time and box_exit_signal: qd of coordinate 2 (3 * 1 + 2 = 5)."""
    x, p, _, two, ones = _both(libraries, square=True, coupled=False)
    first = [float(T[np.argmax(np.abs(x[i]["q"]) > p[i]["q_limit"])]) for i in range(2)]
    assert 0 < first[1] < first[0]
    assert [o["diverged_at"][-1, 0] for o in ones] == first
    assert two["diverged_at"][-1, 0] == first[1] and two["diverged"][-1, 0] == 1
    before = T < first[1]
    assert np.all(two["diverged"][before, 0] == 0) and np.all(two["diverged_at"][before, 0] == -1.0)
    exits = [o["box_exit_time"][-1, 0] for o in ones]
    assert [o["box_exit_signal"][-1, 0] for o in ones] == [3, 2]  # u of coordinate 1, qd of coordinate 2
    assert 0 < exits[1] < exits[0]
    assert (two["box_exit_time"][-1, 0], two["box_exit_signal"][-1, 0]) == (exits[1], 5)
    np.testing.assert_array_equal(two["box_exit_time"][:, 0], ones[1]["box_exit_time"][:, 0])
    np.testing.assert_array_equal(two["box_exit_signal"][:, 0], np.where(T >= exits[1], 5.0, 0.0))


def _coupled_expected(x, p, j2, n):
    """sup_g_i and sup_gd_i at every sample: numpy, from metrics.reaching_time (one stretch: q_d
    has no jumps); g_i = sum_j |a_ij|, gd_i = sum_j |a_ij| |d_j|, a = diag(c2) + J2, d = qdd - fhat1."""
    a = np.abs(j2 + np.stack([np.diag([p[i]["c2"] for i in range(n)])] * STEPS))
    d = np.abs(np.stack([c["qdd"] - c["fhat1"] for c in x], axis=1))
    g, gd = a[:, :, 0].copy(), a[:, :, 0] * d[:, None, 0]
    for j in range(1, n):
        g, gd = g + a[:, :, j], gd + a[:, :, j] * d[:, None, j]
    sups = {"sup_g": np.zeros((STEPS, n)), "sup_gd": np.zeros((STEPS, n))}
    for i in range(n):
        after = T >= metrics.reaching_time(T, x[i]["s"], SHARED["reach_start"])
        assert after.any() and not after.all()
        sups["sup_g"][:, i] = np.maximum.accumulate(np.where(after, g[:, i], 0.0))
        sups["sup_gd"][:, i] = np.maximum.accumulate(np.where(after, gd[:, i], 0.0))
    return sups


@pytest.mark.parametrize("n", [2, 3])
def test_coupled_disturbance_term_equals_numpy(libraries, n):
    rng = np.random.default_rng(5)
    x = (_streams(square=False) * 2)[:n]
    if n == 3:
        x[2] = _stream(rng, 0.3, 0.7, 2.0, square=False)
    p = (_parameters(x[:2]) + [dict(c2=7.0)])[:n]
    j2 = _j2(rng, n, coupled=True)
    params = {"c2": [pi["c2"] for pi in p], "jump_threshold": [10.0] * n}  # no jumps: one stretch
    two = _run(libraries[n], n, params, _coordinate_inputs(x, j2))
    expected = _coupled_expected(x, p, j2, n)
    for name in ("sup_g", "sup_gd"):
        assert np.array_equal(_bits(two[name]), _bits(expected[name])), name
        assert np.all(expected[name][-1] > 0)
    np.testing.assert_array_equal(two["max_dfhat1_dx2"][-1], [np.max(j2[:, i, i]) for i in range(n)])


def test_a_corrupted_count_of_the_second_coordinate_is_refused(libraries):
    """A serialized state whose second coordinate's jump count (a count that becomes an index)
    is not a whole number: the next outputs fail with the Monitor's message, no crash. The count
    is found by value in the bytes (every 8-byte double equal to it, each corrupted in turn):
    exactly one of them, the committed accumulator's, is checked."""
    x, steps = _streams(square=True), 1000
    p, j2 = _parameters(x), _j2(np.random.default_rng(3), 2, coupled=False)
    params = {name: [p[0].get(name, MONITOR.variable(name).start), p[1].get(name, MONITOR.variable(name).start)]
              for name in {*p[0], *p[1]}}
    inputs = _coordinate_inputs(x, j2)
    lib, vrs = libraries[2]
    source = Instance(lib, "Monitor", TOKEN, vrs, "source")
    source.set(SHARED | params)
    source.initialize()
    for k in range(steps):
        source.set({name: inputs[name][k] for name in INPUTS})
        source.fmu.doStep(T[k], H)
    jumps = source.get(["jumps"])["jumps"]
    data = bytes(source.fmu.serializeFMUstate(source.fmu.getFMUstate()))
    source.free()
    assert jumps[0] != jumps[1] and jumps[1] >= 2
    needle = struct.pack("=d", jumps[1])
    found = [o for o in range(0, len(data) - 7, 8) if data[o:o + 8] == needle]
    refused = 0
    for offset in found:
        probe = Instance(lib, "Monitor", TOKEN, vrs, "probe")
        probe.set(SHARED | params)
        probe.initialize()
        probe.fmu.setFMUstate(probe.fmu.deSerializeFMUstate(data[:offset] + struct.pack("=d", 2.5) + data[offset + 8:]))
        probe.set({name: inputs[name][steps] for name in INPUTS})
        del MESSAGES[:]
        try:
            probe.get(["jumps"])
        except Exception:
            assert MESSAGES == ["Monitor: corrupted running state (counts out of range)."]
            refused += 1
        finally:
            probe.free()
    assert len(found) >= 2 and refused == 1
