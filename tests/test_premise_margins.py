"""design.premise_margins: the import's own premise run, and the margins widened where the loop leaves its slices.

Hand-worked: a sine q_d = c + a·sin(πt − π/2) (period 2 s) has the hull [c − a, c + a] and q̇_d the hull [−πa, πa];
u_ref = 2·q̈_d + U0 (a stand-in for the robot's torque) has the hull [U0 − 2π²a, U0 + 2π²a], so max|u_ref| = U0 + 2π²a.
A side that left by x with the margin m in effect is widened to WIDEN·(m + x), within its hard limit.
"""
from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from psmc_cosim.cli import main
from psmc_cosim.design import premise_margins
from psmc_cosim.plants import generate, tube
from psmc_cosim.plants.load import load
from psmc_cosim.plants.slices import Slices, slices_of
from psmc_cosim.verdicts import premises, slice_premises

ROOT = Path(__file__).resolve().parents[1]
ARM3 = ROOT / "tests" / "robots" / "arm3.urdf"
C, A, U0 = 0.2, 0.3, 10.0
WIDEN = premise_margins.WIDEN


# ---------------------------------------------------------------- how far a run left its slices
def test_beyond_is_the_farthest_sample_outside_its_slices_box_per_side():
    """Two slices of 1 s (window 2 s): slice 0's box [0, 1], slice 1's [2, 3] for coordinate 0, [-5, 5] for 1.
    Samples at t = 0.5, 1.5, 2.5, 3.5 (slices 0, 1, 0, 1): 1.2 (0.2 above), 1.9 (0.1 below), -0.3 (0.3 below),
    3.4 (0.4 above): the farthest below is 0.3 at 2.5 s, above 0.4 at 3.5 s; coordinate 1 stays inside
    but for a nan sample, which is no excursion."""
    box = np.array([[[0.0, 1.0], [-5.0, 5.0]], [[2.0, 3.0], [-5.0, 5.0]]])
    s = Slices(np.array([0.0, 1.0, 2.0]), 2.0, box, box, None)
    times = np.array([0.5, 1.5, 2.5, 3.5])
    values = np.array([[1.2, 1.9, -0.3, 3.4], [0.0, 4.9, math.nan, -4.9]])
    amount, at = slice_premises.beyond(s, "q", times, values)
    np.testing.assert_allclose(amount, [[0.3, 0.4], [0.0, 0.0]], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(at[0], [2.5, 3.5])
    assert np.all(np.isnan(at[1]))
    assert slice_premises.beyond(s, "u", times, values) is None           # no u boxes
    signed, at = slice_premises.beyond(s, "q", times, values, signed=True)
    np.testing.assert_allclose(signed, [[0.3, 0.4], [-0.1, -0.1]], rtol=0, atol=1e-15)   # 4.9 of ±5: 0.1 inside
    np.testing.assert_array_equal(at, [[2.5, 3.5], [3.5, 1.5]])            # -4.9 at 3.5 s, 4.9 at 1.5 s


def test_the_fit_narrows_each_side_to_widen_times_the_deviation_never_below_its_floor_nor_above_before():
    """The box is the hull ± 0.01 (q) and ± 0.1 (q̇). q's run came 0.008 inside the low end (deviation 0.002 beyond the
    hull: margin 1.5·0.002 = 0.003) and 0.0099 inside the high end (0.0001: the floor 0.001); q̇'s went 0.02 above
    its high end (deviation 0.12: 0.18 wanted, more than before, so kept) and 0.06 inside its low end (0.04 -> 0.06)."""
    w = math.pi * A
    widening = premise_margins.Widening(tube.Margins(0.01, 0.1, 0.1))
    run = premise_margins.Run([], {}, {"q": (np.array([[-0.008, -0.0099]]), None), "qd": (np.array([[-0.06, 0.02]]), None)})
    found = premise_margins.fit(widening, _data(), run, tube.Margins(0.001, 0.01, 0.0))
    assert [(x[0], x[2]) for x in found] == [("q", 0), ("q", 1), ("qd", 0)]
    assert [x[3] for x in found] == pytest.approx([0.01, 0.01, 0.1])
    assert [x[4] for x in found] == pytest.approx([0.003, 0.001, 0.06])
    out = widening.apply(_data(), {"q": np.array([[-10.0, 10.0]]), "qd": np.array([[-10.0, 10.0]])})["operating_range"]
    assert out["q"][0] == pytest.approx([C - A - 0.003, C + A + 0.001])
    assert out["qd"][0] == pytest.approx([-w - 0.06, w + 0.1])
    assert premise_margins.fit_lines(found)[0].startswith("  fit: q margins narrowed to 1.5x a first run's deviation on 2 sides")


# ---------------------------------------------------------------- the widening rule
def _data(u_box=None):
    ref = {"shape": "sine", "amplitude": [A], "offset": [C], "period": [2.0], "phase": [-math.pi / 2]}
    w = math.pi * A
    ranges = {"q": [[C - A - 0.01, C + A + 0.01]], "qd": [[-w - 0.1, w + 0.1]]}
    if u_box is not None:
        ranges["u"] = u_box
    return {"q": ["joint1"], "reference": ref, "operating_range": ranges}


def _run(**beyond):
    found = dict.fromkeys(premise_margins.SIGNALS)
    for key, (amount, at) in beyond.items():
        found[key] = (np.array(amount, float), np.array(at, float))
    return premise_margins.Run([], found)


def test_q_and_qd_widen_per_side_to_widen_times_the_deviation_within_the_hard_limits():
    """q went 0.005 above (margin 0.01): its high margin becomes 1.5·0.015 = 0.0225; q̇ went 0.04 below (margin 0.1):
    1.5·0.14 = 0.21 wanted, but the velocity limit lies 0.2 below the hull, so 0.2 and held there."""
    w = math.pi * A
    limits = {"q": np.array([[-10.0, 10.0]]), "qd": np.array([[-w - 0.2, 10.0]]), "u": np.array([[-100.0, 100.0]])}
    widening = premise_margins.Widening(tube.Margins(0.01, 0.1, 0.1))
    data = _data()
    found = premise_margins.widen(widening, data, None, _run(q=([[0.0, 0.005]], [[math.nan, 0.4]]),
                                                             qd=([[0.04, 0.0]], [[0.03, math.nan]])), limits)
    q, qd = found
    assert (q.signal, q.side, q.t) == ("q", 1, 0.4) and q.before == pytest.approx(0.01) and q.after == pytest.approx(0.0225)
    assert not q.limited
    assert (qd.signal, qd.side, qd.t) == ("qd", 0, 0.03) and qd.before == pytest.approx(0.1) and qd.after == pytest.approx(0.2)
    assert qd.limited and "held by its hard limit" in qd.text()
    assert widening.margins == tube.Margins(0.01, 0.1, 0.1) and widening.rounds == [found]
    out = widening.apply(_data(), limits)["operating_range"]
    assert out["q"][0] == pytest.approx([C - A - 0.01, C + A + 0.0225])          # the low side as written
    assert out["q"][0][0] == _data()["operating_range"]["q"][0][0]
    assert out["qd"][0] == pytest.approx([-w - 0.2, w + 0.1])


def test_u_widens_the_global_relative_margin_by_the_deviation_in_max_u_ref(monkeypatch):
    """u box = hull ± δ, δ = 0.1·max|u_ref| + 0.5; u went 0.3 above: the margin u' with u'·max|u_ref| + 0.5 =
    1.5·(δ + 0.3), so the box's side then holds 1.5 times the deviation."""
    monkeypatch.setattr(premise_margins.tube_bounds, "inverse", lambda model: lambda q, qd, qdd: 2.0 * qdd + U0)
    scale = U0 + 2 * math.pi ** 2 * A
    delta = 0.1 * scale + 0.5
    box = [[U0 - 2 * math.pi ** 2 * A - delta, U0 + 2 * math.pi ** 2 * A + delta]]
    widening = premise_margins.Widening(tube.Margins(0.01, 0.1, 0.1))
    limits = {"u": np.array([[-100.0, 100.0]])}
    (x,) = premise_margins.widen(widening, _data(box), SimpleNamespace(estimate=None, points=None),
                                 _run(u=([[0.0, 0.3]], [[math.nan, 0.001]])), limits)
    assert (x.signal, x.side, x.before) == ("u", 1, 0.1) and not x.limited
    assert widening.margins.u * scale + 0.5 == pytest.approx(WIDEN * (delta + 0.3))
    assert x.after == widening.margins.u and widening.margins.q == 0.01 and not widening.sides


def test_the_outcome_says_not_verified_and_warns_when_the_last_run_still_leaves():
    """After one widening the last run still has q̇ of joint 2 above its slices, or (another run) left nothing
    but failed its sampled bound: NOT verified, with a warning naming the coordinate or the premise."""
    from psmc_cosim.verdicts.plant_conditions import PlantCheck

    checks = [PlantCheck(key, key != "range_qd", None, "", key) for key in premises.PREMISES]
    widening = premise_margins.Widening(tube.Margins(), rounds=[[]])
    gone = premise_margins.Outcome(widening, premise_margins.Run(checks, _run(qd=([[0.0, 0.0], [0.0, 0.02]],
                                                                                  [[math.nan] * 2, [math.nan, 0.1]])).beyond), 10.0)
    assert not gone.held() and gone.lines()[-1] == ("  premise NOT verified after 1 widening: range_q held, range_qd FAILED, "
                                                    "range_u held, sampled_bound held, no_divergence held")
    assert "still leaves its slices (qd[2])" in gone.warning()
    bound = [PlantCheck(key, key != "sampled_bound", None, "", key) for key in premises.PREMISES]
    other = premise_margins.Outcome(widening, premise_margins.Run(bound, _run().beyond), 10.0)
    assert "sampled_bound FAILED" in other.warning() and "still leaves" not in other.warning()
    held = premise_margins.Outcome(widening, premise_margins.Run([PlantCheck(k, True, None, "", k) for k in premises.PREMISES],
                                                                _run().beyond), 10.0)
    assert held.held() and held.warning() is None


# ---------------------------------------------------------------- the import
def _import(out, *options):
    return main(["plant", "import", str(ARM3), "--out", str(out), "--sampled-k", "--model-set", "link3.mass=1.08", *options])


def test_the_import_widens_a_margin_its_start_transient_leaves_and_its_spec_then_holds(tmp_path, capsys, monkeypatch):
    """arm3 (link3 20 % heavy in the model) with a q̇ margin of 5e-4 rad/s: the start transient leaves the slices on
    the import's first premise run (on the spec --no-premise-run writes: the next test); the import widens the sides
    that left to at least 1.5 times what that run showed, says so on stdout and in the header, and psmc check's
    premise run of its spec holds."""
    runs, real = [], premise_margins.premise_run
    monkeypatch.setattr(premise_margins, "premise_run", lambda *args, **kwargs: runs.append(real(*args, **kwargs)) or runs[-1])
    new = tmp_path / "arm3.toml"
    assert _import(new, "--margin", "qd=0.0005") == 0
    printed = capsys.readouterr()
    assert "premise run: widened qd[" in printed.out and "premise verified after" in printed.out
    assert "warning" not in printed.err
    assert runs[0].left() and not runs[-1].left() and len(runs) >= 2
    amount, _ = runs[0].beyond["qd"]
    text = new.read_text(encoding="utf-8")
    assert re.search(r"^#   round 1: qd\[joint\d\] went \S+ (below|above) its slice's box at t = ", text, re.MULTILINE), text
    assert re.search(r"^#   premise verified after \d widenings?: range_q held, range_qd held, range_u held", text, re.MULTILINE)
    hull = premise_margins.reference_hulls(tomllib.loads(text))["qd"]
    spec = load(new)
    box = np.asarray(spec.ranges["qd"], float)
    margin = np.stack([hull[:, 0] - box[:, 0], box[:, 1] - hull[:, 1]], axis=1)
    left = amount > 0.0
    assert np.all(margin[left] >= WIDEN * (0.0005 + amount[left]) * (1 - 1e-12)), (margin, amount)
    stayed = ~np.any([r.beyond["qd"][0] > 0.0 for r in runs[:-1]], axis=0)
    assert np.allclose(margin[stayed], 0.0005, rtol=0, atol=1e-12)               # the sides that never left: as written
    found = {p.key: p for p in premises.verify(spec, generate.register(spec), {}, spec.sample_time, premises.DEFAULT_HORIZON)}
    for key in ("range_q", "range_qd", "range_u"):
        assert found[key].holds is True, found[key].detail
    assert slices_of(spec).count == spec.slices


def test_the_default_margins_are_fitted_to_a_first_run_and_the_spec_then_holds(tmp_path, capsys, monkeypatch):
    """arm3 with the default margins: the first premise run (on the sampled gains) shows each side's deviation from
    the reference's slice hull (margin + signed amount); the spec's q and q̇ margins are 1.5 times it, at least the
    floors, where that is below the default, and the spec's premise then holds."""
    runs, real = [], premise_margins.premise_run
    monkeypatch.setattr(premise_margins, "premise_run", lambda *args, **kwargs: runs.append(real(*args, **kwargs)) or runs[-1])
    new = tmp_path / "arm3.toml"
    assert _import(new) == 0
    assert "premise run: fit: q margins narrowed" in capsys.readouterr().out
    text = new.read_text(encoding="utf-8")
    hulls = premise_margins.reference_hulls(tomllib.loads(text))
    spec = load(new)
    default = {"q": 0.01, "qd": 0.1}
    for signal in ("q", "qd"):
        box, hull = np.asarray(spec.ranges[signal], float), hulls[signal]
        margin = np.stack([hull[:, 0] - box[:, 0], box[:, 1] - hull[:, 1]], axis=1)
        deviation = default[signal] + runs[0].signed[signal][0]
        want = np.minimum(np.maximum(getattr(premise_margins.FIT_FLOORS, signal), WIDEN * deviation), default[signal])
        np.testing.assert_allclose(margin, want, rtol=1e-9, atol=1e-12)
        assert np.any(margin < default[signal])
    assert re.search(r"^#   fit: q margins narrowed to 1.5x a first run's deviation on \d+ sides", text, re.MULTILINE)
    assert not runs[-1].left() and "#   premise verified" in text


def test_the_off_flag_writes_the_spec_without_the_premise_lines(tmp_path, capsys, monkeypatch):
    """Where the premise holds with margins given (arm3, the defaults given by --margin: no fit), the import's spec is
    the --no-premise-run one plus its premise lines, bit for bit; with the flag no premise run is made."""
    on, off = tmp_path / "on" / "arm3.toml", tmp_path / "off" / "arm3.toml"
    given = ("--margin", "q=0.01,qd=0.1,u=0.1")
    assert _import(on, *given) == 0
    with monkeypatch.context() as patch:
        patch.setattr(premise_margins, "premise_run", lambda *args, **kwargs: pytest.fail("a premise run"))
        assert _import(off, "--no-premise-run", *given) == 0
    printed = capsys.readouterr().out
    assert "widened" not in printed and "premise verified with no widening" in printed
    lines = on.read_text(encoding="utf-8").splitlines(keepends=True)
    start = next(i for i, line in enumerate(lines) if line.startswith("# premise run (psmc check --plant's"))
    end = next(i for i, line in enumerate(lines) if line.startswith("#   premise verified with no widening"))
    assert "".join(lines[:start] + lines[end + 1:]) == off.read_text(encoding="utf-8")
