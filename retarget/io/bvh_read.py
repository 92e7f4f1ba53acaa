"""BVH text -> raw hierarchy and channel values, in the file's own units, axes and degrees.

Grammar accepted (tokens separated by any whitespace, so tabs, CRLF, blank lines and a `{` on
the JOINT line all work)::

    HIERARCHY
    ROOT name { OFFSET x y z [rx ry rz] CHANNELS n c1 .. cn  (JOINT name { ... })*  (End Site { OFFSET x y z })? }
    MOTION
    Frames: F
    Frame Time: dt
    F lines of sum(n) numbers

An OFFSET may carry six numbers (SOMA BVH): the translation, then the joint's rest rotation in
degrees, in the order of the joint's rotation channels (XYZ when it has none).

Every error is a `BvhParseError` carrying the file and the 1-based line. Conversion to the
package's conventions happens in `retarget.io.bvh`, not here.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn

import numpy as np

from ..errors import BvhParseError
from .limits import MAX_ABS_VALUE, frame_time_problem, regular_file_problem

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
VALID_CHANNELS = POSITION_CHANNELS + ROTATION_CHANNELS
_CHANNEL_BY_LOWER = {c.lower(): c for c in VALID_CHANNELS}
_UTF8_BOM = b"\xef\xbb\xbf"


@dataclass(frozen=True)
class RawBvh:
    """A BVH file as written: file units, file axes, degrees.

    names: (J,) joint names, End Sites named ``<parent>_end``.
    parents: (J,) parent index, -1 for the root, depth-first file order.
    offsets: (J, 3) OFFSET of each joint in its parent's frame [file units].
    end_site: (J,) True for End Sites.
    channels: per joint, the channel names in file order (empty for End Sites).
    values: (F, C) MOTION block, columns in channel order [file units, degrees].
    frame_time_s: seconds per frame, > 0.
    rest_rotations: (J, 3) rest rotation of each joint from six-number OFFSETs [degrees], in the
        joint's rotation channel order; None when every OFFSET has three numbers.
    """

    names: tuple[str, ...]
    parents: tuple[int, ...]
    offsets: np.ndarray
    end_site: tuple[bool, ...]
    channels: tuple[tuple[str, ...], ...]
    values: np.ndarray
    frame_time_s: float
    rest_rotations: np.ndarray | None = None

    def column_starts(self) -> list[int]:
        """Index of each joint's first column in `values`."""
        starts, at = [], 0
        for chans in self.channels:
            starts.append(at)
            at += len(chans)
        return starts


class _Tokens:
    """Whitespace-separated tokens of the hierarchy, each with its line number."""

    def __init__(self, path: str, lines: list[str], first_line: int):
        self.path = path
        self.items: list[tuple[str, int]] = []
        for number, line in enumerate(lines, start=first_line):
            self.items.extend((tok, number) for tok in line.split())
        self.pos = 0
        self.last_line = first_line + max(len(lines) - 1, 0)

    def error(self, message: str, line: int | None = None) -> BvhParseError:
        return BvhParseError(self.path, message, self.last_line if line is None else line)

    def peek(self) -> tuple[str, int] | None:
        return self.items[self.pos] if self.pos < len(self.items) else None

    def next(self, what: str) -> tuple[str, int]:
        item = self.peek()
        if item is None:
            raise self.error(f"unexpected end of HIERARCHY, expected {what}")
        self.pos += 1
        return item

    def expect(self, keyword: str, context: str) -> int:
        tok, line = self.next(f"{keyword!r} {context}")
        if tok != keyword:
            raise self.error(f"expected {keyword!r} {context}, got {tok!r}", line)
        return line

    def number(self, context: str) -> float:
        tok, line = self.next(f"a number {context}")
        try:
            value = float(tok)
        except ValueError:
            raise self.error(f"expected a number {context}, got {tok!r}", line) from None
        if not np.isfinite(value):
            raise self.error(f"expected a finite number {context}, got {tok!r}", line)
        if abs(value) > MAX_ABS_VALUE:
            raise self.error(f"{tok} {context} is beyond +-{MAX_ABS_VALUE:g} (not a capture's length)", line)
        return value


class _Hierarchy:
    """Parser of the HIERARCHY filling flat joint lists (depth-first file order)."""

    def __init__(self, tokens: _Tokens):
        self.tok = tokens
        self.names: list[str] = []
        self.parents: list[int] = []
        self.offsets: list[tuple[float, float, float]] = []
        self.end_site: list[bool] = []
        self.channels: list[tuple[str, ...]] = []
        self.first_line: dict[str, int] = {}
        self.rest_rotations: dict[int, tuple[float, float, float]] = {}

    def parse(self) -> None:
        self.tok.expect("HIERARCHY", "at the start of the file")
        self.tok.expect("ROOT", "after HIERARCHY")
        self._joint(parent=-1)
        item = self.tok.peek()
        if item is None:
            raise self.tok.error("missing MOTION section after the hierarchy")
        if item[0] != "MOTION":
            word = "a second ROOT (only one skeleton per file is supported)" if item[0] == "ROOT" else repr(item[0])
            raise self.tok.error(f"expected MOTION after the closing '}}' of the root, got {word}", item[1])

    def _add(self, name: str, line: int, parent: int, end_site: bool) -> int:
        if name in self.first_line:
            raise self.tok.error(f"duplicate joint name {name!r} (first defined at line {self.first_line[name]})", line)
        self.first_line[name] = line
        self.names.append(name)
        self.parents.append(parent)
        self.offsets.append((0.0, 0.0, 0.0))
        self.end_site.append(end_site)
        self.channels.append(())
        return len(self.names) - 1

    def _offset(self, index: int, name: str) -> None:
        self.tok.expect("OFFSET", f"in {name!r}")
        self.offsets[index] = self._three(f"in the OFFSET of {name!r}")
        item = self.tok.peek()
        if item is not None and _is_number(item[0]):
            self.rest_rotations[index] = self._three(f"in the OFFSET rotation of {name!r}")

    def _three(self, where: str) -> tuple[float, float, float]:
        x, y, z = (self.tok.number(where) for _ in range(3))
        return x, y, z

    def _joint(self, parent: int) -> None:
        """The joint whose name comes next and everything inside it, with an explicit stack of
        open joints (no recursion: a chain thousands of joints deep is still read)."""
        open_joints = [self._open_joint(parent)]  # (index, name, line of its '{')
        while open_joints:
            index, name, open_line = open_joints[-1]
            tok, at = self.tok.next(f"'}}' closing joint {name!r} (opened at line {open_line})")
            if tok == "}":
                open_joints.pop()
            elif tok == "JOINT":
                open_joints.append(self._open_joint(index))
            elif tok == "End":
                self._end_site(index, at)
            elif tok == "MOTION":
                raise self.tok.error(f"missing '}}' closing joint {name!r} (opened at line {open_line})", at)
            else:
                raise self.tok.error(f"expected JOINT, End Site or '}}' in joint {name!r}, got {tok!r}", at)

    def _open_joint(self, parent: int) -> tuple[int, str, int]:
        """Read `name { OFFSET .. CHANNELS ..` of a joint; returns (index, name, line of '{')."""
        name, line = self.tok.next("a joint name")
        if name in ("{", "}"):
            raise self.tok.error(f"expected a joint name, got {name!r}", line)
        index = self._add(name, line, parent, end_site=False)
        open_line = self.tok.expect("{", f"after joint {name!r}")
        self._offset(index, name)
        self.channels[index] = self._channels(name)
        return index, name, open_line

    def _channels(self, name: str) -> tuple[str, ...]:
        self.tok.expect("CHANNELS", f"after the OFFSET of {name!r}")
        count_tok, line = self.tok.next(f"the channel count of {name!r}")
        if not _is_whole_number(count_tok) or int(count_tok) > 6:
            raise self.tok.error(f"expected a channel count 0..6 for {name!r}, got {count_tok!r}", line)
        chans = []
        for _ in range(int(count_tok)):
            tok, at = self.tok.next(f"a channel name of {name!r}")
            canonical = _CHANNEL_BY_LOWER.get(tok.lower())
            if canonical is None:
                raise self.tok.error(
                    f"unknown channel {tok!r} in joint {name!r} (declared {count_tok} channels); "
                    f"valid: {', '.join(VALID_CHANNELS)}",
                    at,
                )
            if canonical in chans:
                raise self.tok.error(f"channel {canonical} repeated in joint {name!r}", at)
            chans.append(canonical)
        return tuple(chans)

    def _end_site(self, parent: int, line: int) -> None:
        self.tok.expect("Site", "after 'End'")
        base = f"{self.names[parent]}_end"
        name, suffix = base, 2
        while name in self.first_line:
            name, suffix = f"{base}{suffix}", suffix + 1
        index = self._add(name, line, parent, end_site=True)
        open_line = self.tok.expect("{", "after End Site")
        self._offset(index, f"End Site of {self.names[parent]}")
        tok, at = self.tok.next(f"'}}' closing the End Site opened at line {open_line}")
        if tok != "}":
            raise self.tok.error(f"expected '}}' closing the End Site opened at line {open_line}, got {tok!r}", at)


def _is_whole_number(text: str) -> bool:
    """ASCII digits only: `str.isdigit` also accepts '³' and '²', which `int` then refuses."""
    return text.isascii() and text.isdigit()


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _decode(path: str, data: bytes) -> str:
    if data.startswith(_UTF8_BOM):
        data = data[len(_UTF8_BOM) :]  # Windows editors write it; it is not part of the text
    if not data.strip():
        raise BvhParseError(path, "empty file (expected a BVH HIERARCHY)", 1)
    head = data[:4096]
    control = sum(b < 32 and b not in b"\t\n\r\f\v" for b in head)
    if b"\x00" in data or control > len(head) // 100:  # no text holds a NUL byte
        raise BvhParseError(path, "binary data, not a BVH text file", 1)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        # Joint names in old exporters' files are sometimes Latin-1; every byte decodes.
        return data.decode("latin-1")


def _header_value(path: str, line: str, number: int, label: str) -> str:
    head, _, value = line.partition(":")
    if " ".join(head.split()).lower() != label.lower() or not value.strip():
        raise BvhParseError(path, f"expected '{label}: <number>', got {line.strip()!r}", number)
    return value.strip()


def _motion_header(path: str, lines: list[str], start: int) -> tuple[int, float, int]:
    """Parse 'Frames:' and 'Frame Time:' after MOTION; returns (frames, frame_time, next index)."""
    found: list[tuple[str, int]] = []
    index = start
    while len(found) < 2 and index < len(lines):
        if lines[index].strip():
            found.append((lines[index], index + 1))
        index += 1
    if len(found) < 2:
        raise BvhParseError(path, "truncated MOTION header: expected 'Frames:' and 'Frame Time:'", len(lines))
    (frames_line, frames_no), (time_line, time_no) = found
    frames_text = _header_value(path, frames_line, frames_no, "Frames")
    if not _is_whole_number(frames_text):
        raise BvhParseError(path, f"expected a whole number of frames, got {frames_text!r}", frames_no)
    frames = int(frames_text)
    if frames == 0:
        raise BvhParseError(path, "zero frames: a BVH clip needs at least one frame", frames_no)
    time_text = _header_value(path, time_line, time_no, "Frame Time")
    try:
        frame_time = float(time_text)
    except ValueError:
        raise BvhParseError(path, f"expected a number for Frame Time, got {time_text!r}", time_no) from None
    problem = frame_time_problem(frame_time, time_text)
    if problem is not None:
        raise BvhParseError(path, f"Frame Time {problem}", time_no)
    return frames, frame_time, index


def _motion_values(path: str, lines: list[str], start: int, frames: int, width: int) -> np.ndarray:
    """The MOTION rows as one (frames, width) array; the slow per-line checks run only on error."""
    rows = [(i + 1, line) for i, line in enumerate(lines[start:], start=start) if line.strip()]
    counts = [len(line.split()) for _, line in rows]
    for (number, _), count in zip(rows, counts):
        if count != width:
            raise BvhParseError(path, f"expected {width} values per motion line (sum of CHANNELS), got {count}", number)
    if len(rows) < frames:
        where = rows[-1][0] + 1 if rows else len(lines) + 1
        raise BvhParseError(path, f"truncated motion: 'Frames: {frames}' but only {len(rows)} motion lines", where)
    if len(rows) > frames:
        raise BvhParseError(path, f"'Frames: {frames}' but {len(rows)} motion lines follow", rows[frames][0])
    text = " ".join(line for _, line in rows)
    try:
        values = np.array(text.split(), dtype=float)
        readable = True
    except ValueError:
        readable = False
    if not readable or not np.all(np.abs(values) <= MAX_ABS_VALUE):  # also False for NaN
        _raise_bad_value(path, rows)
    return values.reshape(frames, width)


def _raise_bad_value(path: str, rows: list[tuple[int, str]]) -> NoReturn:
    for number, line in rows:
        for tok in line.split():
            try:
                ok = np.isfinite(float(tok))
            except ValueError:
                raise BvhParseError(path, f"non-numeric motion value {tok!r}", number) from None
            if not ok:
                raise BvhParseError(path, f"motion value {tok!r} is not finite (NaN or infinite)", number)
            if abs(float(tok)) > MAX_ABS_VALUE:
                raise BvhParseError(
                    path,
                    f"motion value {tok} is beyond +-{MAX_ABS_VALUE:g} "
                    "(no capture's length or angle in degrees comes near it)",
                    number,
                )
    raise AssertionError("unreachable: a bad value was detected but not located")


def parse_bvh_text(path: str, text: str) -> RawBvh:
    """Parse BVH `text` (read from `path`, used in messages)."""
    lines = text.splitlines()
    motion_at = next((i for i, line in enumerate(lines) if line.strip() == "MOTION"), len(lines))
    tokens = _Tokens(path, lines[: motion_at + 1], first_line=1)
    hierarchy = _Hierarchy(tokens)
    hierarchy.parse()
    frames, frame_time, first_row = _motion_header(path, lines, motion_at + 1)
    width = sum(len(c) for c in hierarchy.channels)
    if width == 0:
        raise BvhParseError(path, "the hierarchy declares no channels, so there is no motion to read", motion_at + 1)
    values = _motion_values(path, lines, first_row, frames, width)
    return RawBvh(
        names=tuple(hierarchy.names),
        parents=tuple(hierarchy.parents),
        offsets=np.array(hierarchy.offsets, dtype=float).reshape(-1, 3),
        end_site=tuple(hierarchy.end_site),
        channels=tuple(hierarchy.channels),
        values=values,
        frame_time_s=frame_time,
        rest_rotations=_rest_rotations(hierarchy),
    )


def _rest_rotations(hierarchy: _Hierarchy) -> np.ndarray | None:
    if not hierarchy.rest_rotations:
        return None
    rest = np.zeros((len(hierarchy.names), 3))
    for index, angles in hierarchy.rest_rotations.items():
        rest[index] = angles
    return rest


def read_bvh_raw(path: str | Path) -> RawBvh:
    """Read and parse a BVH file without any unit or axis conversion."""
    path = str(path)
    problem = regular_file_problem(path)
    if problem is not None:
        raise BvhParseError(path, problem)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise BvhParseError(path, f"cannot read: {exc.strerror or exc}") from None
    return parse_bvh_text(path, _decode(path, data))
