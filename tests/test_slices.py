"""plants.slices: the reference's tube cut in time, the spec's ``slices`` entry, the slices' premise,
and the import that writes them.

Hand-worked: a sine q_d = c + A·sin(πt − π/2) = c − A·cos θ (θ = πt, period 2 s), q̇_d = πA·sin θ,
q̈_d = π²A·cos θ. Cut into 4 slices of 0.5 s (θ in quarters of 2π): q_d over them is [c−A, c], [c, c+A],
[c, c+A], [c−A, c]; q̇_d is [0, πA], [0, πA], [−πA, 0], [−πA, 0]. Cut into 3 slices (θ in thirds),
q_d is [c−A, c+A/2], [c+A/2, c+A], [c−A, c+A/2] and q̇_d [0, πA] (the peak at θ = π/2 inside the slice),
[−πA·√3/2, πA·√3/2], [−πA, 0].
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from psmc_cosim.cli import main
from psmc_cosim.plants import spec as plant_spec
from psmc_cosim.plants.load import load
from psmc_cosim.plants.slices import MAX_SLICES, Slices, slice_boxes, slices_of
from psmc_cosim.plants.tube import TubeError
from psmc_cosim.verdicts import premises, slice_premises

ROOT = Path(__file__).resolve().parents[1]
ARM2 = ROOT / "examples" / "plants" / "arm2.toml"
C, A = 0.2, 0.3
SINE = {"shape": "sine", "amplitude": A, "offset": C, "period": 2.0, "phase": -math.pi / 2}
MQ, MV, MU = 0.01, 0.05, 0.5        # the box's margins about the window's hull
U0 = 10.0                           # u_ref = 2·q̈_d + U0: positive, so a box about it need not hold u = 0


def _box(n=1, u=True):
    w = math.pi * A
    out = {"q": np.array([[C - A - MQ, C + A + MQ]] * n), "qd": np.array([[-w - MV, w + MV]] * n), "u": None}
    if u:
        out["u"] = np.array([[U0 - 2 * A * math.pi ** 2 - MU, U0 + 2 * A * math.pi ** 2 + MU]] * n)
    return out


def _u(q, qd, qdd):
    return 2.0 * qdd + U0


def test_four_slices_of_a_sine_are_its_closed_form_hulls_widened_by_the_margins():
    s = slice_boxes(SINE, 1, _box(), 4, _u)
    w, b = math.pi * A, 2 * A * math.pi ** 2
    q = [[C - A, C], [C, C + A], [C, C + A], [C - A, C]]
    qd = [[0, w], [0, w], [-w, 0], [-w, 0]]
    u = np.array([[0, b], [-b, 0], [-b, 0], [0, b]]) + U0      # 2·π²A·cos θ + U0 over each quarter
    np.testing.assert_allclose(s.q[:, 0], np.array(q) + [-MQ, MQ], atol=1e-12)
    np.testing.assert_allclose(s.qd[:, 0], np.array(qd) + [-MV, MV], atol=1e-12)
    np.testing.assert_allclose(s.u[:, 0], u + [-MU, MU], atol=1e-12)
    np.testing.assert_allclose(s.edges, [0, 0.5, 1, 1.5, 2]) and s.window == 2.0


def test_three_slices_hold_the_peak_inside_a_slice():
    s = slice_boxes(SINE, 1, _box(u=False), 3)
    w, r = math.pi * A, math.sqrt(3) / 2
    np.testing.assert_allclose(s.q[:, 0], np.array([[C - A, C + A / 2], [C + A / 2, C + A], [C - A, C + A / 2]]) + [-MQ, MQ],
                               atol=1e-12)
    np.testing.assert_allclose(s.qd[:, 0], np.array([[0, w], [-w * r, w * r], [-w, 0]]) + [-MV, MV], atol=1e-12)
    assert s.u is None


def test_slice_0_holds_the_start_points_and_u_0_the_others_only_their_margin():
    b = 2 * A * math.pi ** 2
    box = _box()
    box["u"] = np.array([[U0 - b - MU, U0 + b + 1.0 + MU]])     # the box holds a hold of U0 + b + 1 at the start
    s = slice_boxes(SINE, 1, box, 4, _u, points=np.array([[U0 + b + 1.0]]))
    assert s.u[0, 0, 1] == pytest.approx(U0 + b + 1.0 + MU)      # slice 0: the hold, widened
    assert s.u[0, 0, 0] == pytest.approx(U0 - MU)                 # its low end: u_ref's (u = 0 lies outside the box)
    np.testing.assert_allclose(s.u[3, 0], [U0 - MU, U0 + b + MU])  # the others: their own hull ± MU
    np.testing.assert_allclose(s.u[1, 0], [U0 - b - MU, U0 + MU])
    box["u"] = np.array([[-1.0, U0 + b + 1.0 + MU]])             # now the box holds u = 0: slice 0 holds it too
    s = slice_boxes(SINE, 1, box, 4, _u, points=np.array([[U0 + b + 1.0]]))
    assert s.u[0, 0, 0] == 0.0
    assert s.u[3, 0, 0] == pytest.approx(U0 - (U0 - b + 1.0))     # the low margin is now U0 − b − (−1)


def test_every_slice_lies_in_the_box_and_their_hull_is_the_box():
    ref = {"shape": "sine", "amplitude": [0.3, 0.1, 0.05], "offset": [0.0, 1.0, -0.5], "period": 1.5,
           "phase": [0.3, -1.0, 2.0]}
    hull_q = np.array([[-0.3, 0.3], [0.9, 1.1], [-0.55, -0.45]])
    v = 2 * math.pi / 1.5 * np.array([0.3, 0.1, 0.05])
    box = {"q": hull_q + [[-0.02, 0.07]], "qd": np.stack([-v - 0.1, v + 0.2], axis=1), "u": None}
    s = slice_boxes(ref, 3, box, 17)
    for key in ("q", "qd"):
        x = getattr(s, key)
        assert np.all(x[..., 0] >= box[key][:, 0] - 1e-15) and np.all(x[..., 1] <= box[key][:, 1] + 1e-15)
        np.testing.assert_allclose(np.stack([x[..., 0].min(0), x[..., 1].max(0)], axis=1), box[key], atol=1e-12)
    assert np.all(s.q[..., 1] - s.q[..., 0] < 0.6 * (box["q"][:, 1] - box["q"][:, 0]))   # and thinner than it


def test_index_takes_t_modulo_the_window():
    s = Slices(np.array([0.0, 0.5, 1.0, 1.5, 2.0]), 2.0, np.zeros((4, 1, 2)), np.zeros((4, 1, 2)), None)
    assert s.index([0.0, 0.49, 0.5, 1.99, 2.0, 2.5, 4.75, -0.1]).tolist() == [0, 0, 1, 3, 0, 1, 1, 3]


@pytest.mark.parametrize("count", [0, -1, 1.5, True, "8", MAX_SLICES + 1])
def test_bad_counts_are_refused(count):
    with pytest.raises(TubeError, match="slices must be a whole number"):
        slice_boxes(SINE, 1, _box(), count)


def test_a_reference_outside_the_box_or_not_periodic_is_refused():
    box = _box()
    box["q"] = np.array([[C + 0.5 * A, C + A + MQ]])    # the first quarter [C − A, C] lies below it
    with pytest.raises(TubeError, match=r"q\[1\] over slice 1 .* lies outside operating_range.q\[1\]"):
        slice_boxes(SINE, 1, box, 4)
    with pytest.raises(TubeError, match="periodic reference"):
        slice_boxes(SINE | {"shape": "gap"}, 1, _box(), 4)


# ---------------------------------------------------------------- the spec's entry
def _arm2(tmp_path, entry, reference=None):
    text = ARM2.read_text().replace("[operating_range]", f"[operating_range]\n{entry}", 1)
    if reference:
        text = text.replace('shape = "sine"', reference, 1)
    path = tmp_path / "arm2.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("entry", ["slices = 0", "slices = -3", "slices = 2.5", "slices = true", 'slices = "64"',
                                   f"slices = {MAX_SLICES + 1}"])
def test_the_reader_refuses_a_bad_slices_entry_naming_the_file_and_entry(tmp_path, entry, capsys):
    path = _arm2(tmp_path, entry)
    with pytest.raises(plant_spec.SpecError, match=rf"{path}: operating_range.slices: must be a whole number in \[1, "):
        load(path)
    assert main(["check", "--plant", str(path), "--no-run"]) == 2
    assert "operating_range.slices" in capsys.readouterr().err


def test_the_reader_refuses_slices_of_a_reference_it_cannot_cut(tmp_path):
    with pytest.raises(plant_spec.SpecError, match="operating_range.slices: slices need a periodic reference"):
        load(_arm2(tmp_path, "slices = 8", 'shape = "gap"'))


def test_a_manipulator_spec_reads_its_slices_with_the_models_torque(tmp_path):
    spec = load(_arm2(tmp_path, "slices = 8"))
    assert spec.slices == 8 and load(ARM2).slices is None and slices_of(load(ARM2)) is None
    s = slices_of(spec)
    assert s.count == 8 and s.u.shape == (8, 2, 2)
    box = spec.ranges["u"]
    assert np.all(s.u[..., 0] >= box[:, 0]) and np.all(s.u[..., 1] <= box[:, 1])
    assert np.all(s.u[..., 1] - s.u[..., 0] < box[:, 1] - box[:, 0])


# ---------------------------------------------------------------- the premise
def test_a_sample_outside_its_slice_fails_the_premise_naming_the_slice_time_and_margin():
    s = slice_boxes(SINE, 1, _box(), 4, _u)
    t = np.array([0.0, 0.25, 0.75, 1.25])
    q = np.array([[C - A, C - 0.1, C + 0.1, C - 0.005]])     # slice 3 holds [C − MQ, C + A + MQ]: the last is inside
    assert slice_premises.slice_exit(s, "q", t, q, 0) is None
    q[0, 2] = C - 0.02                                        # slice 2 holds [C − MQ, C + A + MQ]: outside
    found = slice_premises.slice_exit(s, "q", t, q, 0)
    assert (found.t, found.slice, found.value) == (0.75, 1, C - 0.02) and found.lo == pytest.approx(C - MQ)
    row = {"min_q": -0.2, "max_q": 0.5, "box_exit_q": -1.0, "box_exit_time": -1.0, "box_exit_signal": 0.0,
           "slice_exit_q": found, "reason": ""}
    spec = load(ROOT / "tests" / "plants" / "pendulum.toml")       # q in [-1, 1]: the box held
    p = premises.range_premise(spec, row, "q", slices=s)
    assert p.holds is False and p.at == 0.75
    assert "slice 2 of 4" in p.detail and "t = 0.75 s" in p.detail and "widen operating_range.q" in p.detail
    held = premises.range_premise(spec, row | {"slice_exit_q": None}, "q", slices=s)
    assert held.holds is True and "in its slices' boxes" in held.detail


# ---------------------------------------------------------------- the import
def test_the_import_writes_slices_its_need_is_taken_slice_by_slice_and_its_premise_run_holds(tmp_path, capsys):
    from psmc_cosim.design import spec_writer
    from psmc_cosim.plants import generate

    out = tmp_path / "arm3.toml"
    assert main(["plant", "import", str(ROOT / "tests" / "robots" / "arm3.urdf"), "--out", str(out), "--sampled-k",
                 "--no-premise-run"]) == 0
    assert f"slices = {spec_writer.SLICES}" in out.read_text()
    spec = load(out)
    s = slices_of(spec)
    assert spec.slices == s.count == spec_writer.SLICES
    a, dq = np.asarray(spec.reference["amplitude"], float), spec_writer.ROBOT_MARGINS.q
    widths = s.q[..., 1] - s.q[..., 0]           # q_d moves by at most 2πa/64 in a slice: thin against 2a + 2·δq
    assert np.all(widths <= 2 * math.pi * a / s.count + 2 * dq + 1e-12) and np.all(widths >= 2 * dq - 1e-12)
    import tomllib

    from psmc_cosim.design import tube_bounds
    data = tomllib.loads(out.read_text())
    limits = {"u": np.stack([data["actuator"]["u_min"], data["actuator"]["u_max"]], axis=1)}
    inputs = spec_writer.tube_inputs(data, spec.dynamics.robot, spec.dynamics.robot_model, tube_bounds.Uncertainty(),
                                     spec_writer.ROBOT_MARGINS, limits)
    cut = inputs.slicing.boxes(np.asarray(data["operating_range"]["u"], float))    # the slices the import's need took
    for key in ("q", "qd", "u"):
        np.testing.assert_array_equal(getattr(cut, key), getattr(s, key))          # are the ones the check reads back
    assert set(np.unique(inputs.slicing.index)) == set(range(s.count))
    names = generate.register(spec)
    found = {p.key: p for p in premises.verify(spec, names, {}, spec.sample_time, 4.0)}
    for key in ("range_q", "range_qd"):
        assert found[key].holds is True and "in its slices' boxes" in found[key].detail, found[key].detail
    assert spec.switching         # the import's u set: each slice's box + M̂(q)·Z (tests/test_switching_set.py)
    assert found["range_u"].holds is True and "in its slice's U_j + M̂(q)·Z" in found["range_u"].detail, found["range_u"].detail
    # the traced run (one step at a time) gives the Monitor's numbers of the untraced one, bit for bit
    from psmc_cosim.sweep import runner

    loop = runner.make_loop(premises.loop_system(spec, names, {})[0], 1.0, spec.sample_time, (), premises.NEEDED)
    plain, (traced, samples, times) = runner.run(loop, 0, {}), slice_premises.traced_run(loop)
    assert all(plain[m] == traced[m] or (math.isnan(plain[m]) and math.isnan(traced[m])) for m in loop.metrics)
    assert samples["q"].shape == (3, 1001) and times[-1] == pytest.approx(1.0)


def test_a_run_that_leaves_its_slices_names_the_slice_the_time_and_the_margin(tmp_path):
    """arm3 imported with its model's link3 20 % heavy and a q̇ margin of 5e-4 rad/s: the run leaves its slice;
    the premise names the slice, the time and the import's margin to widen."""
    from psmc_cosim.plants import generate

    out = tmp_path / "arm3.toml"
    assert main(["plant", "import", str(ROOT / "tests" / "robots" / "arm3.urdf"), "--out", str(out), "--sampled-k", "--no-premise-run",
                 "--model-set", "link3.mass=1.08", "--margin", "qd=0.0005"]) == 0
    spec = load(out)
    found = {p.key: p for p in premises.verify(spec, generate.register(spec), {}, spec.sample_time, 1.0)}
    p = found["range_qd"]
    assert p.holds is False and p.at is not None and p.at < 0.1      # the slice's exit, before the box's
    assert re.search(rf"of slice \d+ of {spec.slices} \(t mod 2 s in \[", p.detail) and spec.slices == 256, p.detail
    assert "widen --margin qd of psmc plant import (now 0.0005, absolute)" in p.detail


# ---------------------------------------------------------------- the scalar form
def _with_slices(tmp_path, name, entry="slices = 8"):
    text = (ROOT / "tests" / "plants" / f"{name}.toml").read_text()
    path = tmp_path / f"{name}.toml"
    path.write_text(text.replace("[operating_range]", f"[operating_range]\n{entry}", 1))
    return path


def test_a_scalar_spec_with_slices_checks_as_its_vector_twin(tmp_path, capsys):
    """tests/plants/pendulum.toml and its one-coordinate vector twin, each with slices = 8: the same slices, and
    `psmc check --no-run --json` prints the same verdicts, over the 8 slices (the scalar form refused the entry)."""
    import json

    scalar, vector = (_with_slices(tmp_path, name) for name in ("pendulum", "pendulum_vector"))
    a, b = load(scalar), load(vector)
    assert a.slices == b.slices == 8
    sa, sb = slices_of(a), slices_of(b)
    for key in ("q", "qd", "u"):
        np.testing.assert_array_equal(getattr(sa, key), getattr(sb, key))
    printed = []
    for path in (scalar, vector):
        assert main(["check", "--plant", str(path), "--no-run", "--json", "--k", "200", "--D", "1", "--P", "100"]) == 0
        printed.append(json.loads(capsys.readouterr().out))
    assert printed[0] == printed[1]
    conditions = printed[0]["plant_conditions"]
    assert [c["status"] for c in conditions] == ["proved"] * 5
    assert all(c["detail"].endswith("[over 8 slices of the tube]") for c in conditions if c["key"] != "sampling")


@pytest.mark.parametrize("entry, words", [("slices = 0", "operating_range.slices: must be a whole number in"),
                                          ("slices = 8\nswitching = true", "operating_range.switching: is for robot specs")])
def test_the_scalar_form_refuses_what_the_vector_form_refuses(tmp_path, entry, words):
    with pytest.raises(plant_spec.SpecError, match=words):
        load(_with_slices(tmp_path, "pendulum", entry))


def test_one_check_cuts_the_slices_once(tmp_path, monkeypatch, capsys):
    """`psmc check --plant` with its premise run: the reader's check, the proofs and the premise run share one
    `slices_of` (slice_boxes called once; three times before), and a copy of the spec cuts its own."""
    import dataclasses

    from psmc_cosim.plants import slices

    calls = []
    cut = slices.slice_boxes
    monkeypatch.setattr(slices, "slice_boxes", lambda *a, **k: (calls.append(1), cut(*a, **k))[1])
    path = _with_slices(tmp_path, "pendulum")
    assert main(["check", "--plant", str(path), "--horizon", "2"]) == 0
    assert "over 8 slices of the tube" in capsys.readouterr().out
    assert len(calls) == 1
    spec = load(path)
    assert len(calls) == 2 and slices_of(spec) is slices_of(spec) and len(calls) == 2
    with pytest.raises(ValueError, match="read-only"):
        slices_of(spec).u[0, 0, 0] = 0.0
    copy = dataclasses.replace(spec, reference=spec.reference | {"amplitude": 0.2})
    assert slices_of(copy) is not slices_of(spec) and len(calls) == 3       # not the original's memo
    assert not np.array_equal(slices_of(copy).q, slices_of(spec).q)                 # cut from its own reference
