"""Writing result files whole or not at all."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from drake_hds.errors import InputError


def check_writable(path: str | os.PathLike, *, key: str, suffixes: tuple[str, ...] = ()) -> Path:
    """Checks, before any work is done, that ``path`` can be written.

    Raises:
        InputError: naming ``key`` (e.g. the command-line option) and what was expected.
    """
    path = Path(path)
    if suffixes and path.suffix.lower() not in suffixes:
        raise InputError(
            f"{key} {path}: expected a file name ending in {', '.join(suffixes)}"
        )
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{key} {path}: the directory {parent} does not exist")
    if path.is_dir():
        raise InputError(f"{key} {path}: expected a file, found a directory")
    return path


def write_atomically(path: str | os.PathLike, write: Callable[[Path], None]) -> None:
    """Calls ``write(tmp)`` on a temporary file next to ``path``, then renames it into place,
    so that ``path`` is either the complete new file or untouched."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; results are ordinary files
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_json(path: str | os.PathLike, data) -> None:
    """Writes ``data`` as indented JSON, atomically."""
    write_atomically(path, lambda tmp: tmp.write_text(json.dumps(data, indent=2) + "\n"))
