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
    from psmc_cosim import report
    from psmc_cosim.cli import main

    out = tmp_path_factory.mktemp("report") / "validation.html"
    with pytest.MonkeyPatch.context() as mp:  # the session's FMUs, not the repo's build/
        mp.setattr(report, "DEFAULT_BUILD_DIR", fmu_dir)
        assert main(["report", "--quick", "--no-progress", "--out", str(out)]) == 0
    return out


@pytest.fixture
def open_plant(fmu_paths):
    """``open_plant(version, parameters=None, initialize=True)``: an instantiated Plant slave with
    ``parameters`` set and, unless told otherwise, through Initialization Mode; freed afterwards."""
    from psmc_cosim.building.components import load
    from psmc_cosim.cosim.master import Slave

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
