"""The one recursion's recordings (psmc_cosim.robots.tape, recordings): the C they emit is the C
of before the unification, byte for byte; replayed with floats they give the compiled C's numbers
bit for bit; replayed with complex numbers (complex-step derivatives, an independent method) and
with dual numbers they give the recorded partials; numpy arrays replay many states at once."""
from __future__ import annotations

import cmath
import hashlib
import importlib.metadata
from pathlib import Path

import harness
import numpy as np
import pytest

from psmc_cosim.robots import codegen_c, dynamics, recordings, urdf
from psmc_cosim.robots.tape import DUAL_OPS, NUMPY_OPS, Dual, Ops, Recording, Tape, replay, sin

ARM3 = Path(__file__).parent / "arm3.urdf"
# sha256 of the generated C after its first line (which names the URDF's absolute path), as the
# three recursions of before the unification (numpy, generic scalars, C loops) wrote it
BEFORE = {("arm3", "plant"): "bbe2d15414d9ee03eca32ff4885091b8b9f71d0c348b70f7ec9f84eb08618316",
          ("arm3", "model"): "48ed45206bbae4defb09fbe97efddec632c996c95abc97ecaeb0f18782414450",
          ("double_pendulum", "plant"): "9b68d3748a6a92499bbcf64f33087a8ea5255c1c075619e333351e061945a2f8",
          ("double_pendulum", "model"): "969ad0daaed1f045189b0c018679951d6e672a5ab48292dca0e10b936ed60a0b"}


def pendulum():
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (the test extra)")
    return Path(dist.locate_file(next(f for f in dist.files if f.name == "double_pendulum.urdf")))


def states(n, count, seed):
    return np.random.default_rng(seed).uniform(-3.0, 3.0, (count, 2, n))


@pytest.mark.parametrize("name", ["arm3", "double_pendulum"])
def test_generated_c_is_the_c_of_before(name):
    model = urdf.load(ARM3 if name == "arm3" else pendulum())
    for side, text in (("plant", codegen_c.plant_dynamics_c(model)), ("model", codegen_c.plant_model_c(model))):
        body = text.split("\n", 1)[1]
        assert hashlib.sha256(body.encode()).hexdigest() == BEFORE[(name, side)], side


@pytest.fixture(scope="module")
def arm3(tmp_path_factory):
    model = urdf.load(ARM3, overrides={"link3": {"mass": 1.08}})
    return model, harness.compile_shared(tmp_path_factory.mktemp("arm3"), model)


def test_float_replay_is_the_compiled_c(arm3):
    """At 300 random states the replays (dynamics.mass_and_bias, dynamics.partials) equal the
    compiled plant_dynamics and plant_model_eval exactly: the same IEEE operations in the same order."""
    model, lib = arm3
    data, n = dynamics.Data(model), model.n
    for q, qd in states(n, 300, 7):
        c_plant, c_model = lib.dynamics(q, qd), lib.model(q, qd)
        M, h = dynamics.mass_and_bias(model, data, q, qd)
        np.testing.assert_array_equal(M, c_plant["A"])
        np.testing.assert_array_equal(-h, c_plant["f"])
        h, M, dh_dq, dh_dqd, dM_dq = dynamics.partials(model, data, q, qd)
        for value, key in ((M, "A"), (-h, "f"), (-dh_dq, "df_dx1"), (-dh_dqd, "df_dx2"), (dM_dq, "dA_dx1")):
            np.testing.assert_array_equal(value, c_model[key], err_msg=key)


def _unpack(out, n):
    """(M, f) of a plant_dynamics replay as object arrays (n, n) and (n,) of whatever the scalars are."""
    M, f = np.empty((n, n), dtype=object), np.empty(n, dtype=object)
    for i in range(n):
        f[i] = out[f"out->f[{i}]"]
        for k in range(n):
            M[i, k] = out[f"out->A[{i * n + k}]"]
    return M, f


def test_complex_step_gives_the_recorded_partials(arm3):
    """The plant's recording replayed on complex numbers at q + iδ·e_j (δ = 1e-30): Im/δ is the
    derivative without cancellation, and equals the forward-mode partials of the controller's
    recording within 1e-13 relative."""
    model, _ = arm3
    recording, data, n, delta = recordings.plant_dynamics(model), dynamics.Data(model), model.n, 1e-30
    complex_ops = Ops(sin=cmath.sin, cos=cmath.cos, const=complex)
    for q, qd in states(n, 20, 8):
        h, _, dh_dq, dh_dqd, dM_dq = dynamics.partials(model, data, q, qd)
        for j in range(n):
            step = 1j * delta * np.eye(n)[j]
            M, f = _unpack(replay(recording, recordings.inputs(q=q + step, qd=qd), complex_ops), n)
            assert np.max(np.abs(M.astype(complex).imag / delta - dM_dq[j])) <= 1e-13 * np.max(np.abs(dM_dq))
            assert np.max(np.abs(-f.astype(complex).imag / delta - dh_dq[:, j])) <= 1e-13 * np.max(np.abs(dh_dq))
            _, f = _unpack(replay(recording, recordings.inputs(q=q, qd=qd + step), complex_ops), n)
            assert np.max(np.abs(-f.astype(complex).imag / delta - dh_dqd[:, j])) <= 1e-13 * np.max(np.abs(dh_dqd))


def test_dual_replay_gives_the_recorded_partials_exactly(arm3):
    """`DUAL_OPS` on the plant's recording, one pass with 2n tangents (e_j on q_j, e_{n+j} on
    q̇_j), gives the same numbers as the n + n recorded passes of the controller's recording."""
    model, _ = arm3
    data, n = dynamics.Data(model), model.n
    seeds = np.eye(2 * n)
    for q, qd in states(n, 20, 9):
        duals = recordings.inputs(q=[Dual(float(x), seeds[i]) for i, x in enumerate(q)],
                                  qd=[Dual(float(x), seeds[n + i]) for i, x in enumerate(qd)])
        M, f = _unpack(replay(recordings.plant_dynamics(model), duals, DUAL_OPS), n)
        h, M_value, dh_dq, dh_dqd, dM_dq = dynamics.partials(model, data, q, qd)
        value = np.vectorize(lambda x: x.v if isinstance(x, Dual) else x, otypes=[float])
        tangent = np.array([[x.d if isinstance(x, Dual) else np.zeros(2 * n) for x in row] for row in [*M, f]])
        np.testing.assert_array_equal(value(f), -h)
        np.testing.assert_array_equal(tangent[n, :, :n], -dh_dq)         # (M's n rows, then f)
        np.testing.assert_array_equal(tangent[n, :, n:], -dh_dqd)
        np.testing.assert_array_equal(value(M), M_value)
        np.testing.assert_array_equal(np.moveaxis(tangent[:n, :, :n], 2, 0), dM_dq)


def test_numpy_replay_runs_many_states_at_once(arm3):
    """`NUMPY_OPS` with arrays of 100 states: each state's M and h within 1e-15 relative of its
    own float replay (numpy's sin may differ from math's in the last bit)."""
    model, _ = arm3
    data, n = dynamics.Data(model), model.n
    q, qd = np.moveaxis(states(n, 100, 10), 0, -1)          # (n, 100) each
    M, f = _unpack(replay(recordings.plant_dynamics(model), recordings.inputs(q=q, qd=qd), NUMPY_OPS), n)
    M, f = (np.array([np.broadcast_to(x, 100) for x in a.ravel()]).reshape(a.shape + (100,)) for a in (M, f))  # constants too
    for k in range(100):
        M1, h1 = dynamics.mass_and_bias(model, data, q[:, k], qd[:, k])
        np.testing.assert_allclose(M[..., k], M1, rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(-f[:, k], h1, rtol=1e-15, atol=1e-15)


def test_tape_folds_shares_and_replays_only_what_an_output_needs():
    tape = Tape()
    x, y = tape.input("x[0]"), tape.input("x[1]")
    assert x * 1.0 is x and (x * 0.0).const == 0.0 and x + 0.0 is x and (tape.lift(2.0) * 3.0).const == 6.0
    a, b = x * y, y * x                       # hash-consed: one statement
    assert a.index == b.index
    recording = Recording(tape, {"u": a + sin(x), "w": -y, "k": 2.5})
    out = replay(recording, {"x[0]": 0.5, "x[1]": -2.0})
    assert out == {"u": 0.5 * -2.0 + np.sin(0.5), "w": 2.0, "k": 2.5}
    program = recording.program(["w"])       # dead code: w needs y only
    assert program.inputs == ("x[1]",) and len(program.steps) == 1
    assert replay(recording, {"x[1]": 3.0}, names=["w"]) == {"w": -3.0}
    lines, count = recording.emit()
    assert count == len(recording.program().steps) + 2 and lines[-1] == "    k = 2.5;"


def test_data_refuses_another_model():
    model, other = urdf.load(ARM3), urdf.load(ARM3)
    with pytest.raises(ValueError, match="belongs to the chain"):
        dynamics.crba(other, dynamics.Data(model), np.zeros(3))


class Strict:
    """A scalar type that knows nothing but itself: + - * of two Stricts (as an interval type
    might be), so that a replay that mixed it with a float would fail."""
    __slots__ = ("x",)

    def __init__(self, x):
        self.x = x

    def _other(self, o):
        if not isinstance(o, Strict):
            raise TypeError(f"Strict mixed with {type(o).__name__}")
        return o.x

    def __add__(self, o):
        return Strict(self.x + self._other(o))

    def __sub__(self, o):
        return Strict(self.x - self._other(o))

    def __mul__(self, o):
        return Strict(self.x * self._other(o))


def test_a_scalar_type_plugs_in_through_ops_alone():
    """A type with only + - * among its own values, and an Ops of its sin, cos and const, replays
    both recordings to the float replay's numbers."""
    import math

    model = urdf.load(ARM3)
    ops = Ops(sin=lambda a: Strict(math.sin(a.x)), cos=lambda a: Strict(math.cos(a.x)), const=Strict)
    q, qd = states(model.n, 1, 11)[0]
    for record, names in ((recordings.plant_dynamics, ("q", "qd")), (recordings.plant_model, ("x1", "x2"))):
        strict = replay(record(model), recordings.inputs(**{names[0]: map(Strict, q), names[1]: map(Strict, qd)}), ops)
        floats = replay(record(model), recordings.inputs(**{names[0]: q, names[1]: qd}))
        assert {k: v.x for k, v in strict.items()} == floats
