"""The FMI functions declared in fmpy's copy of the standard headers, to compare an FMU
binary's exported symbols against (tests/test_fmus.py, tests/test_platforms.py)."""
import re

from psmc_cosim.building.toolchain import FMI_HEADERS


def header_functions(version):
    """The names of every function declared in fmi{version}Functions.h."""
    text = (FMI_HEADERS / f"fmi{version}Functions.h").read_text()
    return set(re.findall(rf"FMI{version}_Export (fmi{version}\w+)TYPE", text))
