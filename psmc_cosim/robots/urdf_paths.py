"""The paths a URDF names, checked without opening them: a mesh's filename (`check_mesh_path`)
and a plant spec's ``[plant] urdf`` (`resolve_urdf`) must stay inside their file's folder,
symbolic links resolved; and the errors of reading a URDF (`UrdfError`)."""
from __future__ import annotations

import os
from pathlib import Path, PurePosixPath

from .model import ModelError


class UrdfError(ModelError):
    """A URDF that cannot be turned into a chain: ``file: element: problem``."""


class UrdfPathError(UrdfError):
    """A plant spec's URDF path that is absolute or leaves the spec's folder (`resolve_urdf`)."""


def check_mesh_path(filename, path, fail, real_dirs=None):
    """A mesh reference is never opened; still, a file path must stay inside the URDF's folder
    (``package://`` resources are not paths and are accepted)."""
    if filename.startswith("package://"):
        return
    text = filename[len("file://"):] if filename.startswith("file://") else filename
    if "://" in text:
        fail(f"mesh filename {filename!r}: only package:// and paths inside the URDF's folder are allowed")
    if inside(path.parent, text, real_dirs) is None:
        fail(f"mesh filename {filename!r} escapes the URDF's folder")


def inside(folder, text, real_dirs=None):
    """The real path of ``text`` in ``folder``; None if absolute or out of it (links resolved).
    ``real_dirs``: a dict keeping the real paths of the directories met (a file of many meshes)."""
    if os.path.isabs(text) or PurePosixPath(text).is_absolute():
        return None
    real_dirs = {} if real_dirs is None else real_dirs
    head, tail = os.path.split(text)
    for key, where in ((folder, folder), ((folder, head), os.path.join(folder, head))):
        if key not in real_dirs:
            real_dirs[key] = os.path.realpath(where)
    target = os.path.join(real_dirs[folder, head], tail)
    if tail in ("", ".", "..") or os.path.islink(target):
        target = os.path.realpath(target)
    if os.path.commonpath([real_dirs[folder], target]) != real_dirs[folder]:
        return None
    return Path(target)


def resolve_urdf(spec_path: str | os.PathLike, text: str) -> Path:
    """The URDF a plant spec names, relative to the spec's folder.

    Args:
        spec_path: The plant spec's file.
        text: Its ``plant.urdf``, a path relative to the spec's folder.

    Returns:
        The URDF's real path (links resolved).

    Raises:
        UrdfPathError: the path is absolute or leaves the spec's folder.
    """
    found = inside(Path(spec_path).parent, text)
    if found is None:
        raise UrdfPathError(f"{Path(spec_path).name}: plant.urdf {text!r}: the path must stay inside the spec's folder")
    return found
