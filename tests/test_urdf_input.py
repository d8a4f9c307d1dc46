"""URDF inputs that must not pass silently (issue 29 item 6): a physically impossible inertia, a
limit of 0 (read as "no limit" with a warning that names the joint), a negative limit, and a
file too large or with too many links (refused before any other work, with its size)."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from psmc_cosim.cli import main
from psmc_cosim.robots import model, urdf

ARM3 = Path(__file__).parent / "robots" / "arm3.urdf"
LINK2B = '<inertia ixx="0.001" ixy="0" ixz="0.0001" iyy="0.002" iyz="0" izz="0.0015"/>'
LIMIT2 = '<limit lower="-1.5" upper="1.8" velocity="2.5" effort="40"/>'


def _write(tmp_path, text, name="robot.urdf"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _arm3(tmp_path, old, new, name="robot.urdf"):
    text = ARM3.read_text()
    assert text.count(old) == 1
    return _write(tmp_path, text.replace(old, new), name)


def _import(path, capsys):
    code = main(["plant", "import", str(path), "--out", str(path.with_suffix(".toml")), "--sampled-k", "--no-premise-run"])
    return code, capsys.readouterr()


@pytest.mark.parametrize("inertia, values", [
    # diagonal 1, 1, 3: 3 > 1 + 1 (a body with these moments would need negative mass density)
    ('ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.003"', "0.001, 0.001, 0.003"),
    # rotated: eigenvalues of [[2, 1, 0], [1, 2, 0], [0, 0, 5]]·1e-3 are 1, 3, 5 (·1e-3): 5 > 1 + 3
    ('ixx="0.002" ixy="0.001" ixz="0" iyy="0.002" iyz="0" izz="0.005"', "0.001, 0.003, 0.005"),
])
def test_an_inertia_breaking_the_triangle_inequality_is_refused(tmp_path, capsys, inertia, values):
    """Positive definite, so refused today only by the triangle inequality; exit 2, one line
    naming the link (link2b, fixed to link2) and the principal moments."""
    path = _arm3(tmp_path, LINK2B, f"<inertia {inertia}/>")
    code, out = _import(path, capsys)
    assert code == 2 and len(out.err.strip().splitlines()) == 1
    assert "link2b" in out.err and "triangle inequality" in out.err and values in out.err
    assert "Traceback" not in out.err and not path.with_suffix(".toml").exists()


def test_triangle_tolerance_is_relative_1e_9():
    """A flat plate sits on the equality: λ3 = λ1 + λ2 passes, and so does an excess of
    0.5e-9·trace; 2e-9·trace is refused (trace ≈ 6 here)."""
    assert model.TRIANGLE_TOLERANCE == 1e-9
    for excess, refused in ((0.0, False), (3e-9, False), (1.2e-8, True)):
        inertia = np.diag([1.0, 2.0, 3.0 + excess])         # relative excess: excess / 6
        assert (model.inertia_problem(1.0, inertia) is not None) is refused, excess
    # a thin rod of mass m, length l about its centre: (m l²/12, m l²/12, 0) is singular: refused
    assert "positive definite" in model.inertia_problem(2.0, np.diag([1 / 6, 1 / 6, 0.0]))


@pytest.mark.parametrize("inertia, mass, message", [
    (LINK2B.replace('iyy="0.002"', 'iyy="-0.002"'), "0.6", "not positive definite"),
    (LINK2B, "-0.6", "mass must be >= 0, got -0.6"),
    (LINK2B.replace('izz="0.0015"', 'izz="inf"'), "0.6", "not finite: 'inf'"),
    (LINK2B.replace('izz="0.0015"', 'izz="nan"'), "0.6", "not finite: 'nan'"),
])
def test_an_impossible_body_is_refused_naming_the_link(tmp_path, capsys, inertia, mass, message):
    path = _arm3(tmp_path, LINK2B, inertia)
    text = path.read_text()
    start = text.index('<link name="link2b">')
    end = text.index("</link>", start)
    path.write_text(text[:start] + text[start:end].replace('<mass value="0.6"/>', f'<mass value="{mass}"/>') + text[end:])
    code, out = _import(path, capsys)
    assert code == 2 and "link2b" in out.err and message in out.err, out.err


@pytest.mark.parametrize("attribute", ["effort", "velocity"])
def test_a_zero_limit_is_read_as_no_limit_with_a_warning(tmp_path, capsys, attribute):
    """effort="0" / velocity="0" on joint2: imported (exit 0), joint2's bound is None, the other
    joints keep theirs, and stderr names the joint and the reading, once per file."""
    value = {"effort": 'effort="40"', "velocity": 'velocity="2.5"'}[attribute]
    path = _arm3(tmp_path, LIMIT2, LIMIT2.replace(value, f'{attribute}="0"'))
    robot = urdf.load(path)
    assert getattr(robot.joint("joint2"), attribute) is None
    assert getattr(robot.joint("joint1"), attribute) is not None
    err = capsys.readouterr().err
    assert err.count("psmc: warning:") == 1
    assert "joint 'joint2'" in err and f'{attribute}="0": no {attribute} limit' in err
    urdf.load(path)
    assert capsys.readouterr().err == ""             # once per file and joint in a process
    other = _arm3(tmp_path, LIMIT2, LIMIT2.replace(value, f'{attribute}="0"') + "<!-- another file -->", "other.urdf")
    code, out = _import(other, capsys)      # loaded from here and from the spec's copy: one warning
    assert code == 0 and out.err.count(f"joint 'joint2' <limit>: {attribute}") == 1


def test_an_absent_limit_attribute_is_warned_too(tmp_path, capsys):
    path = _arm3(tmp_path, LIMIT2, '<limit lower="-1.5" upper="1.8" effort="40"/>')
    assert urdf.load(path).joint("joint2").velocity is None
    assert "joint 'joint2' <limit>: velocity absent: no velocity limit" in capsys.readouterr().err


@pytest.mark.parametrize("attribute", ["effort", "velocity"])
def test_a_negative_limit_is_refused(tmp_path, capsys, attribute):
    value = {"effort": 'effort="40"', "velocity": 'velocity="2.5"'}[attribute]
    code, out = _import(_arm3(tmp_path, LIMIT2, LIMIT2.replace(value, f'{attribute}="-2"')), capsys)
    assert code == 2 and "joint 'joint2' <limit>" in out.err and f"{attribute} must be >= 0" in out.err and "-2" in out.err


def _padded(tmp_path, size, kind):
    """arm3 padded to ``size`` bytes with a comment or with massless visual links on fixed joints."""
    text = ARM3.read_text().rsplit("</robot>", 1)[0]
    if kind == "comment":
        extra = "<!-- " + "x" * (size - len(text) - 20) + " -->\n"
    else:
        parts, i, total = [], 0, len(text)
        while total < size - 200:
            part = (f'<link name="d{i}"><visual><geometry><mesh filename="package://r/m{i}.stl"/></geometry></visual>'
                    f'</link><joint name="jd{i}" type="fixed"><parent link="base_link"/><child link="d{i}"/></joint>\n')
            parts.append(part)
            total += len(part)
            i += 1
        extra = "".join(parts)
    return _write(tmp_path, text + extra + "</robot>\n", f"{kind}.urdf")


@pytest.mark.parametrize("kind", ["comment", "visual links"])
def test_a_5_mb_urdf_is_refused_fast_with_its_size(tmp_path, capsys, kind):
    path = _padded(tmp_path, 5 * 1024 * 1024, kind.split()[0])
    size = path.stat().st_size
    assert size > urdf.MAX_BYTES == 1024 * 1024
    start = time.perf_counter()
    code, out = _import(path, capsys)
    assert code == 2 and f"{size} bytes" in out.err and str(urdf.MAX_BYTES) in out.err
    assert time.perf_counter() - start < 5


def test_a_urdf_just_below_the_size_limit_is_read(tmp_path):
    path = _padded(tmp_path, urdf.MAX_BYTES - 1000, "comment")
    assert urdf.load(path).names == ("joint1", "joint2", "joint3")


@pytest.mark.parametrize("deep", [False, True])
def test_the_link_count_is_bounded_and_a_deep_tree_is_walked(tmp_path, deep):
    """MAX_LINKS links on fixed joints, side by side or one below the other (no recursion limit),
    are merged away; one more link is refused naming the count."""
    text = ARM3.read_text().rsplit("</robot>", 1)[0]
    have = text.count("<link ")

    def urdf_with(count):
        parents = ["base_link" if not deep or i == 0 else f"d{i - 1}" for i in range(count)]
        links = [f'<link name="d{i}"/><joint name="jd{i}" type="fixed"><parent link="{parent}"/><child link="d{i}"/></joint>'
                 for i, parent in enumerate(parents)]
        return _write(tmp_path, text + "\n".join(links) + "</robot>\n")

    assert urdf.load(urdf_with(urdf.MAX_LINKS - have)).n == 3
    with pytest.raises(urdf.UrdfError, match=f"{urdf.MAX_LINKS + 1} <link> elements"):
        urdf.load(urdf_with(urdf.MAX_LINKS - have + 1))
