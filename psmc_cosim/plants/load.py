"""``load(path)``: read a plant spec with the reader of its form.

A spec whose ``[plant]`` names a ``urdf`` is a robot's (`urdf_spec.UrdfReader`); one that names
its coordinates at the top level (``q = [...]``) is in vector form (`vector.VectorReader`);
any other is in the scalar form (`scalar.ScalarReader`). Every reader returns the same
`spec.PlantSpec`, or raises `spec.SpecError` naming the file, the key and the problem.
"""
from __future__ import annotations

from ..specfile import SpecFile
from .scalar import ScalarReader
from .spec import PlantSpec, SpecError
from .urdf_spec import UrdfReader
from .vector import VectorReader


def reader_for(data):
    """The reader class of a spec's tables ``data``."""
    if isinstance(data.get("plant"), dict) and "urdf" in data["plant"]:
        return UrdfReader
    return VectorReader if "q" in data else ScalarReader


def load(path) -> PlantSpec:
    """Read and check the spec at ``path``; SpecError names the file, the key and the problem.

    Args:
        path: a plant spec's TOML file (scalar, vector or URDF form).

    Returns:
        The checked `PlantSpec`.
    """
    f = SpecFile.open(path, "plant spec", SpecError)
    return reader_for(f.data)(f.path, f.data, SpecError).spec()
