"""The FMUs guide's standalone loop (issue 30, "Done when"): the first Python block of
docs/guides/fmus.md, run as written next to `psmc build --out fmus`, gives `psmc simulate`'s q."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from psmc_cosim.cli import main
from psmc_cosim.cosim.results import read_result

ROOT = Path(__file__).resolve().parent.parent
GUIDE = ROOT / "docs" / "guides" / "fmus.md"
ARM2 = ROOT / "examples" / "plants" / "arm2.toml"


def guide_block():
    """The first ```python block of the guide."""
    found = re.search(r"```python\n(.*?)```", GUIDE.read_text(encoding="utf-8"), re.S)
    assert found, "docs/guides/fmus.md has no Python block"
    return found.group(1)


def test_the_guides_plain_fmpy_loop_equals_psmc_simulate(tmp_path, monkeypatch):
    monkeypatch.setattr("psmc_cosim.building.build.DEFAULT_BUILD_DIR", tmp_path / "cache")
    monkeypatch.chdir(tmp_path)
    assert main(["build", "--plant", str(ARM2), "--out", "fmus", "--fmi", "3", "--platforms", "x86_64-linux"]) == 0
    assert main(["simulate", "sine", "--plant", str(ARM2), "--step", "1e-5", "--stop", "0.05", "--out", "psmc.csv"]) == 0
    scope: dict = {}
    exec(compile(guide_block(), str(GUIDE), "exec"), scope)   # noqa: S102 - the guide's own code, run as a reader would
    got = np.array(scope["rows"])
    want = read_result(tmp_path / "psmc.csv")
    assert got.shape == (len(want), 3)
    assert np.allclose(got[:, 0], want.index.to_numpy(), rtol=0, atol=1e-12)
    for j, column in enumerate(("plant.q[1]", "plant.q[2]"), start=1):
        expected = want[column].to_numpy()
        scale = np.max(np.abs(expected))
        assert scale > 0 and np.max(np.abs(got[:, j] - expected)) <= 1e-9 * scale, column
