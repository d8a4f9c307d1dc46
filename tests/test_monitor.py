"""The Monitor FMU against psmc_cosim.analysis.metrics on the same trajectory: every report run (its
first 0.25 s) and the report's runs with jumps of the reference (their --quick horizon),
through the Python master with the Monitor as a fourth instance. The Monitor's outputs at the
last recorded row cover every sample of the run; metrics.py gets the recorded columns."""
import math

import numpy as np
import pytest

from psmc_cosim.analysis import metrics
from psmc_cosim.cosim import scenarios
from psmc_cosim.cosim.master import simulate
from psmc_cosim.cosim.system import with_monitor

MONITOR = {"t0": 0.1, "reach_start": 0.0, "jump_threshold": 1e-3, "window": 1.0, "band": 0.02}
RTOL, RTOL_CHATTER = 1e-12, 1e-9
RUNS = {r.key: r for r in scenarios.REPORT_RUNS}
JUMPING = ("square_psmc", "square_pid_small", "gap_psmc")


def _trajectory(fmu_dir, run, stop, version=3):
    df = simulate(with_monitor(run.system(quick=True), MONITOR), stop=stop, step=run.step, fmi_version=version,
                  fmu_dir=fmu_dir)
    return df.index.to_numpy(), df, df.iloc[-1]


def _close(a, b, rtol):
    assert a == pytest.approx(b, rel=rtol, abs=0.0), (a, b)


def _check_surface_and_error(t, df, last):
    # e1 is the controller's (a PID's e): the measured error, the same as q - q_d without sensor noise
    e1 = df["controller.e1" if "controller.e1" in df else "controller.e"].to_numpy()
    _close(last["monitor.max_e1"], metrics.max_tracking_error(t, e1, 0.0 * e1, MONITOR["t0"]), RTOL)
    if "controller.s" in df:
        s = df["controller.s"].to_numpy()
        tr = metrics.reaching_time(t, s, MONITOR["reach_start"])
        assert last["monitor.reaching_time"] == (tr if math.isfinite(tr) else -1.0)
        if math.isfinite(tr):
            _close(last["monitor.sup_s"], metrics.sup_after(t, s, tr), RTOL)


def _check_chattering(t, df, last):
    for name, column in (("u", "controller.u"), ("q", "plant.q"), ("p", "controller.p")):
        if column in df:
            _close(last[f"monitor.chattering_{name}"], metrics.chattering_index(t, df[column].to_numpy()),
                   RTOL_CHATTER)


@pytest.mark.parametrize("key", list(RUNS))
def test_monitor_equals_metrics_on_every_report_run(fmu_dir, key):
    t, df, last = _trajectory(fmu_dir, RUNS[key], 0.25)
    assert last["monitor.samples"] == len(t)
    _check_surface_and_error(t, df, last)
    _check_chattering(t, df, last)
    assert last["monitor.diverged"] == 0 and last["monitor.diverged_at"] == -1.0


def _jumps(t, q_d):
    dq = np.diff(q_d)
    return [(float(t[i + 1]), float(dq[i])) for i in np.nonzero(np.abs(dq) > MONITOR["jump_threshold"])[0]]


@pytest.mark.parametrize("key", JUMPING)
def test_monitor_overshoot_and_settling_after_each_jump(fmu_dir, key):
    run = RUNS[key]
    t, df, last = _trajectory(fmu_dir, run, run.quick_stop)
    q, q_d = df["plant.q"].to_numpy(), df["reference.q_d"].to_numpy()
    jumps = _jumps(t, q_d)
    assert jumps and last["monitor.jumps"] == len(jumps)
    # each window ends at the next jump (the Monitor closes it there)
    ends = [tj for tj, _ in jumps[1:]] + [math.inf]
    width = [min(MONITOR["window"], end - tj) for (tj, _), end in zip(jumps, ends)]
    os_ = [metrics.overshoot(t, q, q_d, tj, dj, w) for (tj, dj), w in zip(jumps, width)]
    ts = [metrics.settling_time(t, q, q_d, tj, dj, w, MONITOR["band"]) for (tj, dj), w in zip(jumps, width)]
    _close(last["monitor.overshoot"], max(os_), RTOL)
    settled = [x for x in ts if math.isfinite(x)]
    assert last["monitor.unsettled"] == len(ts) - len(settled)
    _close(last["monitor.settling_time"], max(settled, default=0.0), RTOL)
    _check_chattering(t, df, last)


def test_monitor_flags_divergence_at_its_limit(fmu_dir):
    """With q_limit at half the largest |q| of the run, the Monitor names the first sample past it."""
    run = RUNS["sine"]
    df = simulate(with_monitor(run.system(quick=True)), stop=0.3, step=run.step, fmu_dir=fmu_dir)
    limit = 0.5 * float(np.max(np.abs(df["plant.q"].to_numpy())))
    df = simulate(with_monitor(run.system(quick=True), {"q_limit": limit}), stop=0.3, step=run.step, fmu_dir=fmu_dir)
    past = df.index[np.abs(df["plant.q"].to_numpy()) > limit]
    last = df.iloc[-1]
    assert last["monitor.diverged"] == 1 and last["monitor.diverged_at"] == past[0] > 0


def test_monitor_fmi_versions_agree(fmu_dir):
    """FMI 2 and FMI 3 builds of the Monitor give the same numbers, bit for bit."""
    run = RUNS["square_psmc"]
    _, _, a = _trajectory(fmu_dir, run, 1.2, 2)
    _, _, b = _trajectory(fmu_dir, run, 1.2, 3)
    names = [c for c in a.index if c.startswith("monitor.")]
    assert [a[c] for c in names] == [b[c] for c in names]


# ---------------------------------------------------------------- the report's bound and fault quantities
def _stretch_sups(t, s, jumps, signals, w):
    """The report's definition: over the stretches between the reference's jumps, each from its
    own reaching time, the sup of each signal; "w" over consecutive samples both inside."""
    starts = [0.0] + [tj for tj, _ in jumps]
    sup, first = dict.fromkeys((*signals, "w"), 0.0), None
    for a, b in zip(starts, starts[1:] + [np.inf]):
        tr = metrics.reaching_time(t, s, a)
        if not tr < b:
            continue
        first = tr if first is None else first
        mask = (t >= tr) & (t < b)
        for name, x in signals.items():
            sup[name] = max(sup[name], float(np.max(x[mask])))
        both = mask[:-1] & mask[1:]
        if both.any():
            sup["w"] = max(sup["w"], float(np.max(np.abs(w[both]))))
    return first, sup


@pytest.mark.parametrize("key", ["sine", "square_psmc", "gap_psmc_c2_200", "sine_mp_small"])
def test_monitor_bound_quantities_equal_their_definitions(fmu_dir, key):
    from psmc_cosim.analysis import bounds

    run = RUNS[key]
    system = run.system(quick=True)
    df = simulate(with_monitor(system, MONITOR | {"settle": 0.2}), stop=run.quick_stop, step=run.step, fmu_dir=fmu_dir)
    t, last, col = df.index.to_numpy(), df.iloc[-1], lambda c: df[c].to_numpy()
    s, d = col("controller.s"), metrics.lumped_disturbance(col("plant.qdd"), col("controller.fhat1"))
    g = np.abs(system.get("controller.c2") + col("controller.dfhat1_dx2"))
    signals = dict(s=np.abs(s), d=np.abs(d), g=g, gd=np.abs(g * d), qdd=np.abs(col("plant.qdd")),
                   acc=np.abs((col("controller.f_smc") - col("controller.u")) / system.get("controller.m_p")),
                   slip=np.abs(col("controller.pd") - col("plant.qd")))
    w = bounds.measured_w(s, run.step, system.get("controller.k"), system.get("controller.lambda"))
    first, sup = _stretch_sups(t, s, _jumps(t, col("reference.q_d")), signals, w)
    assert last["monitor.reaching_time"] == first
    for name, column in (("s", "sup_s"), ("d", "sup_d"), ("g", "sup_g"), ("gd", "sup_gd"), ("qdd", "sup_qdd"),
                         ("acc", "sup_acc"), ("slip", "sup_slip"), ("w", "sup_w")):
        _close(last[f"monitor.{column}"], sup[name], RTOL)
    _close(last["monitor.max_dfhat1_dx2"], float(np.max(col("controller.dfhat1_dx2"))), RTOL)
    _close(last["monitor.kappa"], metrics.sup_after(t, s + d, first), RTOL)
    _close(last["monitor.sup_e1_settled"], metrics.sup_after(t, col("controller.e1"), first + 0.2), RTOL)


@pytest.mark.parametrize("key", ["actuator_loss_psmc", "contact_psmc", "contact_pid"])
def test_monitor_fault_recovery_equals_metrics(fmu_dir, key):
    run = RUNS[key]
    system = run.system(quick=True)
    df = simulate(with_monitor(system, MONITOR), stop=run.quick_stop, step=run.step, fmu_dir=fmu_dir)
    t, last, col = df.index.to_numpy(), df.iloc[-1], lambda c: df[c].to_numpy()
    if run.scenario == "contact":
        window = metrics.active_window(t, col("plant.f_contact") != 0)
    else:
        window = (system.get("plant.loss_start"), system.get("plant.loss_end"))
    assert (last["monitor.fault_start_time"], last["monitor.fault_end_time"]) == pytest.approx(window, rel=0, abs=1e-12)
    # the Monitor's recovery window runs to the end of the run, its last sample included
    E, os_, ts = metrics.fault_recovery(t, col("plant.q"), col("reference.q_d"), *window, np.inf)
    _close(last["monitor.fault_error"], E, RTOL)
    _close(last["monitor.recovery_overshoot"], os_, RTOL)
    assert last["monitor.recovery_settling"] == (ts if math.isfinite(ts) else -1.0)
    _close(last["monitor.recovery_force"], metrics.sup_after(t, col("plant.u_applied"), window[1]), RTOL)
    _close(last["monitor.peak_contact"], float(np.max(np.abs(col("plant.f_contact")))), RTOL)
    _close(last["monitor.peak_u"], float(np.max(np.abs(col("controller.u")))), RTOL)


def test_monitor_sensor_noise_std_equals_numpy(fmu_dir):
    run = RUNS["sensor_noise_psmc"]
    df = simulate(with_monitor(run.system(quick=True), MONITOR), stop=0.2, step=run.step, fmu_dir=fmu_dir)
    last, col = df.iloc[-1], lambda c: df[c].to_numpy()
    assert last["monitor.noise_q_std"] == pytest.approx(np.std(col("plant.q_meas") - col("plant.q")), rel=1e-9)
    assert last["monitor.noise_qd_std"] == pytest.approx(np.std(col("plant.qd_meas") - col("plant.qd")), rel=1e-9)
    assert last["monitor.noise_q_std"] > 0


# ---------------------------------------------------------------- the operating box (psmc check --plant's premises)
@pytest.mark.parametrize("version", (2, 3))
def test_monitor_range_and_box_exit_equal_metrics(fmu_dir, version):
    """min/max of q, qd, u and the first exit from a box that q leaves part-way (qd's and u's
    bounds wide), then one that u leaves first: the Monitor equals metrics.signal_range / box_exit."""
    run = RUNS["sine"]
    system = run.system(quick=True)
    df = simulate(with_monitor(system), stop=0.2, step=run.step, fmi_version=version, fmu_dir=fmu_dir)
    signals = {"q": df["plant.q"].to_numpy(), "qd": df["plant.qd"].to_numpy(), "u": df["controller.u"].to_numpy()}
    last = df.iloc[-1]
    for name, x in signals.items():
        assert (last[f"monitor.min_{name}"], last[f"monitor.max_{name}"]) == metrics.signal_range(x)
    assert last["monitor.box_exit_time"] == -1.0 and last["monitor.box_exit_signal"] == 0
    q_high = 0.5 * float(signals["q"].max())
    u_high = 0.5 * float(signals["u"].max())
    for box in ({"q": (-1.0, q_high), "qd": (-10.0, 10.0), "u": (-1e3, 1e3)},
                {"q": (-1.0, 1.0), "qd": (-10.0, 10.0), "u": (-1e3, u_high)}):
        params = {f"box_{n}_{side}": b[i] for n, b in box.items() for i, side in enumerate(("low", "high"))}
        df = simulate(with_monitor(system, params), stop=0.2, step=run.step, fmi_version=version, fmu_dir=fmu_dir)
        t_exit, which = metrics.box_exit(df.index.to_numpy(), signals, box)
        assert 0 < t_exit and which == (1 if box["q"][1] == q_high else 3)
        last = df.iloc[-1]
        assert last["monitor.box_exit_time"] == t_exit and last["monitor.box_exit_signal"] == which
        for name, x in signals.items():  # each signal's own first exit
            assert last[f"monitor.box_exit_{name}"] == metrics.box_exit(df.index.to_numpy(), {name: x},
                                                                        {name: box[name]})[0]


def test_monitor_s_exit_time_is_the_first_sample_after_reaching_past_s_limit(fmu_dir):
    run = RUNS["sine"]
    df = simulate(with_monitor(run.system(quick=True)), stop=0.1, step=run.step, fmu_dir=fmu_dir)
    t, s = df.index.to_numpy(), df["controller.s"].to_numpy()
    tr = metrics.reaching_time(t, s)
    limit = 0.5 * metrics.sup_after(t, s, tr)
    df = simulate(with_monitor(run.system(quick=True), {"s_limit": limit}), stop=0.1, step=run.step, fmu_dir=fmu_dir)
    after = (t >= tr) & (np.abs(s) > limit)
    assert df.iloc[-1]["monitor.s_exit_time"] == t[after][0] >= tr
    df = simulate(with_monitor(run.system(quick=True), {"s_limit": 2 * limit}), stop=0.1, step=run.step, fmu_dir=fmu_dir)
    assert df.iloc[-1]["monitor.s_exit_time"] == -1.0
