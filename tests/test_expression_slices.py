"""A sympy spec's proofs over the slices of its tube (verdicts.enclosures.build(..., slices=), expression_box).

Every expected number is worked out by hand here. The slices are written by hand (`plants.slices.Slices`),
two of them over a window of 4 s, holding the phases [0, 2] and [2, 4]:

    slice 0: q in [0, 1], q̇ in [0, 0.5];   slice 1: q in [2, 3], q̇ in [-1, 0];   hull: q in [0, 3], q̇ in [-1, 0.5].

* AFFINE (general form, n = 1): q̈ = x·q̇ + 1.5u, model q̈ = u, so d = x·q̇ + 0.5u; J2 = −D, and with c2 = 2,
  D = 1, w = d. Slice 0's u in [−2, 2], slice 1's in [0, 1]. On slice 0, x·q̇ in [0, 0.5]: sup |w| = 0.5 + 1
  = 1.5; on slice 1, x·q̇ in [−3, 0], 0.5u in [0, 0.5]: sup |w| = 3 at x = 3, q̇ = −1, u = 0. So W = 3 over the
  union. Slice 1 at the hull's u [−2, 2] gives |−3 − 1| = 4, and so does the hull box (x·q̇ in [−3, 1.5]).
* JOINT (general form, n = 1): b = 1.5 − x·q̇, b̂ = 1 − x·q̇, f = f̂ = 0, so d = 0.5u and J2 = ∂(b̂u)/∂q̇ − b̂·D
  = −x·u − (1 − x·q̇)·D depends on u (the prover branches on it). With c2 = D = 1, w = 0.5·u·x·(q̇ − u).
  Slice 0's u in [−1, 1]: sup |w| = 0.5·1·1.5 = 0.75 (x = 1, q̇ = 0.5, u = −1); slice 1's u in [−1, 0]:
  with v = −u in [0, 1], |w| = 0.5·x·v·|q̇ + v| <= 0.5·3·1·1 = 1.5 (x = 3, q̇ = 0, u = −1). W = 1.5. The hull
  box (u in [−1, 1]): 0.5·3·|1·(−1 − 1)| = 3. b̂ = 1 − x·q̇: x·q̇ <= 0.5 on slice 0 and <= 0 on slice 1, so
  inf b̂ = 0.5 over the union; on the hull x·q̇ reaches 1.5 at (3, 0.5), outside both slices: b̂ = −0.5.
  b/b̂ = 1 + 0.5/b̂ with b̂ in [0.5, 4] over the union: inf 1.125.
* TIMED: q̈ = u + x·t, model q̈ = u: w = (c2 − D)·x·t. Over a horizon of 9 s slice 0 holds t in [0, 2],
  [4, 6], [8, 9] and slice 1 t in [2, 4], [6, 8]: W = max(1·9, 3·8) = 24 with c2 − D = 1 (the hull's t,
  [0, 9], would give 3·9 = 27). Over 7 s slice 1 holds [2, 4], [6, 7]: W = 3·7 = 21, slice 0 1·6. Over 10 s
  slice 1 also holds t = 10 (10 mod 4 = 2, its first phase): W = 30.
"""
from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np

from psmc_cosim import intervals as iv
from psmc_cosim.plants.load import load
from psmc_cosim.plants.slices import Slices, slices_of
from psmc_cosim.verdicts import expression_box
from psmc_cosim.verdicts.enclosures import build
from psmc_cosim.verdicts.proved import prove_all

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "plants"
Q = np.array([[[0.0, 1.0]], [[2.0, 3.0]]])
QD = np.array([[[0.0, 0.5]], [[-1.0, 0.0]]])
HULL = {"q": np.array([[0.0, 3.0]]), "qd": np.array([[-1.0, 0.5]])}
EDGES = np.array([0.0, 2.0, 4.0])

TEMPLATE = """name = "{name}"
description = "a one-coordinate spec for the proofs over slices"
q = ["x"]
[parameters]
[plant]
f = ["{f}"]
B = [["{b}"]]
d = ["{d}"]
[model]
f = ["0"]
B = [["{bh}"]]
[operating_range]
q = {q}
qd = {qd}
u = {u}
"""


def _spec(tmp_path, name, f="0", b="1", d="0", bh="1", q="[0.0, 3.0]", qd="[-1.0, 0.5]", u="[-2.0, 2.0]"):
    path = tmp_path / f"{name}.toml"
    path.write_text(TEMPLATE.format(name=name, f=f, b=b, d=d, bh=bh, q=q, qd=qd, u=u))
    return load(path)


def _slices(u0, u1):
    return Slices(EDGES, 4.0, Q, QD, np.array([[u0], [u1]], float))


def _grid(j, u, count=41):
    """Dense float points (x, q̇, u) of slice j with u over ``u`` (2,)."""
    axes = [np.linspace(*Q[j, 0], count), np.linspace(*QD[j, 0], count), np.linspace(*u, count)]
    return [a.ravel() for a in np.meshgrid(*axes, indexing="ij")]


def _sup(objective, box, rtol=1e-7):
    return iv.maximize(objective, *box, budget=10.0, rtol=rtol, atol=1e-9)


def _first(w):
    """The objective w_1 (component 0) of an affine-in-u objective over boxes."""
    return lambda lo, hi: w(lo, hi)[:, 0]


def test_affine_reaching_over_slices_is_the_unions_sup_each_at_its_own_u(tmp_path):
    spec = _spec(tmp_path, "Affine", f="x*qd_x", b="1.5")
    u0, u1 = [-2.0, 2.0], [0.0, 1.0]
    enc, _ = build(spec, 10.0, slices=_slices(u0, u1))
    w = enc.reaching_terms(2.0, 1.0)[3]
    b = _sup(lambda lo, hi: w(lo, hi)[:, 0], enc.box.start())
    assert 3.0 <= b.bound <= 3.0 + 1e-5 and 3.0 - 1e-5 <= b.estimate <= 3.0
    assert b.bound < 4.0                                   # the hull box's sup, and the union's at the hull's u
    np.testing.assert_allclose(b.witness, [3.0, -1.0, 1.0], atol=1e-6)     # x, q̇, slice 1
    for j, u in ((0, u0), (1, u1)):
        x, qd, uu = _grid(j, u)
        assert np.max(np.abs(x * qd + 0.5 * uu)) <= b.bound
    box, _ = build(spec, 10.0)
    whole = _sup(iv.AffineInU(*box.reaching_terms(2.0, 1.0)[1:3], [0.0], [2.0]).component(0), (box.box.lo, box.box.hi))
    assert 4.0 - 1e-5 <= whole.estimate <= 4.0 <= whole.bound


def test_the_verdict_over_slices_and_over_the_box(tmp_path):
    """k = 3.5 lies between the union's W = 3 and the box's 4: proved over the slices, fails over the box at
    x = 3, q̇ = −1, u = −2 (slice 1's state with a u of slice 0's box only); k = 2.5 fails over the slices
    in slice 1, at its own u box."""
    spec = _spec(tmp_path, "Affine", f="x*qd_x", b="1.5")
    slices = _slices([-2.0, 2.0], [0.0, 1.0])
    gains = dict(c2=2.0, D=1.0, P=1.0, step=0.01, budget=10.0)
    sliced = {c.key: c for c in prove_all(spec, k=3.5, slices=slices, **gains)}
    assert sliced["reaching"].status == "proved" and sliced["reaching"].value < 1.0
    assert all(c.detail.endswith("[over 2 slices of the tube]") for k, c in sliced.items() if k != "sampling")
    whole = {c.key: c for c in prove_all(spec, k=3.5, **gains)}["reaching"]
    assert whole.status == "fails"
    np.testing.assert_allclose([whole.point["q"][0], whole.point["qd"][0], whole.point["u"][0]], [3.0, -1.0, -2.0], atol=1e-3)
    failed = {c.key: c for c in prove_all(spec, k=2.5, slices=slices, **gains)}["reaching"]
    assert failed.status == "fails" and " in slice 1:" in failed.detail
    assert 0.0 <= failed.point["u"][0] <= 1.0 and 2.0 <= failed.point["q"][0] <= 3.0


def test_joint_reaching_and_b_hat_over_slices(tmp_path):
    """JOINT: the reaching sup with u one more axis, each start box with its slice's u box; b̂ and b/b̂ over
    the union, where the box holds a point outside every slice with b̂ < 0."""
    spec = _spec(tmp_path, "Joint", b="1.5 - x*qd_x", bh="1 - x*qd_x", q="[2.0, 3.0]", qd="[-1.0, 0.0]", u="[-1.0, 1.0]")
    u0, u1 = [-1.0, 1.0], [-1.0, 0.0]
    enc, _ = build(spec, 10.0, slices=_slices(u0, u1))
    kind, w = enc.reaching_terms(1.0, 1.0)
    assert kind == "joint"
    b = _sup(lambda lo, hi: iv.absolute(w(lo, hi))[:, 0], enc.box.with_u())
    assert 1.5 <= b.bound <= 1.5 + 1e-5 and 1.5 - 1e-5 <= b.estimate <= 1.5
    for j, u in ((0, u0), (1, u1)):
        x, qd, uu = _grid(j, u)
        assert np.max(np.abs(0.5 * uu * x * (qd - uu))) <= b.bound
    gains = dict(c2=1.0, D=1.0, P=1.0, step=0.01, budget=10.0)
    found = {c.key: c for c in prove_all(spec, k=2.0, slices=_slices(u0, u1), **gains)}
    assert {found[k].status for k in ("sign", "b_hat", "reaching")} == {"proved"}
    assert 0.0 < found["b_hat"].value <= 0.5 and 0.0 < found["sign"].value <= 1.125
    assert "u branched on" in found["reaching"].detail
    hull = dataclasses.replace(spec, ranges=HULL | {"u": np.array([u0])})
    whole = {c.key: c for c in prove_all(hull, k=2.0, **gains)}
    assert whole["b_hat"].status == "fails" and whole["reaching"].status != "proved"
    x, qd = whole["b_hat"].point["q"][0], whole["b_hat"].point["qd"][0]
    assert 1 - x * qd < 0 and not any(Q[j, 0, 0] <= x <= Q[j, 0, 1] and QD[j, 0, 0] <= qd <= QD[j, 0, 1] for j in (0, 1))


def test_a_spec_of_t_takes_each_slices_own_times(tmp_path, monkeypatch):
    spec = _spec(tmp_path, "Timed", d="x*t")
    slices = _slices([-2.0, 2.0], [-2.0, 2.0])
    for horizon, expected in ((9.0, 24.0), (7.0, 21.0), (10.0, 30.0)):
        enc, _ = build(spec, horizon, slices=slices)
        assert enc.box.names == ("q", "qd", "t", "slice")
        b = _sup(_first(enc.reaching_terms(2.0, 1.0)[3]), enc.box.start())
        assert expected <= b.bound <= expected + 1e-5          # the t ranges' pads: a few ulps above the estimate
        assert expected - 1e-5 <= b.estimate <= expected + 1e-12
    monkeypatch.setattr(expression_box, "MAX_STARTS", 1)          # too many periods: every slice's t is [0, horizon]
    enc, _ = build(spec, 9.0, slices=slices)
    assert len(enc.box.starts[0]) == 2
    w = enc.reaching_terms(2.0, 1.0)[3]
    assert 27.0 - 1e-5 <= _sup(lambda lo, hi: w(lo, hi)[:, 0], enc.box.start()).bound <= 27.0 + 1e-5


def test_time_ranges_per_period():
    """Window 4, phases [0, 2] and [2, 4], horizon 10: slice 0 at [0, 2], [4, 6], [8, 10], slice 1 at [2, 4], [6, 8]
    and the point t = 10 (phase 2); each range holds its own, within a few ulps."""
    found = expression_box.time_ranges(EDGES, 4.0, 10.0)
    exact = [[0, 2], [4, 6], [8, 10], [2, 4], [6, 8], [10, 10]]
    assert [r[0] for r in found] == [0, 0, 0, 1, 1, 1]
    np.testing.assert_allclose([r[1:] for r in found], exact, atol=1e-13)
    assert all(lo <= a and b <= hi for (_, lo, hi), (a, b) in zip(found, exact))


def _consistent(box, sliced):
    """The verdicts over slices (a subset of the box) against the box's: a condition proved over the box cannot
    fail over its slices, and a value found at a point of a slice cannot pass the box's rigorous bound (above it
    for a sup, below it for an inf)."""
    for whole, part in zip(box, sliced):
        assert whole.key == part.key and not (whole.status == "proved" and part.status == "fails")
        estimates = [float(x) for x in re.findall(r"estimate ([-0-9.e+]+) at", part.detail)]
        if whole.key in ("conditioning", "reaching"):
            assert estimates and max(estimates) <= whole.value
        elif whole.key in ("sign", "b_hat"):
            assert estimates and min(estimates) >= whole.value


def test_a_one_coordinate_spec_of_t_with_its_tube_slices(tmp_path):
    """The forced Duffing oscillator in vector form (d = γ·cos(ωt)) cut into 8 slices: every condition proved
    over the slices as over the box, each witness in a start box of its slice."""
    text = (EXAMPLES / "duffing.toml").read_text()
    assert 'd = "gamma*cos(omega*t)"' in text
    spec = load(_duffing(tmp_path))
    slices = slices_of(spec)
    gains = dict(c2=10.0, k=100.0, D=1.0, P=1e4, step=1e-5)
    box, sliced = prove_all(spec, **gains), prove_all(spec, slices=slices, **gains)
    assert [c.status for c in box] == [c.status for c in sliced] == ["proved"] * 5
    _consistent(box, sliced)
    enc, _ = build(spec, 10.0, slices=slices)
    lo, hi = enc.box.starts
    assert sorted(set(lo[:, -1].astype(int))) == list(range(8)) and np.all(lo[:, 2] >= 0) and np.all(hi[:, 2] <= 10.0)
    for j in range(8):       # every slice's times of [0, 10] with their phase: the starts of slice j hold them
        t = np.linspace(0.0, 10.0, 20001)
        mine = t[slices.index(t) == j]
        rows = lo[:, -1] == j
        assert all(np.any((lo[rows, 2] <= s) & (s <= hi[rows, 2])) for s in mine)


def _duffing(tmp_path):
    path = tmp_path / "duffing_vector.toml"
    path.write_text("""name = "DuffingV"
description = "the forced Duffing oscillator of examples/plants, in vector form"
q = ["x"]
[parameters]
delta = { value = 0.3 }
alpha = { value = -1.0 }
beta = { value = 1.0 }
gamma = { value = 0.5 }
omega = { value = 1.2 }
[plant]
f = ["-delta*qd_x - alpha*x - beta*x**3"]
B = [["1"]]
d = ["gamma*cos(omega*t)"]
[model]
f = ["-delta_hat*qd_x - alpha_hat*x - beta_hat*x**3"]
B = [["1"]]
[model.parameters]
delta_hat = { value = 0.25 }
alpha_hat = { value = -0.9 }
beta_hat = { value = 1.1 }
[operating_range]
slices = 8
q = [-2.0, 2.0]
qd = [-3.0, 3.0]
u = [-60.0, 60.0]
[reference]
shape = "sine"
amplitude = 0.5
period = 4.0
offset = 0.0
[initial]
q0 = -0.5
""")
    return path


def test_arm2_over_its_slices(tmp_path, count=16):
    """examples/plants/arm2.toml with ``slices``: every condition proved, as over the box, the two consistent
    (`_consistent`), each detail over the slices."""
    text = (EXAMPLES / "arm2.toml").read_text().replace("[operating_range]\n", f"[operating_range]\nslices = {count}\n")
    path = tmp_path / "arm2.toml"
    path.write_text(text)
    spec = load(path)
    gains = dict(c2=10.0, k=1e5, D=1.0, P=1e4, step=1e-5)
    box, sliced = prove_all(spec, **gains), prove_all(spec, slices=slices_of(spec), **gains)
    assert [c.status for c in box] == [c.status for c in sliced] == ["proved"] * 5
    _consistent(box, sliced)
    assert all(f"[over {count} slices of the tube]" in c.detail for c in sliced if c.key != "sampling")
