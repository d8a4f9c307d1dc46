"""Other engines run what ``psmc export`` writes for an n-DOF loop (issue 30, item 6): Ecos (ecospy)
the FMI 3 SSP, whose array FMUs are in their flat view (psmc_cosim/flatten.py), and libcosim
(libcosimpy) the FMI 2 SSP. Each must equal ``psmc simulate``'s master run with the engine's own
ordering, Jacobi: every FMU steps from the values of t_k, then the connections are applied.

Like with like:
- Ecos (fixed_step_algorithm) steps every instance, transfers the connections, then re-reads the
  outputs: after k steps its values are the Jacobi master's row at t_k, u included (re-read after
  the exchange, as the master records it). Its time is a running sum of h, the master's k h: the
  time-driven Reference differs in the last bits (measured: 6e-14 of the largest |q_d|, the largest
  difference of the 44 outputs; every other output within 1e-15).
- libcosim reads the outputs right after the step, before the exchange (tests/test_interop.py): its
  states equal the master's; its u is the one handed to the plant (not compared here). Its time is
  whole nanoseconds: the Reference again differs in the last bits (measured 3.6e-14).
- Both iterate the connections in Initialization Mode, the master does not: they agree because the
  arm starts at rest at q0 = 0 (asserted).

"To 1e-12": every column within 1e-12 of its largest magnitude over the run.
Under CI=true a missing engine fails these tests instead of skipping them (tests/engines.py).
"""
from __future__ import annotations

import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from psmc_cosim.building.build import ensure_fmu
from psmc_cosim.cli import main
from psmc_cosim.cosim import scenarios
from psmc_cosim.cosim.master import simulate
from psmc_cosim.export import export_ssp
from psmc_cosim.flatten import FLAT_VR_BASE, has_arrays, write_flat_fmu
from psmc_cosim.plants import generate

from engines import require, run_ecos, run_libcosim

ROOT = Path(__file__).resolve().parents[1]
ARM2 = ROOT / "examples" / "plants" / "arm2.toml"
H, STOP = 1e-4, 0.05
N = round(STOP / H)
TOL = 1e-12


@pytest.fixture(scope="module")
def arm2():
    loaded, names = generate.from_file(ARM2)
    return scenarios.for_plant("sine", loaded, generate.names(loaded)).system({})


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("engines")


def _outputs(system):
    """{"instance.variable": "Real" | "Integer"} for every output of every instance."""
    return {f"{inst}.{v.name}": v.type for inst in system.instances for v in system.component(inst).of("output")}


def _assert_like(engine, frame, keys, label):
    """Every key: the engine after k steps == the master's row at t_k, within TOL of the column's scale."""
    assert len(frame) == N + 1
    worst = (0.0, None)
    for key in keys:
        master = frame[key].to_numpy()[1:]
        scale = max(np.max(np.abs(master)), 1e-300)
        err = np.max(np.abs(engine[key] - master)) / scale
        assert err <= TOL, f"{label}: {key} differs by {err:.3g} of its scale {scale:.3g}"
        worst = max(worst, (err, key), key=lambda w: w[0])
    print(f"{label}: {len(keys)} columns, largest difference {worst[0]:.3g} of the column's scale ({worst[1]})")


def test_the_loop_starts_at_rest(arm2):
    """The precondition of the comparisons below (the engines' initial exchange, module docstring)."""
    assert all(arm2.get(f"plant.{n}[{i}]") == 0.0 for n in ("q0", "qd0") for i in (1, 2))


def test_ecos_runs_the_fmi3_export_of_an_n_dof_loop_like_psmc_simulate(tmp_path, build_dir, arm2, monkeypatch):
    """``psmc export sine --plant arm2.toml --fmi 3``, its SSP run in Ecos with the SSP's parameter set."""
    require("ecospy")
    monkeypatch.setattr("psmc_cosim.building.build.DEFAULT_BUILD_DIR", build_dir)
    out = tmp_path / "out"
    assert main(["export", "sine", "--plant", str(ARM2), "--fmi", "3", "--out", str(out), "--step", str(H),
                 "--stop", str(STOP), "--platforms", "x86_64-linux"]) == 0
    observe = _outputs(arm2) | {"reference.amplitude[1]": "Real", "controller.k[2]": "Real"}
    ecos, t_end = run_ecos(out / "sine.ssp", H, N, observe, parameter_set="sine")
    assert abs(t_end - STOP) < 1e-12
    assert arm2.get("reference.amplitude[1]") == 0.25 and np.all(ecos["reference.amplitude[1]"] == 0.25)  # the set applied
    assert np.all(ecos["controller.k[2]"] == arm2.get("controller.k[2]"))
    frame = simulate(arm2, stop=STOP, step=H, fmi_version=3, master="jacobi", fmu_dir=build_dir)
    keys = list(_outputs(arm2))
    assert set(keys) <= set(frame.columns) and len(keys) > 20
    _assert_like(ecos, frame, keys, "Ecos")
    assert np.max(np.abs(frame["plant.q[2]"])) > 0.1  # the second joint moves


def test_libcosim_runs_the_fmi2_ssp_of_an_n_dof_loop_like_psmc_simulate(tmp_path, build_dir, arm2):
    ssp = export_ssp(arm2, tmp_path / "arm2.ssp", fmi_version=2, step=H, stop=STOP, fmu_dir=build_dir,
                     platforms=["x86_64-linux"], parameter_files=True)
    states = [f"{inst}.{n}[{i}]" for inst, names in (("plant", ("q", "qd")), ("controller", ("p", "pd")),
                                                     ("reference", ("q_d", "qd_d", "qdd_d"))) for n in names for i in (1, 2)]
    lib = run_libcosim(ssp, STOP, round(H * 1e9), states + ["reference.amplitude[2]"])
    assert arm2.get("reference.amplitude[2]") == 0.15 and np.all(lib["reference.amplitude[2]"] == 0.15)
    frame = simulate(arm2, stop=STOP, step=H, fmi_version=2, master="jacobi", fmu_dir=build_dir)
    _assert_like(lib, frame, states, "libcosim")


def test_the_flat_view_is_a_valid_fmu_that_runs_like_the_array_fmu(tmp_path, build_dir, arm2):
    """fmpy's checker passes the flat Plant; fmpy runs it (one value per value reference) to the same
    numbers as the array Plant; the array Plant's value references stay below FLAT_VR_BASE."""
    path = ensure_fmu(arm2.instances["plant"], 3, build_dir)
    assert has_arrays(path)
    flat = write_flat_fmu(path, tmp_path / "flat" / path.name)
    assert not has_arrays(flat)
    assert validate_fmu(str(flat)) == []
    md_array, md_flat = fmpy.read_model_description(str(path)), fmpy.read_model_description(str(flat))
    assert max(v.valueReference for v in md_array.modelVariables) < FLAT_VR_BASE
    names = [v.name for v in md_flat.modelVariables]
    assert {"q[1]", "q[2]", "qd0[2]", "u[1]"} <= set(names) and "q" not in names
    by_name = {v.name: v for v in md_flat.modelVariables}
    assert by_name["qd[2]"].derivative is by_name["q[2]"]
    u = np.array([(t, 1.0, -2.0) for t in (0.0, 0.01)], dtype=[("time", float), ("u[1]", float), ("u[2]", float)])
    u_array = np.array([(t, (1.0, -2.0)) for t in (0.0, 0.01)], dtype=[("time", float), ("u", float, (2,))])
    kwargs = dict(stop_time=0.01, step_size=1e-4, output_interval=1e-4, fmi_call_logger=None)
    a = fmpy.simulate_fmu(str(path), input=u_array, output=["q", "qd"], **kwargs)
    b = fmpy.simulate_fmu(str(flat), input=u, output=["q[1]", "q[2]", "qd[1]", "qd[2]"], **kwargs)
    for i in (1, 2):
        assert np.array_equal(a["q"][:, i - 1], b[f"q[{i}]"]) and np.array_equal(a["qd"][:, i - 1], b[f"qd[{i}]"])
    assert np.abs(b["q[2]"][-1]) > 0


def test_the_c_layer_uses_the_same_flat_base():
    header = (ROOT / "fmus" / "fmi" / "instance.h").read_text()
    assert f"#define FLAT_VR_BASE 0x{FLAT_VR_BASE:08x}u" in header


def test_scalar_fmi3_fmus_go_into_the_ssp_as_they_are(tmp_path, build_dir):
    system = scenarios.get("sine").system({})
    ssp = export_ssp(system, tmp_path / "sine.ssp", fmi_version=3, step=H, stop=STOP, fmu_dir=build_dir,
                     platforms=["x86_64-linux"])
    with zipfile.ZipFile(ssp) as zf:
        for model in system.instances.values():
            assert zf.read(f"resources/{model}.fmu") == ensure_fmu(model, 3, build_dir).read_bytes()


def test_a_missing_engine_skips_here_and_fails_under_ci(monkeypatch):
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception):
        require("no_such_engine_xyz")
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI=true runs every engine test"):
        require("no_such_engine_xyz")
