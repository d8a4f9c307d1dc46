"""The FMUs and the closed loop in other tools (issue 5): the SSP export against fmpy's
SSP 1.0 schemas and run by libcosim, the container FMU through fmpy.simulate_fmu,
fmpy's CMake build of each FMU from its sources/, the FMI cross-check files, and
``psmc export``.

Alignment with libcosim (fixed-step algorithm, FMI 2.0, time in integer nanoseconds):
every slave steps t_k -> t_k + h with the inputs it holds, its outputs are read right
after its step, then the connections are applied (Jacobi), and observers see the
values read after the step. After k steps libcosim is at t_k; its plant.q, plant.qd,
controller.p, controller.pd are the master's row at t_k. Its controller.u at t_k is
read before the controller gets the inputs of t_k, i.e. u = P (p_k - q_(k-1)) +
D (pd_k - qd_(k-1)): exactly the u the Jacobi master hands the plant for [t_k, t_k+h).
The master's recorded controller.u is re-read after the exchange: P (p_k - q_k) +
D (pd_k - qd_k). Both relations are checked; the tolerance is 1e-9 relative either way.
"""
import io
import shutil
import zipfile

import fmpy
import numpy as np
import pytest
from fmpy import extract, read_csv, simulate_fmu
from fmpy.util import read_ref_opt_file
from lxml import etree

from psmc_cosim.cosim import scenarios
from psmc_cosim.building.build import ensure_fmu
from psmc_cosim.cli import main
from psmc_cosim.cosim.container import simulate_container
from psmc_cosim.errors import ParameterError
from psmc_cosim.export import NS, export_container, export_crosscheck, export_ssp
from psmc_cosim.cosim.master import simulate

from engines import run_libcosim

H = 1e-5
H_NS = 10_000
STOP = 0.02
SCHEMA_DIR = pytest.importorskip("fmpy.ssp").__path__[0] + "/schema"
RTOL = 1e-9


def system_of(name, overrides=None):
    return scenarios.get(name).system(overrides or {})


# ---------------------------------------------------------------- SSP: schema and content
@pytest.fixture(scope="module")
def ssp_schema():
    """SSP 1.0 SystemStructureDescription plus ParameterValues: the inline ssv:ParameterSet
    sits in an xs:any processContents="lax" slot, so it is validated only when its schema
    is loaded too."""
    from pathlib import Path

    d = Path(SCHEMA_DIR)
    wrapper = f"""<xs:schema xmlns:xs="http://www.w3.org/2001/XMLSchema">
  <xs:import namespace="{NS['ssd']}" schemaLocation="{(d / 'SystemStructureDescription.xsd').as_uri()}"/>
  <xs:import namespace="{NS['ssv']}" schemaLocation="{(d / 'SystemStructureParameterValues.xsd').as_uri()}"/>
</xs:schema>"""
    return etree.XMLSchema(etree.fromstring(wrapper))


def _validate(schema, xml_bytes):
    doc = etree.fromstring(xml_bytes)
    assert schema.validate(doc), "\n".join(str(e) for e in schema.error_log)


GAP = ("gap", {"reference.gap_start": 0.005, "reference.gap_end": 0.015, "controller.k": 1.0})


@pytest.mark.parametrize("fmi_version", [2, 3])
@pytest.mark.parametrize("parameter_files", [False, True], ids=["inline", "ssv-files"])
def test_ssp_validates_and_holds_the_system(tmp_path, fmu_dir, ssp_schema, fmi_version, parameter_files):
    system = system_of(*GAP)  # an Integer (shape) and Real parameters on two instances
    path = export_ssp(system, tmp_path / "loop.ssp", fmi_version=fmi_version, step=H, stop=0.5,
                      fmu_dir=fmu_dir, parameter_files=parameter_files)
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
        ssd = zf.read("SystemStructure.ssd")
        ssv = {n: zf.read(n) for n in names if n.endswith(".ssv")}
        for comp in system.instances.values():
            assert zf.read(f"resources/{comp}.fmu") == ensure_fmu(comp, fmi_version, fmu_dir).read_bytes()
    _validate(ssp_schema, ssd)
    for text in ssv.values():
        _validate(ssp_schema, text)
    assert bool(ssv) == parameter_files

    root = etree.fromstring(ssd)
    comps = root.findall("ssd:System/ssd:Elements/ssd:Component", NS)
    assert [(c.get("name"), c.get("source")) for c in comps] == [
        (i, f"resources/{m}.fmu") for i, m in system.instances.items()]
    conns = [(f"{c.get('startElement')}.{c.get('startConnector')}", f"{c.get('endElement')}.{c.get('endConnector')}")
             for c in root.findall("ssd:System/ssd:Connections/ssd:Connection", NS)]
    assert conns == list(system.connections)
    for c in comps:
        kinds = {k.get("name"): k.get("kind") for k in c.findall("ssd:Connectors/ssd:Connector", NS)}
        declared = system.component(c.get("name"))
        assert kinds == {v.name: v.causality for v in declared.variables
                         if v.causality in ("parameter", "input", "output")}
    # the parameter values, inline or from the .ssv files, read back to the same numbers
    values = {}
    for c in comps:
        for binding in c.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            pset = (etree.fromstring(ssv[binding.get("source")]) if binding.get("source")
                    else binding.find("ssd:ParameterValues/ssv:ParameterSet", NS))
            for p in pset.findall("ssv:Parameters/ssv:Parameter", NS):
                (v,) = list(p)
                values[f"{c.get('name')}.{p.get('name')}"] = (etree.QName(v).localname, float(v.get("value")))
    assert values == {f"{i}.{n}": ("Integer" if system.variable(f"{i}.{n}").type == "Integer" else "Real", float(x))
                      for i, ps in system.parameters.items() for n, x in ps.items()}
    assert values["reference.shape"] == ("Integer", 1.0)
    experiment = root.find("ssd:DefaultExperiment", NS)
    assert (float(experiment.get("startTime")), float(experiment.get("stopTime"))) == (0.0, 0.5)
    algorithm = experiment.find("ssd:Annotations/ssc:Annotation/osp:Algorithm/osp:FixedStepAlgorithm", NS)
    assert float(algorithm.get("baseStepSize")) == H
    # fmpy's own SSP reader (it validates against SystemStructureDescription.xsd too)
    from fmpy.ssp.ssd import read_ssd
    read = read_ssd(str(path))
    assert [e.name for e in read.system.elements] == list(system.instances)
    assert len(read.system.connections) == len(system.connections)


def test_schema_checks_the_inline_parameter_set(tmp_path, fmu_dir, ssp_schema):
    """The validation above does reach inside ssd:ParameterValues: a ParameterSet without
    its required version attribute is rejected."""
    path = export_ssp(system_of(*GAP), tmp_path / "loop.ssp", step=H, stop=0.5, fmu_dir=fmu_dir)
    with zipfile.ZipFile(path) as zf:
        root = etree.fromstring(zf.read("SystemStructure.ssd"))
    pset = root.find(".//ssv:ParameterSet", NS)
    del pset.attrib["version"]
    assert not ssp_schema.validate(root)
    assert "version" in str(ssp_schema.error_log)


@pytest.mark.parametrize("args,message", [
    (dict(step=0), "step must be a finite number > 0"),
    (dict(stop=0), "stop must be > start"),
    (dict(fmi_version=4), "fmi version must be 2 or 3"),
])
def test_ssp_bad_arguments(tmp_path, fmu_dir, args, message):
    kwargs = dict(step=H, stop=1.0) | args
    with pytest.raises(ParameterError, match=message):
        export_ssp(system_of("sine"), tmp_path / "x.ssp", fmu_dir=fmu_dir, **kwargs)
    assert not (tmp_path / "x.ssp").exists()


# ---------------------------------------------------------------- SSP in libcosim (tests/engines.py)
LIBCOSIM_CASES = {
    "sine": ("sine", {}, False),
    "sine-k1-ssv": ("sine", {"controller.k": 1.0, "plant.d_amp": 0.2}, True),
    "gap": (*GAP, False),
}


@pytest.mark.parametrize("case", LIBCOSIM_CASES)
def test_libcosim_runs_the_ssp_like_the_jacobi_master(tmp_path, fmu_dir, case):
    name, overrides, parameter_files = LIBCOSIM_CASES[case]
    system = system_of(name, overrides)
    ssp = export_ssp(system, tmp_path / "loop.ssp", fmi_version=2, step=H, stop=STOP, fmu_dir=fmu_dir,
                     parameter_files=parameter_files)
    states = ["plant.q", "plant.qd", "controller.p", "controller.pd", "reference.q_d"]
    params = [f"{i}.{n}" for i, ps in system.parameters.items() for n in ps]
    lib = run_libcosim(ssp, STOP, H_NS, states + ["controller.u", "plant.u"] + params)
    df = simulate(system, stop=STOP, step=H, fmi_version=2, master="jacobi", fmu_dir=fmu_dir)
    assert len(df) == len(lib["plant.q"]) + 1  # the master also records t_0

    for key in params:  # libcosim applied the SSP's parameter values
        assert np.all(lib[key] == system.get(key)), key
    m = {c: df[c].to_numpy() for c in df}
    for key in states:  # libcosim after k steps == the master's row at t_k
        np.testing.assert_allclose(lib[key], m[key][1:], rtol=RTOL, atol=0, err_msg=key)

    P, D = system.get("controller.P"), system.get("controller.D")
    assert system.get("controller.u_max") == 0  # u is the plain PD law below
    # libcosim's controller.u at t_k: read after the step, before the inputs of t_k arrive
    u_handed_to_plant = (P * (m["controller.p"][1:] - m["plant.q"][:-1])
                         + D * (m["controller.pd"][1:] - m["plant.qd"][:-1]))
    np.testing.assert_allclose(lib["controller.u"], u_handed_to_plant, rtol=RTOL, atol=0)
    # ... and the plant integrates it over [t_k, t_k + h): its input after the next step
    assert np.array_equal(lib["plant.u"][1:], lib["controller.u"][:-1])
    # the master's recorded u (after the exchange) from libcosim's states at the same t_k
    u_after_exchange = P * (lib["controller.p"] - lib["plant.q"]) + D * (lib["controller.pd"] - lib["plant.qd"])
    np.testing.assert_allclose(m["controller.u"][1:], u_after_exchange, rtol=RTOL, atol=0)
    # the two u differ, so the alignment above is not vacuous
    assert np.max(np.abs(lib["controller.u"] - m["controller.u"][1:])) > 1e-6 * np.max(np.abs(m["controller.u"]))


def test_libcosim_initializes_the_connections_first(tmp_path, fmu_dir):
    """The one place the two differ: libcosim iterates the connections in initialization
    mode, so the plant's first u already sees plant.q0; the Jacobi master's first exchange
    reads u before any input is set, from the controller's input start values (0). They
    agree whenever q0 = qd0 = 0, as in every scenario of the paper."""
    system = system_of("sine", {"plant.q0": 1e-3})
    ssp = export_ssp(system, tmp_path / "loop.ssp", step=H, stop=STOP, fmu_dir=fmu_dir)
    lib = run_libcosim(ssp, 10 * H, H_NS, ["plant.u", "plant.q"])
    assert lib["plant.u"][0] == system.get("controller.P") * (0.0 - 1e-3)  # P (p0 - q0), p0 = pd0 = qd0 = 0
    df = simulate(system, stop=10 * H, step=H, fmi_version=2, master="jacobi", fmu_dir=fmu_dir)
    assert not np.allclose(lib["plant.q"], df["plant.q"].to_numpy()[1:], rtol=RTOL, atol=0)


# ---------------------------------------------------------------- container FMU
@pytest.mark.parametrize("fmi_version", [2, 3])
@pytest.mark.parametrize("master", ["jacobi", "gauss-seidel"])
def test_container_fmu_matches_the_master(tmp_path, fmu_dir, fmi_version, master):
    system = system_of("sine", {"controller.k": 1.0})
    path = export_container(system, tmp_path / "loop.fmu", H, fmi_version=fmi_version, master=master, fmu_dir=fmu_dir)
    res = simulate_fmu(str(path), stop_time=STOP, step_size=H, output_interval=H, fmi_call_logger=None)
    df = simulate(system, stop=STOP, step=H, fmi_version=fmi_version, master=master, fmu_dir=fmu_dir)
    np.testing.assert_allclose(res["time"], df.index.to_numpy(), rtol=1e-12, atol=0)
    for column in df:
        np.testing.assert_allclose(res[column], df[column].to_numpy(), rtol=RTOL, atol=0, err_msg=column)
    assert abs(res["controller.u"][-1]) > 0


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_container_takes_integer_parameters(fmu_dir, fmi_version):
    system = system_of(*GAP)  # reference.shape = gap (Integer) and a gap inside the run
    a = simulate_container(system, STOP, H, fmi_version=fmi_version, master="gauss-seidel", fmu_dir=fmu_dir)
    b = simulate(system, stop=STOP, step=H, fmi_version=fmi_version, fmu_dir=fmu_dir)
    np.testing.assert_allclose(a.to_numpy(), b.to_numpy(), rtol=RTOL, atol=0)
    inside = (a.index > 0.006) & (a.index < 0.014)
    assert (a.loc[inside, "reference.q_d"] == 0.0).all() and (a.loc[~inside, "reference.q_d"] != 0.0).any()


def test_simulate_container_is_the_same_dataframe(fmu_dir):
    system = system_of("sine")
    a = simulate_container(system, STOP, H, fmi_version=3, master="jacobi", fmu_dir=fmu_dir)
    b = simulate(system, stop=STOP, step=H, fmi_version=3, master="jacobi", fmu_dir=fmu_dir)
    assert list(a.columns) == list(b.columns)
    np.testing.assert_allclose(a.to_numpy(), b.to_numpy(), rtol=RTOL, atol=0)


# ---------------------------------------------------------------- fmpy's CMake build from sources/
@pytest.fixture(scope="module")
def loop_inputs(fmu_dir):
    """Each component's inputs from a Gauss-Seidel run of the sine loop (structured arrays)."""
    system = system_of("sine")
    df = simulate(system, stop=STOP, step=H, fmi_version=2, fmu_dir=fmu_dir)
    out = {}
    for inst, model in system.instances.items():
        wires = {dst.partition(".")[2]: src for src, dst in system.connections if dst.startswith(inst + ".")}
        if wires:
            arr = np.zeros(len(df), dtype=[("time", float)] + [(n, float) for n in wires])
            arr["time"] = df.index.to_numpy()
            for n, src in wires.items():
                arr[n] = df[src].to_numpy()
            out[model] = arr
    return out


@pytest.mark.skipif(shutil.which("cmake") is None, reason="fmpy's build needs cmake (pip install cmake)")
@pytest.mark.skipif(not any(shutil.which(c) for c in ("cc", "gcc", "clang")),
                    reason="fmpy's build from sources/ needs a system C compiler (cc, gcc or clang)")
@pytest.mark.parametrize("fmi_version", [2, 3])
@pytest.mark.parametrize("name", ["PSMC", "Plant", "Reference"])
def test_fmpy_rebuilds_the_fmu_from_its_sources(tmp_path, fmu_dir, loop_inputs, name, fmi_version):
    from fmpy.build import build_platform_binary
    from fmpy.util import create_zip_archive

    original = fmu_dir / f"fmi{fmi_version}" / f"{name}.fmu"
    unzipdir = tmp_path / "unzipped"
    extract(str(original), unzipdir=str(unzipdir))
    shutil.rmtree(unzipdir / "binaries")  # the binary must come from sources/ alone
    build_dir = tmp_path / "build"
    build_dir.mkdir()
    build_platform_binary(unzipdir, build_dir=build_dir, all_warnings=True,  # -Wall -Wextra -Wpedantic
                          cmake_options={"CMAKE_COMPILE_WARNING_AS_ERROR:BOOL": "ON"})
    platform = "linux64" if fmi_version == 2 else "x86_64-linux"
    assert (unzipdir / "binaries" / platform / f"{name}.so").is_file()
    rebuilt = tmp_path / f"{name}.fmu"
    create_zip_archive(str(rebuilt), str(unzipdir))

    kwargs = dict(stop_time=STOP, step_size=H, output_interval=H, input=loop_inputs.get(name), fmi_call_logger=None)
    a, b = simulate_fmu(str(original), **kwargs), simulate_fmu(str(rebuilt), **kwargs)
    assert a.dtype.names == b.dtype.names and len(a.dtype.names) > 1
    for column in a.dtype.names:
        assert np.array_equal(a[column], b[column]), column


# ---------------------------------------------------------------- FMI cross-check files
@pytest.fixture(scope="module", params=[2, 3])
def crosscheck(request, fmu_dir, tmp_path_factory):
    version = request.param
    system = system_of("sine")
    dirs = export_crosscheck(system, tmp_path_factory.mktemp(f"xc{version}"), fmi_version=version, step=H,
                             stop=STOP, fmu_dir=fmu_dir)
    df = simulate(system, stop=STOP, step=H, fmi_version=version, master="gauss-seidel", fmu_dir=fmu_dir)
    return version, dirs, df


def test_crosscheck_files_follow_the_rules(crosscheck):
    from fmpy.cross_check.validate_vendor_repo import validate_test_fmu

    version, dirs, _ = crosscheck
    assert set(dirs) == {"Reference", "PSMC", "Plant"}
    for model, d in dirs.items():
        assert d.parts[-6:] == (f"{version}.0", "cs", "linux64" if version == 2 else "x86_64-linux",
                                "psmc-cosim", "0.1.0", model)
        assert validate_test_fmu(str(d)) == []  # fmpy's check of a vendor folder (sizes, XML, .opt, CSVs)
        expected = {f"{model}.fmu", f"{model}_ref.csv", f"{model}_ref.opt", "README.md"}
        if model != "Reference":
            expected.add(f"{model}_in.csv")
        assert {p.name for p in d.iterdir()} == expected
        for csv_file in d.glob("*.csv"):
            assert csv_file.stat().st_size < 1e6
            assert csv_file.read_text().partition(",")[0] == '"time"'
        assert read_ref_opt_file(str(d / f"{model}_ref.opt")) == {
            "StartTime": 0.0, "StopTime": STOP, "StepSize": H, "RelTol": 1e-6}


def test_crosscheck_reference_results_are_reproduced(crosscheck):
    """What a cross-check importer does: simulate Model.fmu with Model_in.csv and the
    settings of Model_ref.opt, compare with Model_ref.csv."""
    _, dirs, _ = crosscheck
    for model, d in dirs.items():
        opt = read_ref_opt_file(str(d / f"{model}_ref.opt"))
        in_csv = d / f"{model}_in.csv"
        res = simulate_fmu(str(d / f"{model}.fmu"), start_time=opt["StartTime"], stop_time=opt["StopTime"],
                           step_size=opt["StepSize"], output_interval=opt["StepSize"],
                           input=read_csv(str(in_csv)) if in_csv.exists() else None, fmi_call_logger=None)
        ref = read_csv(str(d / f"{model}_ref.csv"))
        assert len(res) == len(ref) == round(STOP / H) + 1
        for column in ref.dtype.names:
            np.testing.assert_allclose(res[column], ref[column], rtol=1e-12, atol=0, err_msg=f"{model}.{column}")


def test_crosscheck_inputs_are_the_loop_signals(crosscheck):
    """The inputs come from the Gauss-Seidel loop, whose plant gets controller.u on
    [t_k, t_k + h): the plant alone, fed that column, retraces the loop's plant, and the
    controller alone retraces the loop's proxy state. Not bit for bit: fmpy steps by
    t_(k+1) - t_k, which differs from h in the last bits (the master passes h)."""
    _, dirs, df = crosscheck
    plant_in = read_csv(str(dirs["Plant"] / "Plant_in.csv"))
    assert plant_in.dtype.names == ("time", "u")
    assert np.array_equal(plant_in["u"], df["controller.u"].to_numpy())
    psmc_in = read_csv(str(dirs["PSMC"] / "PSMC_in.csv"))
    assert np.array_equal(psmc_in["q"], df["plant.q"].to_numpy())
    assert np.array_equal(psmc_in["qdd_d"], df["reference.qdd_d"].to_numpy())
    for model, column, loop in [("Plant", "q", "plant.q"), ("Plant", "qd", "plant.qd"),
                                ("PSMC", "p", "controller.p"), ("Reference", "q_d", "reference.q_d")]:
        ref = read_csv(str(dirs[model] / f"{model}_ref.csv"))
        np.testing.assert_allclose(ref[column], df[loop].to_numpy(), rtol=RTOL, atol=0, err_msg=loop)


def test_crosscheck_refuses_files_over_1_mb(tmp_path, fmu_dir):
    with pytest.raises(ParameterError, match="over the cross-check rules' 1 MB"):
        export_crosscheck(system_of("sine"), tmp_path, stop=0.05, step=H, fmu_dir=fmu_dir)
    assert not any(tmp_path.iterdir())


# ---------------------------------------------------------------- psmc export
@pytest.fixture
def session_fmus(fmu_dir, monkeypatch):
    monkeypatch.setattr("psmc_cosim.building.build.DEFAULT_BUILD_DIR", fmu_dir)


def test_cli_export_writes_everything(tmp_path, session_fmus, capsys, ssp_schema):
    out = tmp_path / "out"
    assert main(["export", "sine", "--out", str(out), "--stop", "0.5"]) == 0
    printed = capsys.readouterr().out.split()
    assert (out / "sine.ssp").is_file() and (out / "sine_container.fmu").is_file()
    xc = out / "crosscheck" / "fmus" / "2.0" / "cs" / "linux64" / "psmc-cosim" / "0.1.0"
    assert {p.name for p in xc.iterdir()} == {"Reference", "PSMC", "Plant"}
    assert printed == [str(out / "sine.ssp"), str(out / "sine_container.fmu")] + [
        str(xc / m) for m in ("Reference", "PSMC", "Plant")]
    with zipfile.ZipFile(out / "sine.ssp") as zf:
        ssd = zf.read("SystemStructure.ssd")
    _validate(ssp_schema, ssd)
    assert etree.fromstring(ssd).find("ssd:DefaultExperiment", NS).get("stopTime") == "0.5"
    assert fmpy.read_model_description(str(out / "sine_container.fmu")).fmiVersion == "2.0"


def test_cli_export_for_one_platform(tmp_path, monkeypatch):
    """--platforms x86_64-linux with nothing built yet: the SSP's FMUs carry only linux64 binaries
    (an FMU already built for more platforms would be reused as it is)."""
    monkeypatch.setattr("psmc_cosim.building.build.DEFAULT_BUILD_DIR", tmp_path / "fmus")
    out = tmp_path / "out"
    assert main(["export", "sine", "--out", str(out), "--stop", "0.5", "--platforms", "x86_64-linux"]) == 0
    with zipfile.ZipFile(out / "sine.ssp") as ssp:
        for name in (n for n in ssp.namelist() if n.endswith(".fmu")):
            with zipfile.ZipFile(io.BytesIO(ssp.read(name))) as fmu:
                binaries = {n.split("/")[1] for n in fmu.namelist() if n.startswith("binaries/") and n.count("/") > 1}
            assert binaries == {"linux64"}, (name, binaries)


@pytest.mark.parametrize("args,message", [
    (["--crosscheck-stop", "0.05"], "over the cross-check rules' 1 MB"),
    (["--crosscheck-stop", "0.012345"], "must be a whole number"),
    (["--platforms", "x86_64-beos"], "unknown platform x86_64-beos; allowed: x86_64-linux, aarch64-linux"),
])
def test_cli_export_bad_input_exits_2(tmp_path, session_fmus, capsys, args, message):
    out = tmp_path / "out"
    assert main(["export", "sine", "--out", str(out), *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()  # nothing half-written


@pytest.mark.parametrize("args", [["nope"], ["sine", "--fmi", "4"], ["sine"]])
def test_cli_export_usage_errors_exit_2(tmp_path, capsys, args):
    extra = [] if args == ["sine"] else ["--out", str(tmp_path)]
    with pytest.raises(SystemExit) as exc:
        main(["export", *args, *extra])
    assert exc.value.code == 2
    assert capsys.readouterr().err.count("\n") == 1
