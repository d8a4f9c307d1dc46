"""FMU state: get, set, serialize and de-serialize, both FMI versions."""
import pytest
from fmu_calls import fmi_calls

from psmc_cosim.building.components import load
from psmc_cosim.cosim.master import FMUError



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
