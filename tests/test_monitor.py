"""The Monitor FMU against psmc_cosim.metrics on the same trajectory: every report run (its
first 0.25 s) and the report's runs with jumps of the reference (their --quick horizon),
through the Python master with the Monitor as a fourth instance. The Monitor's outputs at the
last recorded row cover every sample of the run; metrics.py gets the recorded columns."""
import math

import numpy as np
import pytest

from psmc_cosim import metrics, scenarios
from psmc_cosim.master import simulate
from psmc_cosim.system import with_monitor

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
