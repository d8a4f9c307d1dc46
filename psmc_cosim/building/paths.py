"""Output paths checked before any work starts.

Every command that writes calls one of these first, so that a run is never computed only
to fail at the end on a path it cannot write. The checks create (and remove) a probe file in
the folder, or in its nearest existing ancestor when it is still to be made: permission bits
alone do not tell (root may write where the bits forbid, and /proc refuses files whatever
they say).
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

from ..errors import PsmcError


class OutputPathError(PsmcError):
    """An output path that cannot be written: names the option, the path and the problem."""


def _nearest_folder(folder: Path, option: str, path) -> Path:
    """The folder itself if it exists, else its nearest existing ancestor (where it would be made)."""
    for parent in [folder, *folder.parents]:
        if parent.exists():
            if not parent.is_dir():
                raise OutputPathError(f"{option} {path}: {parent} is a file, not a folder")
            return parent
    return Path(".")


def _probe(folder: Path, option: str, path) -> None:
    try:
        fd, probe = tempfile.mkstemp(prefix=".psmc-probe-", dir=folder)
    except OSError as exc:
        raise OutputPathError(f"{option} {path}: cannot write in {folder}: {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(probe)


def check_output_file(path, option="--out") -> Path:
    """Return ``path`` as a Path once its folder (or, if it is still to be made, its nearest
    existing ancestor) takes a new file and ``path`` itself is not a folder; else raise
    OutputPathError. Nothing is made: the writer makes the missing folders."""
    target = Path(path)
    if str(path) == "" or target.is_dir():
        raise OutputPathError(f"{option} {path!s}: is a folder, expected a file name")
    if target.exists() and not os.access(target, os.W_OK):
        raise OutputPathError(f"{option} {path}: the file exists and is not writable")
    _probe(_nearest_folder(target.parent, option, path), option, path)
    return target


def check_output_folder(path, option="--out") -> Path:
    """Return ``path`` as a Path once it is a folder that takes new files, or can be made as
    one (its nearest existing ancestor takes new files); else raise OutputPathError."""
    folder = Path(path)
    if str(path) == "":
        raise OutputPathError(f"{option}: expected a folder name, got an empty string")
    _probe(_nearest_folder(folder, option, path), option, path)
    return folder
