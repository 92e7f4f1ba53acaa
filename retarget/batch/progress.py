"""Progress of a batch on stderr: clips done, frames/s and ETA.

A rich progress bar on a terminal, plain lines otherwise (logs, CI). The ETA is estimated
from input bytes (a clip's time grows with its frame count, hence with its file size), which
is known before any clip has run.
"""

from __future__ import annotations

import sys
import time
from typing import Protocol, TextIO


class ProgressSink(Protocol):
    def note(self, text: str) -> None: ...
    def start(self, clips: int, work_bytes: int) -> None: ...
    def advance(self, record: dict, work_bytes: int) -> None: ...
    def close(self) -> None: ...


def format_eta(seconds: float | None) -> str:
    if seconds is None:
        return "--:--"
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    return (f"{hours}:" if hours else "") + f"{rest // 60:02d}:{rest % 60:02d}"


class _Rates:
    """Running totals shared by both displays."""

    def __init__(self) -> None:
        self.clips = self.done = self.frames = 0
        self.total_bytes = self.done_bytes = 0
        self.started = time.perf_counter()

    def start(self, clips: int, work_bytes: int) -> None:
        self.clips, self.total_bytes = clips, work_bytes
        self.started = time.perf_counter()

    def advance(self, record: dict, work_bytes: int) -> None:
        self.done += 1
        self.frames += record.get("frames") or 0
        self.done_bytes += work_bytes

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.started

    @property
    def frames_per_s(self) -> float:
        return self.frames / max(self.elapsed, 1e-9)

    @property
    def eta_s(self) -> float | None:
        if self.done_bytes <= 0:
            return None
        return self.elapsed * (self.total_bytes - self.done_bytes) / self.done_bytes


class NullProgress(_Rates):
    """Counts, shows nothing (library use, tests)."""

    def note(self, text: str) -> None:
        pass

    def close(self) -> None:
        pass


class LineProgress(_Rates):
    """One line per finished clip."""

    def __init__(self, stream: TextIO) -> None:
        super().__init__()
        self.stream = stream

    def note(self, text: str) -> None:
        """A line about the batch as a whole (e.g. that the solver is being compiled)."""
        print(f"retarget batch: {text}", file=self.stream, flush=True)

    def advance(self, record: dict, work_bytes: int) -> None:
        super().advance(record, work_bytes)
        what = record.get("status", "")
        if record.get("frames"):
            what += f", {record['frames']} frames in {record.get('time_s', 0):.2f} s"
        if record.get("message") and record.get("status") != "ok":
            what += f": {record['message']}"
        print(
            f"[{self.done}/{self.clips}] {record.get('clip', '')}: {what} | "
            f"{self.frames_per_s:.0f} frames/s | ETA {format_eta(self.eta_s)}",
            file=self.stream,
            flush=True,
        )

    def close(self) -> None:
        pass


class RichProgress(_Rates):
    """A rich progress bar (the bar follows input bytes; the text shows clips)."""

    def __init__(self, stream: TextIO) -> None:
        super().__init__()
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        self._bar = Progress(
            TextColumn("[bold]retarget batch"),
            BarColumn(),
            TextColumn("{task.fields[clips]}"),
            TextColumn("{task.fields[rate]}"),
            TimeElapsedColumn(),
            TextColumn("ETA {task.fields[eta]}"),
            console=Console(file=stream),
            transient=False,
        )
        self._task = None
        self._stream = stream

    def note(self, text: str) -> None:
        print(f"retarget batch: {text}", file=self._stream, flush=True)

    def _fields(self) -> dict:
        return {
            "clips": f"{self.done}/{self.clips} clips",
            "rate": f"{self.frames_per_s:.0f} frames/s",
            "eta": format_eta(self.eta_s),
        }

    def start(self, clips: int, work_bytes: int) -> None:
        super().start(clips, work_bytes)
        self._bar.start()
        self._task = self._bar.add_task("batch", total=max(work_bytes, 1), **self._fields())

    def advance(self, record: dict, work_bytes: int) -> None:
        super().advance(record, work_bytes)
        if record.get("status") == "error":
            self._bar.console.print(
                f"{record.get('clip', '')}: error: {record.get('message', '')}", markup=False, highlight=False
            )
        self._bar.update(self._task, completed=self.done_bytes, **self._fields())

    def close(self) -> None:
        self._bar.stop()


def make_progress(stream: TextIO | None = None, quiet: bool = False) -> ProgressSink:
    """Rich bar on a terminal (when rich is installed), plain lines otherwise; nothing if quiet."""
    stream = stream or sys.stderr
    if quiet:
        return NullProgress()
    if getattr(stream, "isatty", lambda: False)():
        try:
            return RichProgress(stream)
        except ImportError:
            pass
    return LineProgress(stream)
