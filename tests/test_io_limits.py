"""retarget.io.limits: the numbers and files the readers accept."""

from __future__ import annotations

import os
import socket

import pytest

from retarget.io.limits import MAX_FPS, MIN_FPS, fps_problem, frame_time_problem, regular_file_problem


def test_the_frame_rate_range_is_the_inverse_of_the_frame_time_range():
    assert (MIN_FPS, MAX_FPS) == pytest.approx((1 / 60.0, 1e5), rel=1e-15)


@pytest.mark.parametrize("seconds", [1e-5, 1 / 120, 1 / 30, 1.0, 60.0])
def test_usable_frame_times(seconds):
    assert frame_time_problem(seconds) is None
    assert fps_problem(1.0 / seconds) is None


@pytest.mark.parametrize("seconds", [0.0, -0.01, float("nan"), float("inf"), 5e-324, 1e-12, 9.9e-6, 60.01, 1e9])
def test_unusable_frame_times(seconds):
    assert frame_time_problem(seconds) is not None


@pytest.mark.parametrize("fps", [0.0, -1.0, float("nan"), float("inf"), 1e12, 100_001.0, 0.01])
def test_unusable_frame_rates(fps):
    assert fps_problem(fps) is not None


def test_frame_time_messages_quote_the_file_text():
    assert frame_time_problem(1e-12, "1e-12") == (
        "1e-12 s is 1e+12 fps; expected 1e-05 to 60 s per frame (0.0167 to 100000 fps)"
    )
    assert frame_time_problem(0.0, "0") == "must be a positive number of seconds, got 0"


def test_regular_files_pass_and_every_other_kind_is_named(tmp_path):
    plain = tmp_path / "a.bvh"
    plain.write_text("x")
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    sock_path = tmp_path / "sock"
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(sock_path))
    try:
        assert regular_file_problem(plain) is None
        assert regular_file_problem(tmp_path) == "a folder, expected a regular file"
        assert regular_file_problem(fifo) == "a FIFO (named pipe), expected a regular file"
        assert regular_file_problem(sock_path) == "a socket, expected a regular file"
        assert regular_file_problem("/dev/null") == "a device, expected a regular file"
        assert regular_file_problem(tmp_path / "missing") == "cannot read: No such file or directory"
    finally:
        sock.close()
