"""What the readers accept as numbers and files, checked at the file boundary.

The solver and the validation assume sane, finite inputs; a clip that breaks these limits is
refused by its reader with a one-line error naming the file, never deep inside a computation.

Why these values:
- `MAX_ABS_VALUE`: no length of a capture (in metres, centimetres, millimetres or inches) and no
  Euler angle in degrees comes near a billion (1e9 mm is 1000 km; 1e9 degrees are 2.8 million
  turns). Beyond it the squares and sums of forward kinematics and of the solver's distances lose
  every significant digit of a body-sized motion (float64 keeps ~16 digits), and at 1e154 their
  squares overflow.
- `MIN_FRAME_TIME_S` / `MAX_FRAME_TIME_S`: the fastest optical capture systems record at about
  10 kHz; 100 kHz (10 us a frame) is far beyond any of them. A minute per frame is slower than
  any key-framed clip. Outside this range the frame rate is a corrupted header, and the
  nanosecond log times of an MCAP output would collide or overflow.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import numpy as np

#: Largest magnitude of any number read from a clip (file length units or degrees).
MAX_ABS_VALUE = 1e9
#: Shortest and longest time between frames accepted [s].
MIN_FRAME_TIME_S = 1e-5
MAX_FRAME_TIME_S = 60.0
#: The frame rates those frame times allow [1/s].
MAX_FPS = 1.0 / MIN_FRAME_TIME_S
MIN_FPS = 1.0 / MAX_FRAME_TIME_S


def frame_time_problem(frame_time_s: float, text: str | None = None) -> str | None:
    """Why `frame_time_s` [s] (written as `text`) is not a usable time between frames, or None."""
    shown = repr(frame_time_s) if text is None else text
    if not np.isfinite(frame_time_s) or frame_time_s <= 0:
        return f"must be a positive number of seconds, got {shown}"
    if not MIN_FRAME_TIME_S <= frame_time_s <= MAX_FRAME_TIME_S:
        return (
            f"{shown} s is {1.0 / frame_time_s:.6g} fps; expected {MIN_FRAME_TIME_S:g} to "
            f"{MAX_FRAME_TIME_S:g} s per frame ({MIN_FPS:.3g} to {MAX_FPS:g} fps)"
        )
    return None


def fps_problem(fps: float) -> str | None:
    """Why `fps` [1/s] is not a usable frame rate, or None when it is."""
    if not np.isfinite(fps) or fps <= 0:
        return f"must be a positive frame rate, got {fps!r}"
    if not MIN_FPS <= fps <= MAX_FPS:
        return f"{fps:.6g} fps, outside {MIN_FPS:.3g} to {MAX_FPS:g} fps"
    return None


def regular_file_problem(path: str | Path) -> str | None:
    """Why `path` cannot be read as a clip or result file, without opening it (opening a FIFO
    blocks until a writer comes), or None when it is a regular file."""
    try:
        mode = os.stat(path).st_mode
    except OSError as exc:
        return f"cannot read: {exc.strerror or exc}"
    if stat.S_ISREG(mode):
        return None
    kind = (
        "a folder"
        if stat.S_ISDIR(mode)
        else "a FIFO (named pipe)"
        if stat.S_ISFIFO(mode)
        else "a socket"
        if stat.S_ISSOCK(mode)
        else "a device"
        if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
        else "not a regular file"
    )
    return f"{kind}, expected a regular file"
