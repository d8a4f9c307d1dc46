"""The 3-FMU closed loop through the fmpy master, against the independent numpy oracle."""
import numpy as np
import pytest

import oracle
from psmc_cosim.cosim import scenarios
from psmc_cosim.cosim.container import simulate_container
from psmc_cosim.errors import DivergenceError, ParameterError
from psmc_cosim.cosim.master import simulate

H = 1e-5


def run(fmu_dir, stop, version=3, master="gauss-seidel", **params):
    system = scenarios.get("sine").system({f"controller.{k}": v for k, v in params.items()})
    return simulate(system, stop=stop, step=H, fmi_version=version, master=master, fmu_dir=fmu_dir)


def rel(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b))


@pytest.fixture(scope="module")
def oracle_k0():
    return oracle.simulate(1.0, H, k=0.0)


@pytest.fixture(scope="module")
def oracle_paper():
    return oracle.simulate(2.0, H)


@pytest.mark.parametrize("version,path", [(2, "master"), (3, "master"), (3, "container"), (2, "container")])
def test_matches_oracle_without_switching(fmu_dir, oracle_k0, version, path):
    if path == "master":
        df = run(fmu_dir, 1.0, version, k=0.0)
    else:
        df = simulate_container(scenarios.get("sine").system({"controller.k": 0.0}), 1.0, H,
                                fmi_version=version, fmu_dir=fmu_dir)
    assert np.allclose(df.index, oracle_k0["time"], rtol=0, atol=1e-12)
    for col, key in (("plant.q", "q"), ("controller.p", "p"), ("controller.s", "s"), ("controller.u", "u")):
        assert rel(df[col], oracle_k0[key]) < 1e-9, col


def _metrics(t, q, q_d, s):
    after = t >= 1.0
    return np.max(np.abs(q - q_d)[after]), np.max(np.abs(s)[after])


@pytest.mark.parametrize("version", (2, 3))
def test_matches_oracle_metrics_with_paper_switching_gain(fmu_dir, oracle_paper, version):
    df = run(fmu_dir, 2.0, version)
    e_fmu, s_fmu = _metrics(df.index.to_numpy(), df["plant.q"], df["reference.q_d"], df["controller.s"])
    o = oracle_paper
    e_ora, s_ora = _metrics(o["time"], o["q"], o["q_d"], o["s"])
    assert e_fmu == pytest.approx(e_ora, rel=0.05)
    assert s_fmu == pytest.approx(s_ora, rel=0.05)


def test_sine_tracking_error_below_1e4_after_one_second(fmu_dir):
    df = run(fmu_dir, 4.0)
    err = (df["plant.q"] - df["reference.q_d"]).abs()
    assert err[df.index >= 1.0].max() < 1e-4
    assert err[df.index >= 1.0].max() > 0  # the disturbance is felt: not a trivially perfect loop


def test_literal_surface_diverges_and_says_when(fmu_dir):
    with pytest.raises(DivergenceError) as err:
        run(fmu_dir, 3.0, surface="literal")
    assert 0.1 < err.value.time < 3.0
    assert f"t = {err.value.time:.6g}" in str(err.value)
    assert err.value.result.index[-1] <= err.value.time
    assert len(err.value.result) > 1000


def test_proxy_mass_does_not_change_the_plant_trajectory(fmu_dir):
    q = {m_p: run(fmu_dir, 1.0, m_p=m_p)["plant.q"].to_numpy() for m_p in (1e-3, 1.0, 1e3)}
    assert rel(q[1e-3], q[1.0]) < 1e-9
    assert rel(q[1e3], q[1.0]) < 1e-9
    # m_p is really used: f_smc changes with it, the proxy acceleration (f_smc - u)/m_p does not
    runs = {m_p: run(fmu_dir, 0.05, m_p=m_p) for m_p in (1e-3, 1e3)}
    f = {m_p: df["controller.f_smc"].to_numpy() for m_p, df in runs.items()}
    acc = {m_p: (f[m_p] - df["controller.u"].to_numpy()) / m_p for m_p, df in runs.items()}
    assert rel(f[1e3], f[1e-3]) > 0.5
    assert rel(acc[1e3], acc[1e-3]) < 1e-9


def _applied_force(df):
    """The force the plant integrated, from its own outputs: u = m qdd + c qd |qd| - d1."""
    t = df.index.to_numpy()
    qd = df["plant.qd"].to_numpy()
    return df["plant.m"] * df["plant.qdd"] + df["plant.c"] * qd * np.abs(qd) - 0.1 * np.sin(t)


def test_jacobi_feeds_the_plant_a_one_step_old_controller_input(fmu_dir):
    gs = run(fmu_dir, 0.05, k=0.0)
    jac = run(fmu_dir, 0.05, master="jacobi", k=0.0)
    scale = np.max(np.abs(gs["controller.u"]))
    # Gauss-Seidel: the plant gets the u computed from its output at the same t_k
    assert np.max(np.abs(_applied_force(gs) - gs["controller.u"])) < 1e-9 * scale
    # Jacobi: the plant gets u computed from the proxy at t_k but the plant output at t_(k-1)
    p, pd = jac["controller.p"].to_numpy(), jac["controller.pd"].to_numpy()
    q, qd = jac["plant.q"].to_numpy(), jac["plant.qd"].to_numpy()
    stale = 1e4 * (p[1:] - q[:-1]) + 1.0 * (pd[1:] - qd[:-1])
    assert np.max(np.abs(_applied_force(jac).to_numpy()[1:] - stale)) < 1e-9 * scale
    assert np.max(np.abs(_applied_force(jac) - jac["controller.u"])) > 1e-6 * scale


def test_record_every_decimates_without_changing_values(fmu_dir):
    system = scenarios.get("sine").system()
    full = simulate(system, stop=0.01, step=H, fmu_dir=fmu_dir)
    dec = simulate(system, stop=0.01, step=H, record_every=7, fmu_dir=fmu_dir)
    assert dec.index[-1] == pytest.approx(0.01)
    np.testing.assert_array_equal(dec.iloc[:-1].to_numpy(), full.iloc[::7].to_numpy()[: len(dec) - 1])
    np.testing.assert_array_equal(dec.iloc[-1].to_numpy(), full.iloc[-1].to_numpy())


@pytest.mark.parametrize("kwargs,message", [
    ({"step": 0.0}, "step must be a finite number > 0, got 0.0"), ({"step": float("nan")}, "step must be a finite number"),
    ({"stop": 0.0}, "stop must be > start"), ({"stop": 1e-5 * 10.5}, "whole number"),
    ({"master": "newton"}, "master must be one of"), ({"fmi_version": 1}, "fmi version must be 2 or 3"),
])
def test_bad_simulation_arguments(fmu_dir, kwargs, message):
    args = dict(stop=0.01, step=H, fmu_dir=fmu_dir) | kwargs
    with pytest.raises(ParameterError, match=message):
        simulate(scenarios.get("sine").system(), **args)


def test_system_rejects_unknown_and_out_of_range_parameters():
    with pytest.raises(ParameterError, match="controller.D = 0 is out of range, allowed \\(0, inf\\)"):
        scenarios.get("sine").system({"controller.D": 0})
    with pytest.raises(ParameterError, match="surface must be one of reference_acceleration, literal"):
        scenarios.get("sine").system({"controller.surface": "exact"})
    with pytest.raises(ParameterError, match="not a parameter"):
        scenarios.get("sine").system({"plant.q": 1})
    assert scenarios.get("sine").system({"controller.surface": "literal"}).get("controller.surface") == 1
