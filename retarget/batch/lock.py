"""One batch per output folder: an advisory lock on OUT_DIR/.retarget-batch.lock.

The lock is `fcntl.flock` on the file, so the kernel drops it when its process ends, however
it ends: a lock file left by a batch that was killed does not block the next one. The file
holds who took the lock (pid, host, start time) for the message of a batch that is refused.

Acquire: open (create) the file, lock it, then check that the path still names the file
locked (a holder that was just releasing may have unlinked it); release: unlink, then unlock.
That keeps two batches from each holding a lock on a different file of the same name.
Where `fcntl` does not exist (Windows), no lock is taken.
"""

from __future__ import annotations

import json
import os
import socket
import time
from datetime import UTC, datetime
from pathlib import Path
from types import ModuleType

from ..errors import RetargetError

fcntl: ModuleType | None
try:
    import fcntl
except ImportError:  # Windows
    fcntl = None

LOCK_NAME = ".retarget-batch.lock"
_HOLDER_WAIT_S = 1.0  # a holder writes its details right after locking; wait that long for them


class OutputLockedError(RetargetError):
    """Another batch is writing into the same output folder."""


def _holder_text(path: Path) -> str:
    deadline = time.monotonic() + _HOLDER_WAIT_S
    while True:
        try:
            holder = json.loads(path.read_text(encoding="utf-8"))
            return f"pid {holder['pid']} on {holder['host']}, started {holder['started']}"
        except (OSError, ValueError, KeyError, TypeError):
            if time.monotonic() > deadline:
                return "holder unknown"
            time.sleep(0.05)


class OutputLock:
    """Exclusive right to write into `out_dir` (a context manager; `acquire` raises
    OutputLockedError naming the holder when another process has it)."""

    def __init__(self, out_dir: str | Path) -> None:
        self.path = Path(out_dir) / LOCK_NAME
        self._fd: int | None = None

    def acquire(self) -> OutputLock:
        if fcntl is None:
            return self
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise OutputLockedError(
                    f"{self.path.parent}: another retarget batch is writing into this folder "
                    f"({_holder_text(self.path)}); wait for it or choose another -o"
                ) from None
            except BaseException:
                os.close(fd)
                raise
            try:
                same_file = os.path.samestat(os.fstat(fd), os.stat(self.path))
            except FileNotFoundError:
                same_file = False
            if same_file:
                break
            os.close(fd)  # locked a file its holder unlinked while releasing: try the new one
        holder = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "started": datetime.now(UTC).isoformat(timespec="seconds"),
        }
        os.ftruncate(fd, 0)
        os.write(fd, (json.dumps(holder) + "\n").encode())
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is None:
            return
        try:
            self.path.unlink(missing_ok=True)
        finally:
            os.close(self._fd)  # closing the last descriptor drops the flock
            self._fd = None

    def __enter__(self) -> OutputLock:
        return self.acquire()

    def __exit__(self, *exc_info) -> None:
        self.release()
