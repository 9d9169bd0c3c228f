"""Writing result files whole or not at all."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import tempfile
from collections.abc import Callable, Iterator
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
    if not os.access(parent, os.W_OK | os.X_OK) or path.exists() and not os.access(path, os.W_OK):
        raise InputError(f"{key} {path}: cannot write there (permission denied)")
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


#: The file in a run directory that lists the files the run wrote (see :func:`staged_directory`).
MANIFEST = ".drake-hds-files"


@contextlib.contextmanager
def staged_directory(out_dir: str | os.PathLike) -> Iterator[Path]:
    """A directory to write a run's files into, that becomes ``out_dir`` only when the block
    ends normally: ``out_dir`` then holds the whole new run, and until then the whole
    previous one (if any); an exception (Ctrl-C, an error) leaves it as it was and removes the
    staged files.

    The files are written into a hidden directory beside ``out_dir``. At the end, the files
    of ``out_dir`` that the previous run wrote (listed in its :data:`MANIFEST`) are replaced
    by the new run's; every other file there (the user's own) is kept and moved over. Ctrl-C
    is held off during the two renames of the swap.
    """
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.new-", dir=out_dir.parent))
    try:
        yield stage
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    written = sorted(p.name for p in stage.iterdir())
    (stage / MANIFEST).write_text("".join(f"{name}\n" for name in written))
    os.chmod(stage, 0o755)  # mkdtemp creates 0700
    previous_sigint = (signal.signal(signal.SIGINT, signal.SIG_IGN)
                       if _in_main_thread() else None)
    try:
        if out_dir.is_dir():
            ours = _files_of_a_run(out_dir)
            for entry in out_dir.iterdir():
                if entry.name not in ours and not (stage / entry.name).exists():
                    os.replace(entry, stage / entry.name)  # the user's own: kept
            old = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.old-", dir=out_dir.parent))
            os.replace(out_dir, old / out_dir.name)
            os.replace(stage, out_dir)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(stage, out_dir)
    finally:
        if previous_sigint is not None:
            signal.signal(signal.SIGINT, previous_sigint)


def _files_of_a_run(run_dir: Path) -> set[str]:
    """The files of ``run_dir`` that a run of this tool wrote: those its manifest lists. A
    run written before manifests (a summary.json with its events) is recognised by its file
    names: the summary, signals, replay and diagram files and the figures named after its
    skills and primitives. Any other directory holds none of ours."""
    manifest = run_dir / MANIFEST
    if manifest.is_file():
        return {line for line in manifest.read_text().splitlines() if line} | {MANIFEST}
    try:
        names = list(json.loads((run_dir / "summary.json").read_text())["events"])
    except (OSError, ValueError, KeyError, TypeError):
        return set()
    figures = {f"{n}{suffix}.png" for n in names for suffix in ("", ".predicted_cost", ".reentry")}
    return {"summary.json", "signals.npz", "replay.html", "diagram.dot", "diagram.svg",
            "activations.png"} | figures


def _in_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()

