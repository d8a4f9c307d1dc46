"""Random call sequences, bad values and NULL arrays: the FMUs answer with error
statuses, never a crash (each FMU fuzzed in a child process)."""
import subprocess
import zlib
import sys
from pathlib import Path

import pytest

from psmc_cosim.building.components import COMPONENTS

FUZZ = Path(__file__).with_name("fmi_fuzz.py")


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("name", COMPONENTS)
def test_random_call_sequences_never_crash(fmu_paths, name, version):
    proc = subprocess.run([sys.executable, str(FUZZ), str(fmu_paths[name, version]), str(zlib.crc32(name.encode()) % 1000), "150"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"exit {proc.returncode}: {proc.stderr[-2000:]}"
    calls, errors = map(int, proc.stdout.split())
    assert calls > 1000
    assert 0 < errors < calls  # misuse was refused, and legal calls went through
