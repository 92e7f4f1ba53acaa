"""Progress of long work: frames done, rate and time left, on one line of a terminal.

Library code reports through `report(label, done, total)`, a no-op unless a reporter was set
with `reporting(...)`; the CLI sets a `TerminalProgress` only when stderr is a terminal and
`--json` was not asked for (`progress_reporting`), so logs, pipes and scripts stay quiet.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Protocol, TextIO


class Reporter(Protocol):
    def update(self, label: str, done: int, total: int) -> None: ...


_current: ContextVar[Reporter | None] = ContextVar("retarget_progress", default=None)


def active() -> bool:
    """Whether a reporter listens (work may then be split to report as it goes)."""
    return _current.get() is not None


def report(label: str, done: int, total: int) -> None:
    """`done` of `total` frames of the step `label` are finished."""
    reporter = _current.get()
    if reporter is not None:
        reporter.update(label, done, total)


def chunks(label: str, total: int, size: int) -> Iterator[tuple[int, int]]:
    """(start, stop) ranges covering range(total) in steps of `size`, reporting after each."""
    report(label, 0, total)
    for start in range(0, total, size):
        stop = min(start + size, total)
        yield start, stop
        report(label, stop, total)


def format_duration(seconds: float) -> str:
    """Whole seconds as m:ss, or h:mm:ss from an hour on."""
    seconds = max(int(round(seconds)), 0)
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"


def format_progress(label: str, done: int, total: int, elapsed_s: float) -> str:
    """`solving: 1200/2751 frames (44%), 400 frames/s, 0:04 left` (rate and time left once
    some frames are done)."""
    percent = 100.0 * done / total if total else 100.0
    text = f"{label}: {done}/{total} frames ({percent:.0f}%)"
    if done > 0 and elapsed_s > 0:
        rate = done / elapsed_s
        text += f", {rate:.0f} frames/s, {format_duration((total - done) / rate)} left"
    return text


class TerminalProgress:
    """Rewrites one line of `stream` (carriage return), at most every `interval_s` seconds."""

    def __init__(
        self, stream: TextIO, prefix: str, interval_s: float = 0.25, clock: Callable[[], float] = time.monotonic
    ):
        self.stream = stream
        self.prefix = prefix
        self.interval_s = interval_s
        self.clock = clock
        self._label: str | None = None
        self._started = 0.0
        self._shown_at = float("-inf")
        self._width = 0

    def update(self, label: str, done: int, total: int) -> None:
        now = self.clock()
        if label != self._label:
            self._label, self._started = label, now
        if done < total and now - self._shown_at < self.interval_s:
            return
        self._shown_at = now
        line = f"{self.prefix}: {format_progress(label, done, total, now - self._started)}"
        self.stream.write("\r" + line.ljust(self._width))
        self.stream.flush()
        self._width = len(line)

    def close(self) -> None:
        """Erase the line, so what follows starts on a clean line."""
        if self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self.stream.flush()
            self._width = 0


@contextmanager
def reporting(reporter: Reporter | None) -> Iterator[None]:
    """Send `report` calls to `reporter` (None: nowhere) within the block."""
    token = _current.set(reporter)
    try:
        yield
    finally:
        _current.reset(token)


def wants_progress(stream: TextIO, json_output: bool) -> bool:
    """Progress goes to a terminal only: not with --json, not into a pipe or a log file."""
    isatty = getattr(stream, "isatty", None)
    return not json_output and bool(isatty and isatty())


@contextmanager
def progress_reporting(stream: TextIO, json_output: bool, prefix: str) -> Iterator[None]:
    """The CLI's progress for the block: a `TerminalProgress` when `wants_progress`, else none."""
    reporter = TerminalProgress(stream, prefix) if wants_progress(stream, json_output) else None
    try:
        with reporting(reporter):
            yield
    finally:
        if reporter is not None:
            reporter.close()
