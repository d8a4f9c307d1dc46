"""plants.range_proofs remembers "proved" per spec digest (in memory and under the build folder),
and nothing else: a changed spec, another budget, a "not proved" or a "fails" is decided again."""
import re
from pathlib import Path

import pytest

from psmc_cosim.plants import range_proofs
from psmc_cosim.plants.load import load

ROOT = Path(__file__).resolve().parent.parent
ARM2 = (ROOT / "examples" / "plants" / "arm2.toml").read_text()


@pytest.fixture
def fresh(tmp_path, monkeypatch):
    """An empty cache: a build folder of its own, no key in memory; counts the proofs made."""
    monkeypatch.setenv("PSMC_BUILD_DIR", str(tmp_path / "build"))
    monkeypatch.setattr(range_proofs, "PROVED", set())
    made = []
    real = range_proofs.nonsingular

    def counted(*args, **kwargs):
        outcome = real(*args, **kwargs)
        made.append(outcome.status)
        return outcome
    monkeypatch.setattr(range_proofs, "nonsingular", counted)
    return made


def _write(tmp_path, text, name="arm.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_proof_is_made_once_per_spec_then_read_from_memory_and_disk(tmp_path, fresh, monkeypatch):
    path = _write(tmp_path, ARM2)
    load(path)
    assert fresh == ["proved", "proved"]                      # M̂ and M
    assert len(list((tmp_path / "build" / "proofs").iterdir())) == 2
    load(path)
    assert len(fresh) == 2                                    # the memory
    monkeypatch.setattr(range_proofs, "PROVED", set())       # a new process: the files
    load(path)
    assert len(fresh) == 2


def test_a_changed_spec_or_budget_is_proved_again(tmp_path, fresh, monkeypatch):
    path = _write(tmp_path, ARM2)
    load(path)
    path.write_text(ARM2 + "\n# a comment changes the digest\n")
    load(path)
    assert len(fresh) == 4
    monkeypatch.setattr(range_proofs, "BUDGET", 1.5)
    load(path)
    assert len(fresh) == 6


def test_not_proved_is_not_remembered_and_warns_each_time(tmp_path, fresh, monkeypatch, capsys):
    """det M̂ = (elbow − 0.1)² + 1e-8: not decided within 1 ms, so each load warns again."""
    body = re.sub(r"\[model\]\nM = .*?\nc = ", '[model]\nM = [["1", "0"], ["0", "(elbow - 0.1)**2 + 1e-8"]]\nc = ',
                  ARM2, count=1, flags=re.S)
    assert body != ARM2
    path = _write(tmp_path, body)
    monkeypatch.setattr(range_proofs, "BUDGET", 1e-3)
    for _ in range(2):
        load(path)
        assert "M̂ not proved nonsingular" in capsys.readouterr().err
    assert "not proved" in fresh and fresh.count("not proved") == 2


def test_no_key_without_a_file():
    class NoFile:
        def digest(self):
            raise OSError("no file")
    assert range_proofs.cache_key(NoFile(), "model", 2.0) is None
    assert range_proofs.is_proved(None) is False
