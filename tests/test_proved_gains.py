"""``psmc plant import``'s default k: from the proved reaching bound on the tube (design.proved_gains).

On arm3 at h = 1 ms the sampled rule's k (``--sampled-k``) is not proved by ``psmc check --no-run``
(measured: the proved sup W_i/k_i ≤ 2.45 at the default budget, exit 1); with the proved pass, the
default, it is (exit 0)."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from psmc_cosim.cli import main
from psmc_cosim.design.tube_bounds import scaled
from psmc_cosim.plants.load import load
from psmc_cosim.plants.slices import slices_of
from psmc_cosim.robots import urdf
from psmc_cosim.robots.dynamics import Data, mass_and_bias

ARM3 = Path(__file__).parent / "robots" / "arm3.urdf"


def _reaching_samples(model, q_box, qd_box, u_box, c2, D, states=150, seed=7, slices=None):
    """W_i = max |((C2 + J2)·d)_i| by plain sampling, computed point by point here: C2 + J2 =
    diag(c2) − M̂⁻¹(∂ĥ/∂q̇ + diag(D)) (∂ĥ/∂q̇ by central differences), d = M⁻¹(u − h) − M̂⁻¹(u − ĥ)
    for the nominal plant and the bodies all at 0.9 and all at 1.1 (the import's ±10 %), u at
    every vertex of the u box, random states of the q × q̇ box; with ``slices`` (`plants.slices.Slices`)
    each state in a random slice's boxes, u at the vertices of that slice's u box."""
    n, rng = model.n, np.random.default_rng(seed)
    plants = [(p, Data(p)) for p in (model, scaled(model, [0.9] * n), scaled(model, [1.1] * n))]
    data = Data(model)
    need = np.zeros(n)
    for _ in range(states):
        if slices is not None:
            j = int(rng.integers(0, slices.count))
            q_box, qd_box, u_box = slices.q[j], slices.qd[j], slices.u[j]
        vertices = np.array(np.meshgrid(*u_box)).reshape(n, -1).T
        lo, hi = np.vstack([q_box, qd_box]).T
        x = rng.uniform(lo, hi)
        q, qd = x[:n], x[n:]
        M_hat, h_hat = mass_and_bias(model, data, q, qd)
        eps = 1e-6
        dh = np.stack([(mass_and_bias(model, data, q, qd + eps * e)[1] - mass_and_bias(model, data, q, qd - eps * e)[1])
                       / (2 * eps) for e in np.eye(n)], axis=1)
        A = np.diag(c2) - np.linalg.solve(M_hat, dh + np.diag(D))
        for plant, pdata in plants:
            M, h = mass_and_bias(plant, pdata, q, qd)
            for u in vertices:
                d = np.linalg.solve(M, u - h) - np.linalg.solve(M_hat, u - h_hat)
                need = np.maximum(need, np.abs(A @ d))
    return need


def test_the_default_k_is_one_the_check_proves(tmp_path, capsys):
    """arm3 by default (the proved pass with a 15 s budget, ~20 s): no warning, every proved coordinate
    named in the header, its k ≥ 1.25 × an independent sampled W on the spec's own slices of the tube, and
    ``psmc check --no-run`` proves every condition (exit 0)."""
    out = tmp_path / "arm3.toml"
    assert main(["plant", "import", str(ARM3), "--out", str(out), "--step", "1e-3", "--budget", "15", "--no-premise-run"]) == 0
    assert "warning" not in capsys.readouterr().err
    text = out.read_text(encoding="utf-8")
    assert "# k (proved, budget 15 s)" in text
    assert "#   proved bound: joint1, joint2, joint3; sampled need (no usable proved bound): none" in text
    spec = load(out)
    ctrl = spec.gains
    k = np.asarray(ctrl["k"], float)
    need = _reaching_samples(urdf.load(ARM3), spec.ranges["q"], spec.ranges["qd"], spec.ranges["u"],
                             np.asarray(ctrl["c2"], float), np.asarray(ctrl["D"], float), slices=slices_of(spec))
    assert np.all(need > 0)
    assert np.all(k >= 1.25 * need), (k, need)
    # the check's budget is wall time: 60 s (not the default 20) keeps a loaded machine from turning the
    # proof into "not proved"; it stops as soon as every condition is decided (~15 s here)
    assert main(["check", "--plant", str(out), "--no-run", "--budget", "60"]) == 0
    assert "every plant condition is proved" in capsys.readouterr().out


def test_sampled_k_skips_the_proof_and_refuses_a_budget(tmp_path, capsys):
    """--sampled-k: no proved pass (the header says so); --budget or --prove-k with it, and a budget
    of 0, exit 2 naming the flag."""
    out = tmp_path / "a.toml"
    assert main(["plant", "import", str(ARM3), "--out", str(out), "--sampled-k", "--no-premise-run"]) == 0
    text = out.read_text(encoding="utf-8")
    assert "# k (--sampled-k)" in text and "proved bound" not in text
    assert main(["plant", "import", str(ARM3), "--out", str(out), "--sampled-k", "--budget", "5"]) == 2
    assert "--budget: not with --sampled-k" in capsys.readouterr().err
    assert main(["plant", "import", str(ARM3), "--out", str(out), "--budget", "0"]) == 2
    assert "--budget" in capsys.readouterr().err


def test_no_finite_proof_falls_back_with_a_warning(tmp_path, capsys, monkeypatch):
    """A proof that bounds no coordinate (inf, as on the 6- and 7-joint arms within the budget): the
    spec keeps the sampled k (the box floor, the same as --sampled-k's), stderr has one warning line
    naming the joints, and the header says the sampled need was used."""
    from psmc_cosim.design import proved_gains

    monkeypatch.setattr(proved_gains, "proved_reaching_on", lambda *args, **kwargs: np.full(3, np.inf))
    quick, out = tmp_path / "quick.toml", tmp_path / "a.toml"
    assert main(["plant", "import", str(ARM3), "--out", str(quick), "--sampled-k", "--no-premise-run"]) == 0
    capsys.readouterr()
    assert main(["plant", "import", str(ARM3), "--out", str(out), "--no-premise-run"]) == 0
    warnings = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert warnings == ["warning: no proved reaching bound within 10x the sampled need in the budget 60 s for joint1, joint2, joint3: k "
                        "from the sampled need there (a lower estimate; a larger --budget may prove it)"]
    assert "#   proved bound: none; sampled need (no usable proved bound): joint1, joint2, joint3" in out.read_text()
    np.testing.assert_array_equal(load(out).gains["k"], load(quick).gains["k"])


def test_an_unbounded_coordinate_keeps_the_sampled_k(monkeypatch):
    """Where the proof gives inf (as on the UR5 within its budget) that coordinate keeps the sampled k,
    the larger of the settled k and 1.25 times the sampled W at the proof's u box (the box floor), and
    the lines say so; a finite proved W above the sample raises its k to 1.25·W. Without the switching set
    (a spec whose u box holds the step; test_switching_set has the import's default)."""
    from psmc_cosim.design import gain_rule, proved_gains, spec_writer, tube_bounds
    from psmc_cosim.plants import tube

    robot = urdf.load(ARM3)
    data = spec_writer.spec_data(robot, "arm3.urdf", step=1e-3)
    del data["operating_range"]["switching"]
    limits = {"u": np.stack([data["actuator"]["u_min"], data["actuator"]["u_max"]], axis=1)}
    inputs = spec_writer.tube_inputs(data, robot, robot, tube_bounds.Uncertainty(), tube.Margins(), limits)
    spec_writer.choose_gains(data, inputs)
    settled = list(data["controller"]["k"])
    sampled = tube_bounds.sampled_need(inputs, proved_gains.proof_box(data, inputs)[0], data["controller"]["c2"],
                                       data["controller"]["D"])
    fake = np.array([np.inf, 3.0 * sampled[1], 0.5 * sampled[2]])
    monkeypatch.setattr(proved_gains, "proved_reaching_on", lambda *args, **kwargs: fake)
    found = proved_gains.prove_gains(data, inputs, budget=1.0)
    k = data["controller"]["k"]
    assert k[0] == max(settled[0], 1.25 * sampled[0])
    np.testing.assert_allclose(k[1], 1.25 * 3.0 * sampled[1], rtol=1e-12)
    np.testing.assert_allclose(k[2], 1.25 * sampled[2], rtol=1e-12)   # the sample is the larger there
    assert found.proved_names() == ["joint2", "joint3"] and found.sampled_names() == ["joint1"]
    assert "proved bound: joint2, joint3; sampled need (no usable proved bound): joint1" in found.lines()[1]
    u = np.asarray(data["operating_range"]["u"])
    assert np.all(u[1] == spec_writer.u_tube(data, inputs, gain_rule.swing(robot, data["operating_range"]["q"], k, 1e-3))[1])


def test_a_bound_too_loose_to_follow_keeps_the_sampled_k():
    """A finite proved W above LOOSE times the sample (the UR5's within its budget: about 1000 times)
    is not used: that coordinate keeps the sampled k, the others use theirs; the limit is inclusive."""
    from psmc_cosim.design import proved_gains

    sampled = np.array([2.0, 2.0, 2.0])
    proved = np.array([proved_gains.LOOSE * 2.0, proved_gains.LOOSE * 2.0 * (1 + 1e-9), 3.0])
    np.testing.assert_array_equal(proved_gains.usable(proved, sampled), [True, False, True])
    np.testing.assert_array_equal(proved_gains.usable([np.inf, np.nan, 1.0], [1.0, 1.0, 0.0]), [False, False, False])
    found = proved_gains.ProvedPass(["a", "b", "c"], sampled, proved, [1.0, 1.0, 1.0], True, 60.0)
    assert found.proved_names() == ["a", "c"] and found.sampled_names() == ["b"]
    assert found.warnings()[0].startswith("warning: no proved reaching bound within 10x the sampled need")


def test_the_fallback_k_is_not_refuted_on_the_tube_it_writes(tmp_path, monkeypatch):
    """The cause of the Panda's and the Z1's FAIL at 1 ms: where the proof falls back, the import kept the
    settled k, k = 1.25·(W on the u box without the switching's step + h·X·k), while the spec writes the
    u box that holds that step and psmc check takes W over it (its witness at a corner of that box). On
    arm3 at 1 ms with no usable proof the written k must be at least 1.25/(1 + SETTLED) times W sampled
    independently here on the spec's own tube (point by point, every vertex of its u box; the written box
    holds the final k's step, up to SETTLED = 2 % more than the fixed point's box the floor is sampled on).
    Measured: the old code's k was 1.13-1.18 times that W, the new 1.24-1.38; and the pair (σ, γ) is still
    one whose torque fits."""
    from psmc_cosim.design import proved_gains
    from psmc_cosim.design.spec_writer import SETTLED

    monkeypatch.setattr(proved_gains, "proved_reaching_on", lambda *args, **kwargs: np.full(3, np.inf))
    out = tmp_path / "a.toml"
    assert main(["plant", "import", str(ARM3), "--out", str(out), "--step", "1e-3", "--no-premise-run"]) == 0
    spec = load(out)
    ctrl = spec.gains
    k = np.asarray(ctrl["k"], float)
    need = _reaching_samples(urdf.load(ARM3), spec.ranges["q"], spec.ranges["qd"], spec.ranges["u"],
                             np.asarray(ctrl["c2"], float), np.asarray(ctrl["D"], float), slices=slices_of(spec))
    assert np.all(k >= 1.25 / (1.0 + SETTLED) * need), (k, need)     # over the slices the spec states
    assert "warning: with this k" not in out.read_text(encoding="utf-8")


def _numbers(text, key):
    """The numbers of ``key = (a, b, …)`` or ``key = [a, b, …]`` in a check's line."""
    import re

    found = re.search(re.escape(key) + r" = [(\[]([^)\]]*)[)\]]", text)
    return np.array([float(x) for x in found.group(1).split(",")])


def test_the_checks_witness_is_the_imports_sampled_need_at_that_point(tmp_path, capsys):
    """The floor is sampled with `tube_bounds.reaching_need`; psmc check refutes with its own enclosures'
    value at its witness. Both must be the same quantity: with k = 1 on arm3's spec the check fails at a
    point (q, q̇, the bodies' scales, u), and reaching_need at that one state, for the plant with those
    scales, gives the check's W there (to rounding): over the u box of the witness's slice for every coordinate, and at the
    printed u (the corner where the worst coordinate peaks) for the worst one. The spec states the switching
    set, so both are that plus the step's need h·X·k there (`tube_bounds.chatter_coupling` at that state, k = 1)."""
    from psmc_cosim.design import tube_bounds

    out = tmp_path / "a.toml"
    assert main(["plant", "import", str(ARM3), "--out", str(out), "--step", "1e-3", "--sampled-k", "--no-premise-run"]) == 0
    capsys.readouterr()
    assert main(["check", "--plant", str(out), "--no-run", "--k", "1,1,1"]) == 1
    line = next(x for x in capsys.readouterr().out.splitlines() if x.strip().startswith("FAILS") and "reaching" in x)
    q, qd, scale, u = (_numbers(line, key) for key in ("fails at q", "qd", "scale", "u"))
    at = _numbers(line, "W at the estimate's point")
    spec, robot = load(out), urdf.load(ARM3)
    ctrl = spec.gains

    c2, D = np.asarray(ctrl["c2"], float), np.asarray(ctrl["D"], float)
    assert spec.switching
    step = 1e-3 * tube_bounds.chatter_coupling(robot, [scaled(robot, scale)], q[:, None], qd[:, None], c2, D) @ np.ones(3)

    def need(u_box):
        return tube_bounds.reaching_need(robot, [scaled(robot, scale)], q[:, None], qd[:, None], u_box, c2, D) + step
    j = int(re.search(r"in slice (\d+)", line).group(1))      # the witness's slice: W there is over its u box
    np.testing.assert_allclose(need(np.asarray(slices_of(spec).u[j], float)), at, rtol=1e-5)
    worst = int(np.argmax(at))      # k = 1 for every coordinate
    # the printed u is U's corner plus M̂(q)·z at the worst z: there w_worst is W_worst, without the step's term
    np.testing.assert_allclose((need(np.stack([u, u], axis=1)) - step)[worst], at[worst], rtol=1e-5)


def _double_pendulum():
    """example-robot-data's double pendulum (no effort limits) and --model-set lines for 1.2x link masses."""
    import xml.etree.ElementTree as ET

    import pinocchio as pin

    path = (Path(pin.__file__).parents[4] / "share" / "example-robot-data" / "robots" / "double_pendulum_description"
            / "urdf" / "double_pendulum.urdf")
    root = ET.parse(path).getroot()
    moving = {j.find("child").get("link") for j in root.iter("joint")}
    sets = [x for link in root.iter("link") if link.get("name") in moving and link.find("inertial/mass") is not None
            for x in ("--model-set", f"{link.get('name')}.mass={1.2 * float(link.find('inertial/mass').get('value'))!r}")]
    return path, sets


def test_a_box_whose_need_outgrows_k_is_skipped(tmp_path, capsys, monkeypatch):
    """Without effort limits nothing stopped the first bandwidth pair: on the double pendulum (1.2x link
    masses, 1 ms) the switching's step grew the need over the u box about 3x per round, the box never
    settled, and the k written (5e5-1e6) was refuted by psmc check at a corner of its own box
    (W >= 3.6 k). Such a pair is now skipped: the written k is not refuted by the check's own search
    (the proof forced to fall back, so the k is the box floor's)."""
    from psmc_cosim.design import proved_gains

    monkeypatch.setattr(proved_gains, "proved_reaching_on", lambda *args, **kwargs: np.full(2, np.inf))
    path, sets = _double_pendulum()
    out = tmp_path / "dp.toml"
    assert main(["plant", "import", str(path), "--out", str(out), *sets, "--step", "1e-3", "--no-premise-run"]) == 0
    assert proved_gains.UNCOVERED not in capsys.readouterr().err
    main(["check", "--plant", str(out), "--no-run"])
    reaching = next(line for line in capsys.readouterr().out.splitlines() if "reaching: k_i" in line)
    assert "FAILS" not in reaching, reaching


def test_no_pair_settles_warns(tmp_path, capsys, monkeypatch):
    """When no pair's u box settles, the import says its k cannot cover its own box (stderr and header)."""
    from psmc_cosim.design import proved_gains

    monkeypatch.setattr(proved_gains, "proved_reaching_on", lambda *args, **kwargs: np.full(3, np.inf))
    real = proved_gains.proof_box
    monkeypatch.setattr(proved_gains, "proof_box", lambda data, inputs: (real(data, inputs)[0], False))
    out = tmp_path / "a.toml"
    assert main(["plant", "import", str(ARM3), "--out", str(out), "--step", "1e-3", "--no-premise-run"]) == 0
    assert proved_gains.UNCOVERED in capsys.readouterr().err
    assert "#   " + proved_gains.UNCOVERED in out.read_text(encoding="utf-8")
