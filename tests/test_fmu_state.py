"""FMU state: get, set, serialize and de-serialize, both FMI versions."""
import pytest
from fmu_calls import fmi_calls

from psmc_cosim.building.components import load
from psmc_cosim.cosim.slave import FMUError



def _advance(slave, n, t0, h=1e-3, force=1.0):
    f = fmi_calls(slave.version)
    u = load("Plant").variable("u").vr
    for i in range(n):
        slave.call(f["set_real"], [u], [force])
        slave.call("doStep", t0 + i * h, h)
    return slave.call(f["get_real"], [load("Plant").variable("q").vr])[0]


@pytest.mark.parametrize("version", (2, 3))
def test_restoring_a_state_replays_the_same_trajectory(open_plant, version):
    f = fmi_calls(version)
    slave = open_plant(version)
    _advance(slave, 50, 0.0)
    state = slave.call(f["get"])
    first = _advance(slave, 50, 0.05)
    slave.call(f["set"], state)
    again = _advance(slave, 50, 0.05)
    assert again == first and first != 0.0
    # a different input from the restored state gives a different result
    slave.call(f["set"], state)
    assert _advance(slave, 50, 0.05, force=-1.0) != first
    slave.call(f["free"], state)


@pytest.mark.parametrize("version", (2, 3))
def test_serialized_state_round_trips_into_another_instance(open_plant, version):
    f = fmi_calls(version)
    a, b = open_plant(version), open_plant(version)
    _advance(a, 30, 0.0)
    data = a.call(f["ser"], a.call(f["get"]))
    expected = _advance(a, 20, 0.03)
    b.call(f["set"], b.call(f["de"], data))
    assert _advance(b, 20, 0.03) == expected


@pytest.mark.parametrize("version", (2, 3))
def test_foreign_bytes_are_refused(open_plant, fmu_paths, version):
    f = fmi_calls(version)
    slave = open_plant(version)
    data = bytearray(slave.call(f["ser"], slave.call(f["get"])))
    data[0] ^= 0xFF  # not the Plant's instantiation token any more
    with pytest.raises(FMUError, match="not a serialized Plant state"):
        slave.call(f["de"], bytes(data))


# ---------------------------------------------------------------- the Monitor's box in its state
def _monitor(fmu_paths, version, parameters):
    from psmc_cosim.cosim.slave import Slave

    slave = Slave(str(fmu_paths["Monitor", version]), "monitor")
    slave.set_parameters(load("Monitor"), parameters)
    slave.initialize()
    slave.call("exitInitializationMode")
    return slave


def _feed(slave, qds, t0, h=0.125):
    """Feed qd = each of ``qds`` (other inputs 0), one step each; the box outputs after the last."""
    f, monitor = fmi_calls(slave.version), load("Monitor")
    for i, qd in enumerate(qds):
        slave.call(f["set_real"], [monitor.variable("qd").vr], [qd])
        slave.call("doStep", t0 + i * h, h)
    names = ("box_exit_time", "box_exit_signal", "box_exit_qd", "min_qd", "max_qd")
    return dict(zip(names, slave.call(f["get_real"], [monitor.variable(n).vr for n in names])))


@pytest.mark.parametrize("version", (2, 3))
def test_the_monitor_state_keeps_the_box_and_refuses_a_corrupted_exit_signal(fmu_paths, version):
    import struct

    f = fmi_calls(version)
    a = _monitor(fmu_paths, version, {"box_qd_low": -1.0, "box_qd_high": 1.0})
    b = _monitor(fmu_paths, version, {"box_qd_low": -1.0, "box_qd_high": 1.0})
    try:
        _feed(a, [0.5, 0.75, 1.5], 0.0)                 # qd leaves at the third sample, t = 0.25
        data = a.call(f["ser"], a.call(f["get"]))
        expected = _feed(a, [-2.0, 0.0], 0.375)
        assert expected == {"box_exit_time": 0.25, "box_exit_signal": 2.0, "box_exit_qd": 0.25, "min_qd": -2.0,
                            "max_qd": 1.5}
        b.call(f["set"], b.call(f["de"], data))
        assert _feed(b, [-2.0, 0.0], 0.375) == expected
        pattern = struct.pack("=dd", 0.25, 2.0)       # box_exit_time, box_exit_signal: state and outputs
        assert pattern in data
        b.call(f["set"], b.call(f["de"], data.replace(pattern, struct.pack("=dd", 0.25, 7.5))))
        with pytest.raises(FMUError, match="corrupted running state"):
            _feed(b, [0.0], 0.375)
    finally:
        a.free()
        b.free()
