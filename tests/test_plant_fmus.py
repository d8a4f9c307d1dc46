"""FMUs generated from the plant specs of examples/plants/: both checkers pass, the generated
underwater vehicle reproduces the built-in one, every example matches the plain-Python
oracle of its own plant (k = 0) and tracks its reference with the paper's k."""
import functools
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from psmc_cosim.cosim import scenarios
from psmc_cosim.building.build import build_fmu
from psmc_cosim.building.toolchain import native_platform
from psmc_cosim.cosim.master import simulate
from psmc_cosim.plants import generate
from psmc_cosim.plants.load import load

import oracle

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "plants"
NAMES = ("underwater", "maglev", "duffing")


@functools.cache
def _registered(name):
    loaded = load(EXAMPLES / f"{name}.toml")
    return loaded, generate.register(loaded)


@pytest.fixture(scope="module")
def plant_fmus(tmp_path_factory):
    return tmp_path_factory.mktemp("plant_fmus")


def _run(name, fmu_dir, stop=1.0, **overrides):
    loaded, names = _registered(name)
    system = scenarios.for_plant("sine", loaded, names).system({f"controller.{k}": v for k, v in overrides.items()})
    return simulate(system, stop=stop, step=1e-5, fmu_dir=fmu_dir)


def _passes_both_checkers(fmu, version):
    """fmpy's validator and fmutool's checker find nothing in ``fmu``."""
    assert validate_fmu(str(fmu)) == [], fmu
    check = subprocess.run(["fmutool", "-input", str(fmu), "-check"], capture_output=True, text=True)
    out = check.stdout + check.stderr
    assert check.returncode == 0 and "No semantic error" in out and f"compliant with FMI-{version}.0" in out, out


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("version", (2, 3))
def test_generated_fmus_pass_both_checkers(tmp_path, name, version):
    _, names = _registered(name)
    for component in names.values():
        _passes_both_checkers(build_fmu(component, version, tmp_path, platforms=[native_platform()]), version)


@pytest.mark.parametrize("name", ("arm2", "arm3"))
@pytest.mark.parametrize("version", (2, 3))
def test_every_fmu_of_a_vector_spec_passes_both_checkers(tmp_path, name, version):
    """The seven FMUs of an n-DOF loop (the spec's Plant, PSMC, SMC and the sized Reference, PID,
    Monitor, Envelope): fmpy's validator and fmutool's checker find nothing."""
    loaded, _ = _registered(name)
    names = generate.names(loaded)
    assert len(names) == 7 and names["Monitor"] == f"{loaded.name}Monitor"
    for component in names.values():
        _passes_both_checkers(build_fmu(component, version, tmp_path, platforms=[native_platform()]), version)


@pytest.mark.parametrize("k", (0.0, 1e5))
def test_generated_underwater_reproduces_the_built_in_fmus(plant_fmus, fmu_dir, k):
    generated = _run("underwater", plant_fmus, k=k)
    built_in = simulate(scenarios.get("sine").system({"controller.k": k}), stop=1.0, step=1e-5, fmu_dir=fmu_dir)
    if k == 0.0:
        for column in ("plant.q", "controller.p", "controller.s"):
            np.testing.assert_allclose(generated[column].iloc[-1], built_in[column].iloc[-1], rtol=1e-12, atol=0)
    else:
        late = generated.index >= 0.5
        for column in ("controller.e1", "controller.s"):
            a, b = np.max(np.abs(generated[column][late])), np.max(np.abs(built_in[column][late]))
            assert abs(a / b - 1) < 0.01, (column, a, b)


def _oracle(name, stop=1.0, k=0.0):
    loaded, _ = _registered(name)
    ref = {"amplitude": loaded.reference.get("amplitude", 0.015), "period": loaded.reference.get("period", 4.0),
           "offset": loaded.reference.get("offset", 0.015), "phase": loaded.reference.get("phase", -math.pi / 2)}
    return oracle.simulate(stop, 1e-5, k=k, plant=oracle.SpecPlant(loaded), model={}, q0=loaded.initial.get("q0", 0.0),
                           reference=lambda t: oracle.sine_reference(t, **ref))


@pytest.mark.parametrize("name", NAMES)
def test_every_example_matches_its_oracle_without_switching(plant_fmus, name):
    fmus, reference = _run(name, plant_fmus, k=0.0), _oracle(name)
    for column, key in (("plant.q", "q"), ("controller.p", "p"), ("controller.s", "s"), ("controller.u", "u")):
        a, b = fmus[column].to_numpy(), reference[key]
        assert np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(b)), (name, column, np.max(np.abs(a - b)))


@pytest.mark.parametrize("name", ("maglev", "duffing"))
def test_examples_track_their_reference_with_the_paper_gain(plant_fmus, name):
    loaded, _ = _registered(name)
    run = _run(name, plant_fmus, stop=2.0, k=1e5)
    late = run.index >= 1.0
    error = np.max(np.abs(run["plant.q"] - run["reference.q_d"])[late])
    assert error < 0.1 * loaded.reference["amplitude"], error
    assert np.max(np.abs(run["controller.s"][late])) < 2 * 1e5 * 1e-5  # of order k h after reaching


def test_cli_simulates_a_spec_plant(tmp_path, plant_fmus, monkeypatch, capsys):
    from psmc_cosim.cli import main
    from psmc_cosim.cosim.results import read_result

    monkeypatch.setattr("psmc_cosim.building.build.DEFAULT_BUILD_DIR", plant_fmus)
    out = tmp_path / "maglev.csv"
    argv = ["simulate", "sine", "--plant", str(EXAMPLES / "maglev.toml"), "--step", "1e-5", "--stop", "0.01"]
    assert main([*argv, "--out", str(out)]) == 0
    frame = read_result(out)
    assert "plant.gap" in frame and len(frame) == 1001
    np.testing.assert_allclose(frame["plant.gap"], 0.03 - frame["plant.q"], rtol=1e-12)
    assert main([*argv, "--controller", "PID", "--out", str(out)]) == 0


def test_cli_refuses_a_bad_spec_in_one_line(tmp_path, capsys):
    from psmc_cosim.cli import main

    bad = tmp_path / "bad.toml"
    bad.write_text((EXAMPLES / "duffing.toml").read_text().replace('b = "1"\n', 'b = "q.real"\n', 1))
    assert main(["simulate", "sine", "--plant", str(bad), "--step", "1e-5", "--stop", "0.01",
                 "--out", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert f"{bad}: plant.b: attribute access is not allowed" in err and err.count("\n") == 1
    assert not (tmp_path / "x.csv").exists()
