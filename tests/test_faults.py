"""The fault scenarios (actuator loss, contact, sensor noise: parameters of the Plant FMU).

The FMU loop against the plain-Python oracle to the tolerances of the sine in test_cosim.py
(1e-9 relative with k = 0, 5 % on max |e1| and sup |s| with the paper's k), FMI 2 and 3; the
faults' defaults leave every old scenario unchanged; each fault's own properties.
"""
import functools
from dataclasses import replace

import numpy as np
import pytest
from fmu_calls import fmi_calls
from fmpy import simulate_fmu

import oracle
from psmc_cosim.analysis import metrics
from psmc_cosim.report import faults, measure, records
from psmc_cosim.cosim import scenarios
from psmc_cosim.cli import main
from psmc_cosim.building.components import load
from psmc_cosim.cosim.master import simulate
from psmc_cosim.cosim.results import read_result
from psmc_cosim.cosim.system import System

H = 1e-5
HORIZON = {"actuator_loss": 3.0, "contact": 3.0, "sensor_noise": 1.0}  # each fault, its end and some recovery
PAPER_HORIZON = HORIZON | {"sensor_noise": 2.0}  # as the sine's paper-gain test
FAULTS = scenarios.FAULTS


def run(fmu_dir, name, stop, version=3, controller="PSMC", **overrides):
    system = replace(scenarios.get(name), controller=controller).system(overrides)
    return simulate(system, stop=stop, step=H, fmi_version=version, fmu_dir=fmu_dir)


def plant_faults(name):
    return scenarios.SCENARIOS[name].parameters["plant"]


@functools.cache
def oracle_run(name, stop, k, controller="PSMC", n_sub=1):
    return oracle.simulate(stop, H, k=k, controller=controller, n_sub=n_sub, **plant_faults(name))


@pytest.fixture(scope="module")
def k0(fmu_dir):
    """FMU loop runs with k = 0 of each (fault, FMI version), made once."""
    return functools.cache(lambda name, version: run(fmu_dir, name, HORIZON[name], version, **{"controller.k": 0.0}))


def rel(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b))


# ---------------------------------------------------------------- against the oracle
COMPARED = (("plant.q", "q"), ("plant.q_meas", "q_meas"), ("plant.qd_meas", "qd_meas"), ("controller.u", "u"),
            ("plant.u_applied", "u_applied"), ("plant.f_contact", "f_contact"))


def _assert_matches(df, o, columns):
    assert np.allclose(df.index, o["time"], rtol=0, atol=1e-12)
    for col, key in columns:
        if np.max(np.abs(o[key])) == 0:  # a fault that does not act in this scenario: exactly 0 in both
            assert np.max(np.abs(df[col])) == 0, col
        else:
            assert rel(df[col], o[key]) < 1e-9, col


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("name", FAULTS)
def test_fault_matches_oracle_without_switching(k0, name, version):
    columns = COMPARED + (("controller.p", "p"), ("controller.s", "s"))
    _assert_matches(k0(name, version), oracle_run(name, HORIZON[name], 0.0), columns)


@pytest.mark.parametrize("name", ("actuator_loss", "contact"))
def test_pid_on_fault_matches_oracle(fmu_dir, name):
    _assert_matches(run(fmu_dir, name, HORIZON[name], controller="PID"),
                    oracle_run(name, HORIZON[name], 0.0, "PID"), COMPARED)


def _metrics(t, q, q_d, s, f_contact):
    after = t >= 1.0
    return np.max(np.abs(q - q_d)[after]), np.max(np.abs(s)[after]), np.max(np.abs(f_contact))


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("name", FAULTS)
def test_fault_matches_oracle_metrics_with_paper_switching_gain(fmu_dir, name, version):
    df = run(fmu_dir, name, PAPER_HORIZON[name], version)
    got = _metrics(df.index.to_numpy(), df["plant.q"], df["reference.q_d"], df["controller.s"], df["plant.f_contact"])
    o = oracle_run(name, PAPER_HORIZON[name], 1e5)
    want = _metrics(o["time"], o["q"], o["q_d"], o["s"], o["f_contact"])
    assert got == pytest.approx(want, rel=0.05)


# ---------------------------------------------------------------- defaults: nothing changes
def _old_wiring(system):
    """The same system with the controller reading the true plant.q, plant.qd (the wiring before q_meas)."""
    connections = [(src.replace("plant.q_meas", "plant.q").replace("plant.qd_meas", "plant.qd"), dst)
                   for src, dst in system.connections]
    return System(dict(system.instances), connections, {k: dict(v) for k, v in system.parameters.items()})


@pytest.mark.parametrize("name,controller", [("sine", "PSMC"), ("gap", "PID"), ("square", "PSMC"), ("sine", "SMC")])
def test_fault_defaults_leave_the_old_scenarios_bit_identical(fmu_dir, name, controller):
    system = replace(scenarios.get(name), controller=controller).system()
    assert ("plant.q_meas", "controller.q") in system.connections
    new = simulate(system, stop=0.1, step=H, fmu_dir=fmu_dir)
    old = simulate(_old_wiring(system), stop=0.1, step=H, fmu_dir=fmu_dir)
    np.testing.assert_array_equal(new.to_numpy(), old.to_numpy())
    np.testing.assert_array_equal(new["plant.q_meas"], new["plant.q"])
    np.testing.assert_array_equal(new["plant.qd_meas"], new["plant.qd"])
    np.testing.assert_array_equal(new["plant.u_applied"], new["controller.u"])
    assert not new["plant.f_contact"].any()


def test_fault_parameters_are_declared_with_unit_range_and_a_disabling_default():
    plant = load("Plant")
    old = ["time", "m0", "m1", "c0", "c1", "d_amp", "d_omega", "q0", "qd0", "n_sub", "u", "q", "qd", "qdd", "m", "c"]
    assert [v.name for v in plant.variables[: len(old)]] == old  # appended: old value references unchanged
    assert [v.vr for v in plant.variables[: len(old)]] == list(range(len(old)))
    new = {v.name: v for v in plant.variables[len(old):]}
    assert {"q_meas", "qd_meas", "f_contact", "u_applied"} <= set(new)
    for v in new.values():
        assert v.description
        if v.causality == "parameter":
            assert v.min > -np.inf, v.name
            assert v.unit or v.type == "Integer", v.name
    assert new["wall_stiffness"].start == new["wall_damping"].start == 0.0
    assert new["loss_end"].start <= new["loss_start"].start  # empty window
    assert new["noise_q_std"].start == new["noise_qd_std"].start == 0.0


# ---------------------------------------------------------------- sensor noise
def test_noise_has_the_stated_standard_deviation_and_is_the_oracles(k0):
    df = k0("sensor_noise", 3)
    p = plant_faults("sensor_noise")
    z0 = (df["plant.q_meas"] - df["plant.q"]).to_numpy() / p["noise_q_std"]
    z1 = (df["plant.qd_meas"] - df["plant.qd"]).to_numpy() / p["noise_qd_std"]
    assert z0.size > 1e5
    for z in (z0, z1):
        assert np.std(z) == pytest.approx(1.0, rel=0.02)
        assert abs(np.mean(z)) < 0.02
        assert abs(np.corrcoef(z[1:], z[:-1])[0, 1]) < 0.02  # white: no correlation from one sample to the next
    assert abs(np.corrcoef(z0, z1)[0, 1]) < 0.02
    pairs = np.array([oracle.normal_pair(p["noise_seed"], k) for k in range(0, z0.size, 997)])
    np.testing.assert_allclose(z0[::997], pairs[:, 0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(z1[::997], pairs[:, 1], rtol=0, atol=1e-9)


NOISY = {"noise_q_std": 1e-3, "noise_qd_std": 1e-2}


def _plant_alone(fmu_paths, version, **start):
    r = simulate_fmu(str(fmu_paths["Plant", version]), stop_time=1.0, step_size=1e-3, output_interval=1e-3,
                     start_values=start)
    return r["q_meas"] - r["q"], r["qd_meas"] - r["qd"]


@pytest.mark.parametrize("version", (2, 3))
def test_same_seed_same_noise_another_seed_another(fmu_paths, version):
    a, b, c = (_plant_alone(fmu_paths, version, **NOISY, noise_seed=seed) for seed in (7, 7, 8))
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert abs(np.corrcoef(a[0], c[0])[0, 1]) < 0.15 and abs(np.corrcoef(a[1], c[1])[0, 1]) < 0.15


@pytest.fixture
def noisy_plant(open_plant):
    return lambda version: open_plant(version, NOISY | {"noise_seed": 3})


def _noise_sequence(slave, k0, n, h=1e-3):
    vrs = [load("Plant").variable(name).vr for name in ("q", "q_meas", "noise_index")]
    out = []
    for k in range(k0, k0 + n):
        q, q_meas, index = slave.call(fmi_calls(slave.version)["get_real"], vrs)
        out.append((q_meas - q, index))
        slave.call("doStep", k * h, h)
    return out


@pytest.mark.parametrize("version", (2, 3))
def test_fmu_state_replays_the_noise_sequence(noisy_plant, version):
    f = fmi_calls(version)
    a, b = noisy_plant(version), noisy_plant(version)
    _noise_sequence(a, 0, 20)
    state = a.call(f["get"])
    first = _noise_sequence(a, 20, 30)
    assert [index for _, index in first] == list(range(20, 50))
    a.call(f["set"], state)
    assert _noise_sequence(a, 20, 30) == first
    b.call(f["set"], b.call(f["de"], a.call(f["ser"], state)))  # into another instance, through bytes
    assert _noise_sequence(b, 20, 30) == first


# ---------------------------------------------------------------- contact
def test_contact_force_pushes_back_only_on_the_wall(k0):
    df = k0("contact", 3)
    p = plant_faults("contact")
    q, qd, f = (df[c].to_numpy() for c in ("plant.q", "plant.qd", "plant.f_contact"))
    on = q > p["q_wall"]
    assert on.sum() > 1000 and (~on).sum() > 1000
    assert np.all(f <= 0.0) and np.all(f[~on] == 0.0) and np.min(f) < -10.0
    expected = np.minimum(0.0, p["wall_stiffness"] * (p["q_wall"] - q[on]) - p["wall_damping"] * qd[on])
    np.testing.assert_allclose(f[on], expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("version", (2, 3))
def test_plant_pressed_on_a_wall_rests_at_the_spring_deflection(fmu_paths, version):
    """A constant 50 N into a wall at q = 0 (1e5 N/m): at rest q = 50 N / 1e5 N/m, f_contact = -50 N."""
    r = simulate_fmu(str(fmu_paths["Plant", version]), stop_time=2.0, step_size=1e-3, output_interval=1e-3,
                     start_values={"u": 50.0, "d_amp": 0.0, "wall_stiffness": 1e5, "wall_damping": 100.0, "n_sub": 10})
    assert r["q"][-1] == pytest.approx(5e-4, rel=1e-6)
    assert r["f_contact"][-1] == pytest.approx(-50.0, rel=1e-6)
    assert np.all(r["f_contact"] <= 0.0)


def test_contact_with_one_rk4_substep_is_converged(fmu_dir, k0):
    """The wall (1e5 N/m: sqrt(k/m) h = 2.6e-3) needs no RK4 sub-steps at h = 1e-5: 8 sub-steps
    change q by 2e-7 and the contact force by 2e-5 relative (measured; the force's kink at the
    onset of contact, inside a step, is what limits RK4 there), its peak by 3e-7."""
    fine = run(fmu_dir, "contact", HORIZON["contact"], **{"controller.k": 0.0, "plant.n_sub": 8})
    coarse = k0("contact", 3)
    assert rel(coarse["plant.q"], fine["plant.q"]) < 1e-6
    assert rel(coarse["plant.f_contact"], fine["plant.f_contact"]) < 1e-4
    assert coarse["plant.f_contact"].min() == pytest.approx(fine["plant.f_contact"].min(), rel=1e-5)


# ---------------------------------------------------------------- actuator loss
def test_actuator_loss_makes_the_plant_ignore_u_in_the_window(k0):
    df = k0("actuator_loss", 3)
    p = plant_faults("actuator_loss")
    t, u = df.index.to_numpy(), df["controller.u"].to_numpy()
    qd = df["plant.qd"].to_numpy()
    integrated = df["plant.m"] * df["plant.qdd"] + df["plant.c"] * qd * np.abs(qd) - 0.1 * np.sin(t)  # from the plant
    inside = (t >= p["loss_start"] - 1e-9) & (t < p["loss_end"] - 1e-9)
    scale = np.max(np.abs(u))
    assert inside.sum() == round((p["loss_end"] - p["loss_start"]) / H)
    assert np.all(u[inside] != 0.0) and np.max(np.abs(u[inside])) > 10.0  # the controller keeps commanding...
    assert np.all(df["plant.u_applied"].to_numpy()[inside] == 0.0)  # ...the actuator delivers nothing
    assert np.max(np.abs(integrated.to_numpy()[inside])) < 1e-9 * scale
    np.testing.assert_array_equal(df["plant.u_applied"].to_numpy()[~inside], u[~inside])
    assert np.max(np.abs((integrated.to_numpy() - u)[~inside])) < 1e-9 * scale


@pytest.mark.parametrize("version", (2, 3))
def test_actuator_loss_window_edges_are_communication_points(fmu_paths, version):
    """u = 1 N on a frictionless 3 kg plant, lost on [0.01, 0.02) at h = 1e-3: the velocity
    grows by h/3 per step except in exactly the ten steps of the window."""
    r = simulate_fmu(str(fmu_paths["Plant", version]), stop_time=0.03, step_size=1e-3, output_interval=1e-3,
                     start_values={"u": 1.0, "c0": 0.0, "c1": 0.0, "m1": 0.0, "d_amp": 0.0,
                                   "loss_start": 0.01, "loss_end": 0.02})
    dv = np.diff(r["qd"]) * 3.0 / 1e-3
    np.testing.assert_allclose(dv, [0.0 if 10 <= k < 20 else 1.0 for k in range(30)], atol=1e-9)
    assert np.all(r["u_applied"][10:20] == 0.0) and np.all(r["u_applied"][20:] == 1.0)


# ---------------------------------------------------------------- the command line
@pytest.mark.parametrize("name", FAULTS)
def test_psmc_simulate_runs_each_fault_with_pid(fmu_dir, monkeypatch, tmp_path, name):
    monkeypatch.setattr("psmc_cosim.building.build.DEFAULT_BUILD_DIR", fmu_dir)
    out = tmp_path / f"{name}.csv"
    assert main(["simulate", name, "--controller", "PID", "--step", "1e-5", "--stop", "0.01", "--out", str(out)]) == 0
    df = read_result(out)
    assert len(df) == 1001 and "plant.f_contact" in df and "plant.q_meas" in df


# ---------------------------------------------------------------- the report's Faults section
def test_fault_recovery_metric_on_a_known_signal():
    """The error grows to E = 0.00999 during the fault on [1, 2), then rings down as
    0.01 exp(-3 tau) cos(2 pi tau), tau = t - 2: its first swing past the reference, at
    tau* = (pi - atan(3 / (2 pi))) / (2 pi), is the overshoot; settled (2 % of |E|) after ~1.3 s."""
    t = np.arange(0, 4, 1e-3)
    e = np.where(t < 1, 0, np.where(t < 2, 0.01 * (t - 1), 0.01 * np.exp(-3 * (t - 2)) * np.cos(np.pi * (t - 2) / 0.5)))
    E, ov, ts = metrics.fault_recovery(t, e, np.zeros_like(t), 1.0, 2.0, 2.0)
    assert E == pytest.approx(0.00999, abs=1e-5)
    tau = (np.pi - np.arctan(3 / (2 * np.pi))) / (2 * np.pi)
    assert ov == pytest.approx(-100 * np.exp(-3 * tau) * np.cos(2 * np.pi * tau) / 0.999, rel=1e-4)
    assert 1.0 < ts < 1.6
    assert metrics.active_window(t, (t >= 1.5) & (t < 2.5)) == pytest.approx((1.5, 2.5))
    assert metrics.active_window(t, t < 0) is None


def _nums(os_psmc, f_psmc, os_c2=None, f_c2=None):
    n = {"actuator_loss_pid": dict(window=(2, 2.5), overshoot=70.0, force=400.0, diverged_at=None),
         "actuator_loss_psmc": dict(window=(2, 2.5), overshoot=os_psmc, force=f_psmc, diverged_at=None),
         "contact_pid": dict(window=(1.5, 2.5), overshoot=2.0, force=160.0, diverged_at=None),
         "contact_psmc": dict(window=(1.5, 2.5), overshoot=3.0, force=90.0, diverged_at=None),
         "sensor_noise_pid": {}, "sensor_noise_psmc": {}}
    if os_c2 is not None:
        n["actuator_loss_psmc_c2_200"] = dict(window=(2, 2.5), overshoot=os_c2, force=f_c2, diverged_at=None)
    return n


def test_fault_verdict_states_what_holds():
    assert faults.fault_verdict(_nums(1.0, 180.0)) == records.HOLDS
    assert faults.fault_verdict(_nums(89.0, 180.0, 1.2, 180.0)) == records.CHANGED
    assert faults.fault_verdict(_nums(89.0, 180.0, 1.2, 500.0)) == records.FAILS  # overdamped, but not low force
    assert faults.fault_verdict(_nums(89.0, 180.0)) == records.FAILS


def test_faults_section_of_the_quick_report(fmu_dir):
    keys = {r.key for r in scenarios.FAULT_RUNS}
    res = measure.measure(quick=True, fmu_dir=fmu_dir, progress=False, only=keys, jobs=2)
    claim, section = faults.faults(res, quick=True)
    assert claim.where == "Section I" and claim.verdict in (records.HOLDS, records.CHANGED, records.FAILS)
    assert "actuator loss (PSMC" in claim.number and "contact with a wall (PSMC" in claim.number
    header, rows = section.table
    assert header == ["fault", "quantity", "PSMC", "PID", "PSMC, c2 = 200"]
    assert {row[0] for row in rows} == set(faults.FAULT_TITLES.values())
    peak_contact = next(row for row in rows if row[1] == "peak contact force |f_contact|")
    assert all(cell.endswith(" N") for cell in peak_contact[2:4])
    assert section.anchor == "faults" and section.svg.count("<svg") == 5
