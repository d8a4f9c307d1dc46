"""``load(path)``: read a plant spec with the reader of its form.

A spec whose ``[plant]`` names a ``urdf`` is a robot's (`urdf_spec.UrdfReader`); one that names
its coordinates at the top level (``q = [...]``) is in vector form (`vector.VectorReader`);
any other is in the scalar form (`scalar.ScalarReader`). Every reader returns the same
`spec.PlantSpec`, or raises `spec.SpecError` naming the file, the key and the problem.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from ..specfile import SpecFile
from .scalar import ScalarReader
from .spec import PlantSpec, SpecError
from .urdf_spec import UrdfReader
from .vector import VectorReader

if TYPE_CHECKING:
    import os

    from .reader import SpecReader


def reader_for(data: dict) -> type[SpecReader]:
    """The reader class of a spec's form.

    Args:
        data: The spec's tables, as its TOML file reads.

    Returns:
        `urdf_spec.UrdfReader` when ``[plant]`` names a ``urdf``, `vector.VectorReader` when the top
        level names ``q``, else `scalar.ScalarReader`.
    """
    if isinstance(data.get("plant"), dict) and "urdf" in data["plant"]:
        return UrdfReader
    return VectorReader if "q" in data else ScalarReader


def load(path: str | os.PathLike) -> PlantSpec:
    """Read and check the spec at ``path``; SpecError names the file, the key and the problem.

    Args:
        path: a plant spec's TOML file (scalar, vector or URDF form).

    Returns:
        The checked `PlantSpec`.

    Raises:
        SpecError: The file, a key or a value is refused (the message names them).
    """
    f = SpecFile.open(path, "plant spec", SpecError)
    return reader_for(f.data)(f.path, f.data, SpecError).spec()
