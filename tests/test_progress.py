"""retarget.progress: frames done and time left on a terminal, silence elsewhere."""

from __future__ import annotations

import io

import pytest

from retarget import progress
from retarget.progress import TerminalProgress, format_duration, format_progress, progress_reporting, wants_progress


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize(
    "seconds, text",
    [
        (0, "0:00"),
        (4.4, "0:04"),
        (59.6, "1:00"),
        (61, "1:01"),
        (3599, "59:59"),
        (3600, "1:00:00"),
        (36_061, "10:01:01"),
        (-3, "0:00"),
    ],
)
def test_format_duration(seconds, text):
    assert format_duration(seconds) == text


def test_format_progress_gives_frames_rate_and_time_left():
    # 1200 frames in 3 s: 400 frames/s, 1551 left -> 3.9 s
    assert format_progress("solving", 1200, 2751, 3.0) == "solving: 1200/2751 frames (44%), 400 frames/s, 0:04 left"
    assert format_progress("solving", 0, 2751, 0.0) == "solving: 0/2751 frames (0%)"
    assert format_progress("solving", 10, 10, 0.5) == "solving: 10/10 frames (100%), 20 frames/s, 0:00 left"


def test_a_terminal_line_is_rewritten_in_place_throttled_and_erased():
    clock = iter([0.0, 0.1, 0.2, 0.6, 0.7]).__next__
    stream = FakeTerminal()
    bar = TerminalProgress(stream, "retarget run", interval_s=0.25, clock=clock)
    bar.update("solving", 0, 100)  # t=0: shown
    bar.update("solving", 10, 100)  # t=0.1: too soon, skipped
    bar.update("solving", 20, 100)  # t=0.2: skipped
    bar.update("solving", 60, 100)  # t=0.6: shown, 100 frames/s
    bar.update("solving", 100, 100)  # t=0.7: the end is always shown
    bar.close()
    parts = stream.getvalue().split("\r")
    assert parts[1].rstrip() == "retarget run: solving: 0/100 frames (0%)"
    assert parts[2] == "retarget run: solving: 60/100 frames (60%), 100 frames/s, 0:00 left"
    assert parts[3].startswith("retarget run: solving: 100/100 frames (100%)")
    assert parts[4] == " " * len(parts[3]) and parts[5] == ""  # erased, cursor back at the start
    assert "\n" not in stream.getvalue()


def test_progress_only_on_a_terminal_and_never_with_json():
    assert wants_progress(FakeTerminal(), json_output=False)
    assert not wants_progress(FakeTerminal(), json_output=True)
    assert not wants_progress(io.StringIO(), json_output=False)


def test_reports_reach_the_reporter_only_inside_the_block():
    seen = []

    class Recorder:
        def update(self, label, done, total):
            seen.append((label, done, total))

    progress.report("x", 1, 2)
    assert not progress.active()
    with progress.reporting(Recorder()):
        assert progress.active()
        assert list(progress.chunks("solving", 1100, 500)) == [(0, 500), (500, 1000), (1000, 1100)]
    progress.report("x", 2, 2)
    assert seen == [("solving", 0, 1100), ("solving", 500, 1100), ("solving", 1000, 1100), ("solving", 1100, 1100)]


def test_progress_reporting_is_silent_off_a_terminal():
    for stream, json_output in ((io.StringIO(), False), (FakeTerminal(), True)):
        with progress_reporting(stream, json_output, "retarget run"):
            assert not progress.active()
            progress.report("solving", 5, 10)
        assert stream.getvalue() == ""
