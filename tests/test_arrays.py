"""Array variables (issue 21): sized components, FMI 2 elements and FMI 3 arrays, System
connections and parameters of arrays, and the n-DOF Reference, PID and Envelope FMUs."""
import ctypes
import dataclasses
import re
import subprocess

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from psmc_cosim.building import components
from psmc_cosim.building.build import ensure_fmu, render
from psmc_cosim.building.components import MAX_DOF, Variable, load, sized
from psmc_cosim.cosim.master import simulate
from psmc_cosim.cosim.slave import FMUError, Slave
from psmc_cosim.cosim.system import System
from psmc_cosim.errors import ParameterError

SIZED = ("Reference2", "PID2", "Envelope2", "Reference12", "PID12", "Envelope12")


@pytest.fixture(scope="module")
def sized_dir(tmp_path_factory):
    """The sized FMUs and the scalar ones the loops here use, both FMI versions, this machine's platform."""
    out = tmp_path_factory.mktemp("sized")
    for name in (*SIZED, "Reference", "PID", "Plant"):
        for version in (2, 3):
            ensure_fmu(name, version, out)
    return out


# ---------------------------------------------------------------- declarations
def test_sized_component_has_one_variable_per_element():
    one, two = load("PID"), load("PID", n=2)
    assert load("PID2") is two and two.name == "PID2" and two.n == 2 and one.n == 1
    assert [v.vr for v in two.variables] == list(range(len(two.variables)))
    assert len(two.variables) == 1 + 2 * (len(one.variables) - 1)  # time, then every variable twice
    q = two.array("q")
    assert [(v.name, v.base, v.index, v.dims) for v in q] == [("q[1]", "q", (1,), (2,)), ("q[2]", "q", (2,), (2,))]
    assert q[1].vr == q[0].vr + 1
    assert two.variable("u[2]").depends == ("q[1]", "q[2]", "qd[1]", "qd[2]", "q_d[1]", "q_d[2]", "qd_d[1]", "qd_d[2]")
    assert two.token != one.token and load("PID", n=3).token != two.token
    # n = 1: the scalars of today, named as today
    assert all(v.index == () and v.dims == () and v.base == v.name for v in one.variables)
    assert one.array("q") == [one.variable("q")]


def test_envelope_memory_grows_with_n():
    assert load("Envelope").memory == 17
    assert load("Envelope", n=3).memory == 1 + 2 * 8 * 3


@pytest.mark.parametrize("n", [0, MAX_DOF + 1, 2.0, True])
def test_n_out_of_range_is_a_parameter_error(n):
    with pytest.raises(ParameterError, match=re.escape(f"1..{MAX_DOF}")):
        load("Reference", n=n)


def test_sized_name_out_of_range_names_the_range():
    with pytest.raises(ParameterError, match=f"2..{MAX_DOF}"):
        load("Reference13")
    with pytest.raises(ParameterError, match="unknown component"):
        load("Nothing2")


def test_sized_generated_declaration_takes_per_element_values():
    """A generated component (the spec branch's) sized with per-element starts and ranges."""
    base = load("PID")
    gains = Variable(name="g", vr=0, causality="parameter", variability="fixed", start=1.0, min=0.0,
                     shape=("n",), per_element=(("start", (1.0, 2.0, 3.0)), ("max", (5.0, 6.0, 7.0))))
    matrix = Variable(name="J", vr=0, causality="output", variability="continuous", shape=("n", "n"))
    mine = sized(dataclasses.replace(base, name="MyPID", variables=(*base.variables, gains, matrix)), 3)
    assert mine.name == "MyPID3"
    assert [(v.start, v.max) for v in mine.array("g")] == [(1.0, 5.0), (2.0, 6.0), (3.0, 7.0)]
    assert [v.name for v in mine.array("J")][:4] == ["J[1,1]", "J[1,2]", "J[1,3]", "J[2,1]"]
    assert mine.array("J")[0].dims == (3, 3)
    assert sized(mine, 3, name="Other").name == "Other"
    with pytest.raises(ParameterError, match="g: start has 3 values, expected a scalar or 4"):
        sized(dataclasses.replace(base, variables=(*base.variables, gains)), 4)
    xml = render(mine, 3)["modelDescription.xml"]  # FMI 3: the loosest range of the elements
    assert re.search(r'<Float64 name="g" valueReference="\d+" causality="parameter" variability="fixed" '
                     r'initial="exact" start="1 2 3" min="0" max="7" description="">\s*<Dimension start="3"/>', xml)
    # every one of PID's 13 n-vectors and g once, J twice
    assert xml.count('<Dimension start="3"/>') == (len(base.variables) - 1) + 1 + 2


# ---------------------------------------------------------------- the FMUs pass both checkers
CASES = [(name, v) for name in SIZED for v in (2, 3)]


@pytest.mark.parametrize("name,version", CASES)
def test_sized_fmus_pass_fmpy_validation(sized_dir, name, version):
    assert validate_fmu(str(sized_dir / f"fmi{version}" / f"{name}.fmu")) == []


@pytest.mark.parametrize("name,version", CASES)
def test_sized_fmus_pass_fmutool_check(sized_dir, name, version):
    proc = subprocess.run(["fmutool", "-input", str(sized_dir / f"fmi{version}" / f"{name}.fmu"), "-check"],
                          capture_output=True, text=True)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert f"compliant with FMI-{version}.0" in out and "No semantic error" in out, out
    assert not re.search(r"^\s*ERROR", out, re.M), out


def test_fmi3_description_has_one_array_variable(sized_dir):
    from fmpy import read_model_description
    md = read_model_description(str(sized_dir / "fmi3" / "Reference2.fmu"))
    q_d = next(v for v in md.modelVariables if v.name == "q_d")
    assert [int(d.start) for d in q_d.dimensions] == [2] and q_d.valueReference == load("Reference2").array("q_d")[0].vr
    assert [o.variable.name for o in md.outputs] == ["q_d", "qd_d", "qdd_d", "qddd_d"]
    md2 = read_model_description(str(sized_dir / "fmi2" / "Reference2.fmu"))
    assert [v.name for v in md2.modelVariables] == [v.name for v in load("Reference2").variables]


# ---------------------------------------------------------------- FMI 3 get/set of arrays
@pytest.fixture
def pid2_fmi3(sized_dir):
    slave = Slave(sized_dir / "fmi3" / "PID2.fmu", "pid2")
    yield slave
    slave.free()


def _raw(slave, name, vrs, n_values, values=None):
    """fmi3Get/SetFloat64 with ``vrs`` and nValues = ``n_values`` (a buffer of that many doubles)."""
    vr = (ctypes.c_uint32 * len(vrs))(*vrs)
    buf = (ctypes.c_double * max(n_values, 1))(*(values or []))
    status = slave.raw(name)(ctypes.c_void_p(slave.fmu.component), vr, len(vrs), buf, n_values)
    return status, list(buf)[:n_values]


def test_fmi3_arrays_are_set_and_read_whole(pid2_fmi3):
    c = load("PID2")
    P, D = c.array("P")[0].vr, c.array("D")[0].vr
    assert _raw(pid2_fmi3, "fmi3SetFloat64", [P, D], 4, [1.0, 2.0, 3.0, 4.0])[0] == 0
    pid2_fmi3.initialize()
    assert _raw(pid2_fmi3, "fmi3GetFloat64", [D, P], 4) == (0, [3.0, 4.0, 1.0, 2.0])


@pytest.mark.parametrize("call", ["fmi3GetFloat64", "fmi3SetFloat64"])
def test_fmi3_element_value_reference_is_an_error(pid2_fmi3, call):
    second = load("PID2").variable("P[2]").vr
    if call == "fmi3GetFloat64":
        pid2_fmi3.initialize()
    status, _ = _raw(pid2_fmi3, call, [second], 1, [1.0])
    assert status == 3  # fmi3Error
    assert f"value reference {second} is element 'P[2]' of an array" in pid2_fmi3.messages[-1]


@pytest.mark.parametrize("call", ["fmi3GetFloat64", "fmi3SetFloat64"])
@pytest.mark.parametrize("n_values", [1, 3])
def test_fmi3_wrong_number_of_values_is_an_error(pid2_fmi3, call, n_values):
    P = load("PID2").array("P")[0].vr
    if call == "fmi3GetFloat64":
        pid2_fmi3.initialize()
    status, _ = _raw(pid2_fmi3, call, [P], n_values, [1.0] * n_values)
    assert status == 3
    assert f"1 value references stand for 2 values, got nValues = {n_values}" in pid2_fmi3.messages[-1]


def test_fmi3_array_element_out_of_range_names_the_element(pid2_fmi3):
    P = load("PID2").array("P")[0].vr
    with pytest.raises(FMUError, match=re.escape("'P[2]' = -1 is out of range, allowed [0, inf)")):
        pid2_fmi3.call("setFloat64", [P], [1.0, -1.0])


# ---------------------------------------------------------------- System
def _reference2(**parameters):
    return System(instances={"reference": "Reference2"}, connections=[], parameters={"reference": parameters})


def test_system_sets_an_array_or_one_element():
    s = _reference2(amplitude=0.5)
    assert s.get("reference.amplitude") == [0.5, 0.5]
    s.set("reference.amplitude[2]", 0.25)
    assert s.get("reference.amplitude") == [0.5, 0.25] and s.get("reference.amplitude[1]") == 0.5
    s.set("reference.period", [1.0, 3.0])
    assert s.parameters["reference"] == {"amplitude[1]": 0.5, "amplitude[2]": 0.25, "period[1]": 1.0, "period[2]": 3.0}
    s.set("reference.shape", "square")  # named choices per element
    assert s.get("reference.shape") == [2, 2]


@pytest.mark.parametrize("key,message", [
    ("reference.amplitude[3]", "reference.amplitude[3]: no such element of reference.amplitude; "
                               "allowed: amplitude[1] .. amplitude[2]"),
    ("reference.amplitude[0]", "allowed: amplitude[1] .. amplitude[2]"),
    ("reference.period[1,1]", "allowed: period[1] .. period[2]"),
])
def test_system_bad_index_names_the_allowed_ones(key, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
        _reference2().set(key, 1.0)


def test_system_index_on_a_scalar_and_bad_values():
    loop = System(instances={"reference": "Reference"}, connections=[])
    with pytest.raises(ParameterError, match=re.escape("amplitude is a scalar (no index)")):
        loop.set("reference.amplitude[1]", 1.0)
    with pytest.raises(ParameterError, match=re.escape("reference.period[2] = 0")):
        _reference2().set("reference.period", [1.0, 0.0])
    with pytest.raises(ParameterError, match="takes one value or 2"):
        _reference2().set("reference.period", [1.0, 2.0, 3.0])


def test_whole_array_connection_expands_and_sizes_must_match():
    s = System(instances={"reference": "Reference2", "controller": "PID2"},
               connections=[("reference.q_d", "controller.q_d"), ("reference.qd_d[2]", "controller.qd_d[1]")])
    assert s.connections == [("reference.q_d[1]", "controller.q_d[1]"), ("reference.q_d[2]", "controller.q_d[2]"),
                             ("reference.qd_d[2]", "controller.qd_d[1]")]
    with pytest.raises(ParameterError, match="2 element\\(s\\) to 1"):
        System(instances={"reference": "Reference2", "controller": "PID"},
               connections=[("reference.q_d", "controller.q_d")])


# ---------------------------------------------------------------- numbers
SINES = [dict(amplitude=0.015, period=4.0, offset=0.015, phase=-np.pi / 2),
         dict(amplitude=0.7, period=1.3, offset=-0.2, phase=0.4)]


@pytest.mark.parametrize("version", (2, 3))
def test_reference2_equals_two_scalar_references_bit_for_bit(sized_dir, version):
    both = _reference2(**{k: [SINES[0][k], SINES[1][k]] for k in SINES[0]})
    r2 = simulate(both, 0.05, 1e-3, fmi_version=version, fmu_dir=sized_dir)
    for i, sine in enumerate(SINES, start=1):
        one = System(instances={"reference": "Reference"}, connections=[], parameters={"reference": sine})
        r1 = simulate(one, 0.05, 1e-3, fmi_version=version, fmu_dir=sized_dir)
        for out in ("q_d", "qd_d", "qdd_d", "qddd_d"):
            assert np.array_equal(r2[f"reference.{out}[{i}]"].to_numpy(), r1[f"reference.{out}"].to_numpy())
    t = r2.index.to_numpy()  # and the sine itself, from numpy
    s = SINES[1]
    np.testing.assert_allclose(r2["reference.q_d[2]"], s["offset"] + s["amplitude"] * np.sin(2 * np.pi * t / s["period"]
                                                                                              + s["phase"]), atol=1e-15)


def two_plant_loop(controller="PID2", reference="Reference2", parameters=None):
    """A toy 2-DOF plant: two decoupled scalar Plants, each closing coordinate i of the loop."""
    connections = [(f"reference.{v}", f"controller.{v}") for v in ("q_d", "qd_d", "qdd_d", "qddd_d")]
    for i in (1, 2):
        connections += [(f"plant{i}.q_meas", f"controller.q[{i}]"), (f"plant{i}.qd_meas", f"controller.qd[{i}]"),
                        (f"controller.u[{i}]", f"plant{i}.u")]
    return System(instances={"reference": reference, "controller": controller, "plant1": "Plant", "plant2": "Plant"},
                  connections=connections, parameters=parameters or {})


# offset = amplitude: q_d(0) = 0 (phase -pi/2), so that u(0) = 0 and libcosim's initial exchange
# of the connections (test_interop) changes nothing
LOOP_PARAMETERS = {"reference": {"amplitude": [0.015, 0.03], "offset": [0.015, 0.03], "period": [4.0, 2.0]},
                   "controller": {"P": [50000.0, 20000.0], "D": [100.0, 150.0]}, "plant2": {"m0": 2.0}}


def test_pid2_loop_fmi2_and_fmi3_agree_and_equal_two_scalar_loops(sized_dir):
    loop = two_plant_loop(parameters=LOOP_PARAMETERS)
    r2 = simulate(loop, 0.1, 1e-4, fmi_version=2, fmu_dir=sized_dir)
    r3 = simulate(loop, 0.1, 1e-4, fmi_version=3, fmu_dir=sized_dir)
    assert list(r2.columns) == list(r3.columns) and np.array_equal(r2.to_numpy(), r3.to_numpy())
    for i in (1, 2):  # coordinate i is the scalar loop with coordinate i's parameters, bit for bit
        scalar = System(instances={"reference": "Reference", "controller": "PID", "plant": "Plant"},
                        connections=[(f"reference.{v}", f"controller.{v}") for v in ("q_d", "qd_d", "qdd_d", "qddd_d")]
                        + [("plant.q_meas", "controller.q"), ("plant.qd_meas", "controller.qd"),
                           ("controller.u", "plant.u")],
                        parameters={"reference": {k: v[i - 1] for k, v in LOOP_PARAMETERS["reference"].items()},
                                    "controller": {k: v[i - 1] for k, v in LOOP_PARAMETERS["controller"].items()},
                                    "plant": LOOP_PARAMETERS.get(f"plant{i}", {})})
        r1 = simulate(scalar, 0.1, 1e-4, fmi_version=3, fmu_dir=sized_dir)
        assert np.array_equal(r3[f"plant{i}.q"].to_numpy(), r1["plant.q"].to_numpy())
        assert np.array_equal(r3[f"controller.u[{i}]"].to_numpy(), r1["controller.u"].to_numpy())
    assert np.max(np.abs(r3["plant2.q"] - r3["reference.q_d[2]"])) < 0.03  # it tracks


def test_closed_loop_of_sized_names_connects_whole_arrays():
    from psmc_cosim.cosim.system import closed_loop
    # no 2-DOF plant here (the vector-law branch's): the scalar Plant meets PID2's arrays
    with pytest.raises(ParameterError, match=re.escape("plant.q_meas -> controller.q: 1 element(s) to 2")):
        closed_loop("PID2", plant="Plant")
    assert closed_loop("PID").instances["reference"] == "Reference"


def test_envelope2_folds_each_coordinate(sized_dir):
    """Envelope2 fed by Reference2: per coordinate, bucket min and max equal numpy's over the samples."""
    s = System(instances={"reference": "Reference2", "envelope": "Envelope2"},
               connections=[("reference.q_d", "envelope.x1"), ("reference.qd_d", "envelope.x2"),
                            ("reference.q_d", "envelope.y2")],
               parameters={"reference": {k: [SINES[0][k], SINES[1][k]] for k in SINES[0]},
                           "envelope": {"bucket": 10, "channels": 2}})
    for version in (2, 3):
        r = simulate(s, 0.2, 1e-3, fmi_version=version, fmu_dir=sized_dir)
        for i in (1, 2):
            for c, d in ((1, r[f"reference.q_d[{i}]"].to_numpy()),
                         (2, (r[f"reference.qd_d[{i}]"] - r[f"reference.q_d[{i}]"]).to_numpy())):
                # the outputs at t_k cover the samples of steps j*10 .. k-1 (doStep folds sample k)
                for k in (10, 15, 20, 200):
                    first = (k - 1) // 10 * 10
                    assert r[f"envelope.lo{c}[{i}]"].iloc[k] == d[first:k].min()
                    assert r[f"envelope.hi{c}[{i}]"].iloc[k] == d[first:k].max()
        assert (r["envelope.lo3[1]"] == 0).all()  # channel 3 unused


# ---------------------------------------------------------------- container and SSP of a sized loop
def test_container_runs_the_2dof_loop_like_the_master(sized_dir):
    from psmc_cosim.cosim.container import simulate_container
    loop = two_plant_loop(parameters=LOOP_PARAMETERS)
    a = simulate_container(loop, 0.02, 1e-4, fmi_version=3, master="gauss-seidel", fmu_dir=sized_dir)
    b = simulate(loop, 0.02, 1e-4, fmi_version=3, fmu_dir=sized_dir)
    assert list(a.columns) == list(b.columns) and "controller.u[2]" in a.columns
    np.testing.assert_allclose(a.to_numpy(), b.to_numpy(), rtol=1e-9, atol=0)


def test_ssp_of_the_2dof_loop_runs_in_libcosim_like_the_jacobi_master(tmp_path, sized_dir):
    pytest.importorskip("libcosimpy")
    from psmc_cosim.export import export_ssp
    from test_interop import run_libcosim

    loop = two_plant_loop(parameters=LOOP_PARAMETERS)
    ssp = export_ssp(loop, tmp_path / "loop2.ssp", fmi_version=2, step=1e-4, stop=0.01, fmu_dir=sized_dir)
    keys = ["plant1.q", "plant2.q", "controller.u[1]", "controller.u[2]", "reference.q_d[2]", "controller.P[2]"]
    lib = run_libcosim(ssp, 0.01, 100_000, keys)
    df = simulate(loop, 0.01, 1e-4, fmi_version=2, master="jacobi", fmu_dir=sized_dir)
    assert np.all(lib["controller.P[2]"] == 20000.0)  # the SSP's parameter value reached element 2
    for key in ("plant1.q", "plant2.q", "reference.q_d[2]"):  # libcosim after k steps == the master's row at t_k
        np.testing.assert_allclose(lib[key], df[key].to_numpy()[1:], rtol=1e-9, atol=0, err_msg=key)
    assert np.max(np.abs(lib["plant2.q"])) > 0  # it moved


def test_ssp_with_fmi3_carries_each_array_fmu_as_its_flat_view(tmp_path):
    """SSP 1.0 connects scalars: an FMI 3 array FMU goes into the SSP as its flat view, every element a
    scalar variable of its own (q_d[1], q_d[2]); tests/test_fmi_engines.py runs such an SSP in Ecos."""
    import re
    import zipfile

    from psmc_cosim.export import export_ssp
    export_ssp(two_plant_loop(), tmp_path / "x.ssp", fmi_version=3)
    with zipfile.ZipFile(tmp_path / "x.ssp") as ssp:
        fmus = [n for n in ssp.namelist() if n.endswith(".fmu")]
        ssd = ssp.read("SystemStructure.ssd").decode()
        assert fmus and 'startConnector="q_d[1]"' in ssd and 'startConnector="q_d[2]"' in ssd
        inner = [zipfile.ZipFile(ssp.open(n)).read("modelDescription.xml").decode() for n in fmus]
    flat = [md for md in inner if 'name="q_d[1]"' in md]
    assert flat and not any(re.search(r"<Dimension ", md) for md in flat)


def test_build_fingerprint_and_target_include_n(sized_dir):
    from psmc_cosim.building.build import fingerprint
    assert len({fingerprint(name, 3) for name in ("Reference", "Reference2", "Reference12")}) == 3
    assert (sized_dir / "fmi3" / "Reference12.fmu").is_file()
    # ensure_fmu of an up-to-date sized FMU is a cache hit: the same file, not rebuilt
    before = (sized_dir / "fmi3" / "Reference2.fmu").stat().st_mtime_ns
    assert ensure_fmu("Reference2", 3, sized_dir) == sized_dir / "fmi3" / "Reference2.fmu"
    assert (sized_dir / "fmi3" / "Reference2.fmu").stat().st_mtime_ns == before


@pytest.mark.parametrize("version", (2, 3))
def test_sized_documentation_lists_every_element(version):
    c = load("Reference2")
    texts = render(c, version)
    page = texts["documentation/index.html" if version == 3 else "documentation/_main.html"]
    table = page[page.index('id="variables"'):]
    rows = re.findall(r'<tr><td class="name">([^<]+)</td><td class="num">(\d+)</td>', table[:table.index("</table>")])
    assert rows == [(v.name, str(v.vr)) for v in c.variables]
    assert "Sized to n = 2 degrees of freedom" in page
    assert ("In FMI 3 an array is one variable" in page) == (version == 3)
    config = texts["sources/config.h"]
    assert "#define N_DOF 2" in config and "VR_q_d = " in config and "q_d[2]" in config


@pytest.mark.parametrize("version", (2, 3))
def test_sized_fmu_state_round_trips_every_element(sized_dir, version):
    """PID2's integrals (one per coordinate) survive serialize / deserialize into another instance."""
    c = load("PID2")
    q_d = [v.vr for v in c.array("q_d")] if version == 2 else [c.array("q_d")[0].vr]
    integral = [v.vr for v in c.array("integral")] if version == 2 else [c.array("integral")[0].vr]
    ser, de = ("serializeFMUstate", "deSerializeFMUstate") if version == 2 else ("serializeFMUState",
                                                                                 "deserializeFMUState")
    get_state, set_state = ("getFMUstate", "setFMUstate") if version == 2 else ("getFMUState", "setFMUState")
    real_set, real_get = ("setReal", "getReal") if version == 2 else ("setFloat64", "getFloat64")
    a, b = (Slave(sized_dir / f"fmi{version}" / "PID2.fmu", name) for name in ("a", "b"))
    try:
        for s in (a, b):
            s.initialize()
            s.call("exitInitializationMode")

        def advance(s, n, t0):
            for k in range(n):
                s.call(real_set, q_d, [1.0, -2.0])
                s.call("doStep", t0 + k * 1e-3, 1e-3)
            return s.fmu.getFloat64(integral, 2) if version == 3 else s.call(real_get, integral)

        assert advance(a, 10, 0.0) == pytest.approx([0.01, -0.02], rel=1e-12)  # e h summed: 10 * 1e-3 * e
        data = a.call(ser, a.call(get_state))
        expected = advance(a, 5, 0.01)
        b.call(set_state, b.call(de, data))
        assert advance(b, 5, 0.01) == expected and expected == pytest.approx([0.015, -0.03], rel=1e-12)
    finally:
        a.free()
        b.free()


def test_register_refuses_a_sized_builtin_name():
    with pytest.raises(ParameterError, match="'PID2' is the name of a built-in component"):
        components.register(dataclasses.replace(load("PID"), name="PID2"))
