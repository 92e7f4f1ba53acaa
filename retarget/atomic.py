"""Atomic file writes (a temporary file beside the destination, then a rename) and the checks
that an output can be written at all, made before any work.

An interrupted or failing writer never leaves a half-written file under the final name; a write
that fails on the operating system's side (disk full, quota, I/O error) is an `OutputWriteError`.
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import BinaryIO

from .errors import OutputPathError, OutputWriteError


def atomic_write(path: str | Path, write: Callable[[BinaryIO], None]) -> None:
    """Call `write(stream)` on a temporary binary file beside `path`, then rename it to `path`."""
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "wb") as stream:
            write(stream)
        os.chmod(tmp, _new_file_mode(path))  # mkstemp makes 0600; a written file gets the usual mode
        os.replace(tmp, path)
    except OSError as exc:
        raise OutputWriteError(path, exc.strerror or str(exc)) from None
    finally:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)


def _new_file_mode(path: Path) -> int:
    """The mode an ordinary write would leave: the replaced file's, else 0666 less the umask."""
    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write `text` as UTF-8 to `path` atomically, line ends exactly as given."""
    data = text.encode("utf-8")

    def write(stream: BinaryIO) -> None:
        stream.write(data)

    atomic_write(path, write)


def _nearest_existing(path: Path) -> Path:
    for folder in path.parents:
        if folder.exists():
            return folder
    return Path(path.anchor or ".")


def check_writable(path: str | Path) -> Path:
    """Raise `OutputPathError` unless a file can be written at `path` (its missing folders are
    created when it is written): not an existing folder or special file, not under a plain file,
    in a folder that accepts a new file (probed with a temporary file, which also catches
    read-only file systems and a root user's denials that permission bits do not show)."""
    path = Path(path)
    if path.exists() or path.is_symlink():
        mode = os.stat(path).st_mode if path.exists() else 0
        if stat.S_ISDIR(mode):
            raise OutputPathError(path, "is an existing folder; expected a file name")
        if path.exists() and not stat.S_ISREG(mode):
            raise OutputPathError(path, "is an existing special file (FIFO, device or socket); expected a file name")
    folder = _nearest_existing(path)
    if not folder.is_dir():
        raise OutputPathError(path, f"cannot create it: {folder} is a file, not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=".retarget-probe-", dir=folder)
    except OSError as exc:
        raise OutputPathError(path, f"cannot write in {folder}: {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(probe)
    return path


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return a.resolve() == b.resolve()


def check_distinct(outputs: Sequence[str | Path], inputs: Iterable[str | Path] = ()) -> None:
    """Raise `OutputPathError` when an output is given twice or is one of the inputs (it would
    overwrite the clip being read)."""
    paths = [Path(p) for p in outputs]
    for k, path in enumerate(paths):
        for earlier in paths[:k]:
            if _same_file(path, earlier):
                raise OutputPathError(path, f"given twice as an output (also as {earlier})")
        for source in inputs:
            if _same_file(path, Path(source)):
                raise OutputPathError(
                    path, "is the input; writing it would overwrite the clip being read (choose another output name)"
                )
