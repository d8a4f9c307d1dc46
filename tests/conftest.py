import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))  # the oracle

from psmc_cosim.building.build import build_all  # noqa: E402
from psmc_cosim.building.components import COMPONENTS  # noqa: E402


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """Every FMU, both FMI versions, built once for the session from the repo's sources."""
    out = tmp_path_factory.mktemp("fmus")
    build_all(out)
    return out


@pytest.fixture(scope="session")
def quick_report(tmp_path_factory, fmu_dir):
    """``psmc report --quick`` on the session's FMUs, written once (the report and browser tests read it)."""
    from psmc_cosim.cli import main
    from psmc_cosim.report import render

    out = tmp_path_factory.mktemp("report") / "validation.html"
    with pytest.MonkeyPatch.context() as mp:  # the session's FMUs, not the repo's build/
        mp.setattr(render, "DEFAULT_BUILD_DIR", fmu_dir)
        assert main(["report", "--quick", "--no-progress", "--out", str(out)]) == 0
    return out


ARM2 = Path(__file__).parents[1] / "examples" / "plants" / "arm2.toml"
ARM2_STOP = 0.4      # [s]: every run of the short arm2 report (its --quick runs are 0.5 to 1.5 s)
ARM2_HORIZON = 0.3   # [s]: its premise run


@pytest.fixture(scope="session")
def arm2_report(tmp_path_factory, fmu_dir):
    """``psmc report --plant arm2.toml --quick`` on the session's FMUs with every run cut to
    ARM2_STOP and the premise run to ARM2_HORIZON (the n-DOF report and browser tests read it)."""
    import dataclasses

    from psmc_cosim.cli import main
    from psmc_cosim.cosim import scenarios
    from psmc_cosim.report import premise_table, render

    runs = scenarios.plant_report_runs
    out = tmp_path_factory.mktemp("arm2") / "arm2.html"
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(render, "DEFAULT_BUILD_DIR", fmu_dir)
        mp.setattr(premise_table, "QUICK_HORIZON", ARM2_HORIZON)
        mp.setattr(scenarios, "plant_report_runs", lambda spec, names: tuple(
            dataclasses.replace(r, quick_stop=min(r.quick_stop, ARM2_STOP)) for r in runs(spec, names)))
        assert main(["report", "--plant", str(ARM2), "--quick", "--no-progress", "--out", str(out)]) == 0
    return out


@pytest.fixture
def open_plant(fmu_paths):
    """``open_plant(version, parameters=None, initialize=True)``: an instantiated Plant slave with
    ``parameters`` set and, unless told otherwise, through Initialization Mode; freed afterwards."""
    from psmc_cosim.building.components import load
    from psmc_cosim.cosim.slave import Slave

    opened = []

    def make(version, parameters=None, initialize=True):
        slave = Slave(fmu_paths["Plant", version], "plant")
        opened.append(slave)
        if parameters:
            slave.set_parameters(load("Plant"), parameters)
        if initialize:
            slave.initialize()
            slave.call("exitInitializationMode")
        return slave

    yield make
    for slave in opened:
        slave.free()


@pytest.fixture(scope="session")
def fmu_paths(fmu_dir):
    return {(name, v): fmu_dir / f"fmi{v}" / f"{name}.fmu" for name in COMPONENTS for v in (2, 3)}


def pytest_terminal_summary(terminalreporter):
    """One line naming the versions this run resolved (CI makes a fresh environment each time)."""
    from importlib.metadata import version

    names = ("pytest", "numpy", "pandas", "fmpy", "control")
    terminalreporter.write_line("versions: " + ", ".join(f"{n} {version(n)}" for n in names))
