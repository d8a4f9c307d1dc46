"""Misuse of the FMUs gives error statuses with a message, never a crash."""
import math

import pytest

from psmc_cosim.building.components import load
from psmc_cosim.cosim.slave import FMUError, Slave

VERSIONS = (2, 3)


@pytest.fixture
def open_slave(fmu_paths):
    opened = []

    def make(name, version, instance="x"):
        slave = Slave(fmu_paths[name, version], instance)
        opened.append(slave)
        return slave

    yield make
    for s in opened:
        s.free()


def _set_real(slave, vrs, values):
    slave.call("setReal" if slave.version == 2 else "setFloat64", vrs, values)


def _get_real(slave, vrs):
    return slave.call("getReal" if slave.version == 2 else "getFloat64", vrs)


def _step(slave, t, h):
    return slave.call("doStep", t, h)


def _vr(component, name):
    return load(component).variable(name).vr


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("param,value,allowed", [
    ("D", 0.0, "(0, inf)"), ("m_hat", 0.0, "(0, inf)"), ("m_hat", -1.0, "(0, inf)"),
    ("m_p", 0.0, "(0, inf)"), ("k", -1.0, "[0, inf)"), ("P", math.nan, "finite"),
    ("c1", math.inf, "finite"), ("lambda", -0.5, "[0, inf)"),
])
def test_bad_controller_parameter_is_rejected_with_its_name(open_slave, version, param, value, allowed):
    slave = open_slave("PSMC", version)
    with pytest.raises(FMUError) as err:
        _set_real(slave, [_vr("PSMC", param)], [value])
    assert f"'{param}'" in str(err.value) and allowed in str(err.value)


@pytest.mark.parametrize("version", VERSIONS)
def test_integer_parameter_out_of_range(open_slave, version):
    slave = open_slave("PSMC", version)
    with pytest.raises(FMUError, match="'surface' = 2 is out of range, allowed \\[0, 1\\]"):
        slave.call("setInteger" if version == 2 else "setInt32", [_vr("PSMC", "surface")], [2])


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("component,params,message", [
    ("Plant", {"m1": 3.0}, "m1 .* must be < m0"),
    ("Reference", {"gap_start": 5.0, "gap_end": 3.0}, "gap_end .* must be >= gap_start"),
])
def test_cross_parameter_checks_fail_at_initialization(open_slave, version, component, params, message):
    slave = open_slave(component, version)
    slave.set_parameters(load(component), params)
    slave.initialize()
    with pytest.raises(FMUError, match=message):
        slave.call("exitInitializationMode")


@pytest.mark.parametrize("version", VERSIONS)
def test_out_of_order_calls_are_errors(open_slave, version):
    q = _vr("Plant", "q")
    slave = open_slave("Plant", version)
    with pytest.raises(FMUError, match="must not be called in state Instantiated"):
        _step(slave, 0.0, 1e-3)
    slave = open_slave("Plant", version)
    with pytest.raises(FMUError, match="must not be called in state Instantiated"):
        _get_real(slave, [q])
    slave = open_slave("Plant", version)
    with pytest.raises(FMUError, match="must not be called in state Instantiated"):
        slave.call("exitInitializationMode")


@pytest.mark.parametrize("version", VERSIONS)
def test_misuse_in_step_mode_is_an_error_and_reset_recovers(open_slave, version):
    slave = open_slave("Plant", version)
    slave.initialize()
    slave.call("exitInitializationMode")
    with pytest.raises(FMUError, match="'m0' .*cannot be set in state Step Mode"):
        _set_real(slave, [_vr("Plant", "m0")], [4.0])
    slave.call("reset")  # Error -> Instantiated
    slave.initialize()
    slave.call("exitInitializationMode")
    with pytest.raises(FMUError, match="does not match the instance time"):
        _step(slave, 1.0, 1e-3)
    slave = open_slave("Plant", version)
    slave.initialize()
    slave.call("exitInitializationMode")
    with pytest.raises(FMUError, match="communicationStepSize must be a finite number > 0"):
        _step(slave, 0.0, -1e-3)


@pytest.mark.parametrize("version", VERSIONS)
def test_bad_variable_access(open_slave, version):
    slave = open_slave("Plant", version)
    with pytest.raises(FMUError, match="unknown value reference 999"):
        _set_real(slave, [999], [1.0])
    slave = open_slave("Plant", version)
    with pytest.raises(FMUError, match="'n_sub' .* is not of type Real"):
        _set_real(slave, [_vr("Plant", "n_sub")], [2.0])
    slave = open_slave("Plant", version)
    with pytest.raises(FMUError, match="'q' \\(causality output/local/independent\\) cannot be set"):
        _set_real(slave, [_vr("Plant", "q")], [1.0])
    slave = open_slave("Plant", version)
    with pytest.raises(FMUError, match="'u' must be a finite number"):
        _set_real(slave, [_vr("Plant", "u")], [math.nan])


@pytest.mark.parametrize("version", VERSIONS)
def test_unsupported_functions_return_errors(open_slave, version):
    slave = open_slave("PSMC", version)
    slave.initialize()
    with pytest.raises(FMUError, match="GetDirectionalDerivative is not supported by PSMC"):
        slave.call("getDirectionalDerivative", [_vr("PSMC", "u")], [_vr("PSMC", "q")], [1.0])


@pytest.mark.parametrize("version", VERSIONS)
def test_wrong_instantiation_token_is_refused(fmu_paths, version):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave
    path = fmu_paths["PSMC", version]
    md = read_model_description(path)
    cls = FMU2Slave if version == 2 else FMU3Slave
    fmu = cls(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=extract(path),
              modelIdentifier=md.coSimulation.modelIdentifier)
    with pytest.raises(Exception, match="(?i)instantiate"):
        fmu.instantiate()


@pytest.mark.parametrize("version", VERSIONS)
def test_two_instances_in_one_process_are_independent(open_slave, version):
    """Two plants with different inputs, stepped interleaved, equal the runs done alone."""
    u, q = _vr("Plant", "u"), _vr("Plant", "q")

    def run(slaves, forces, n=200):
        for s in slaves:
            s.initialize()
            s.call("exitInitializationMode")
        for i in range(n):
            for s, f in zip(slaves, forces):
                _set_real(s, [u], [f])
                _step(s, i * 1e-3, 1e-3)
        return [_get_real(s, [q])[0] for s in slaves]

    together = run([open_slave("Plant", version, "a"), open_slave("Plant", version, "b")], [1.0, -5.0])
    alone_a = run([open_slave("Plant", version, "c")], [1.0])
    alone_b = run([open_slave("Plant", version, "d")], [-5.0])
    assert together == alone_a + alone_b
    assert together[0] != together[1]
