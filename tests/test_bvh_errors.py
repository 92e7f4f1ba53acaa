"""Malformed BVH: every failure is a BvhParseError naming the file and the line."""

from __future__ import annotations

from pathlib import Path

import pytest

from retarget.errors import BvhParseError
from retarget.io.bvh import load_bvh

GOOD = """HIERARCHY
ROOT Hips
{
  OFFSET 0 90 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 10 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.5
0 90 0 0 0 0 1 2 3
0 91 0 0 0 0 4 5 6
"""


def broken(tmp_path: Path, old: str, new: str) -> Path:
    assert old in GOOD
    path = tmp_path / "broken.bvh"
    path.write_text(GOOD.replace(old, new, 1))
    return path


def parse_error(path: Path) -> BvhParseError:
    with pytest.raises(BvhParseError) as info:
        load_bvh(path, scale=0.01, up="Y")
    err = info.value
    assert err.path == str(path) and str(err).startswith(f"{path}:{err.line}: ")
    return err


def test_the_unbroken_fixture_loads(tmp_path):
    path = tmp_path / "good.bvh"
    path.write_text(GOOD)
    assert load_bvh(path).motion.num_frames == 2


def test_missing_opening_brace(tmp_path):
    err = parse_error(broken(tmp_path, "JOINT Spine\n  {\n", "JOINT Spine\n"))
    assert err.line == 7 and "expected '{' after joint 'Spine', got 'OFFSET'" in err.reason


def test_missing_closing_brace(tmp_path):
    err = parse_error(broken(tmp_path, "  }\n}\nMOTION", "  }\nMOTION"))
    assert err.line == 15 and "missing '}' closing joint 'Hips' (opened at line 3)" in err.reason


def test_values_per_motion_line_differ_from_channel_count(tmp_path):
    err = parse_error(broken(tmp_path, "0 91 0 0 0 0 4 5 6", "0 91 0 0 0 0 4 5"))
    assert err.line == 20 and "expected 9 values per motion line" in err.reason and "got 8" in err.reason


def test_non_numeric_value(tmp_path):
    err = parse_error(broken(tmp_path, "0 91 0 0 0 0 4 5 6", "0 91 0 0 0 0 4 five 6"))
    assert err.line == 20 and "non-numeric motion value 'five'" in err.reason


def test_nan_value(tmp_path):
    err = parse_error(broken(tmp_path, "0 90 0 0 0 0 1 2 3", "0 90 0 0 nan 0 1 2 3"))
    assert err.line == 19 and "not finite" in err.reason


def test_truncated_motion(tmp_path):
    err = parse_error(broken(tmp_path, "0 91 0 0 0 0 4 5 6\n", ""))
    assert err.line == 20 and "truncated motion: 'Frames: 2' but only 1 motion lines" in err.reason


def test_zero_frames(tmp_path):
    err = parse_error(broken(tmp_path, "Frames: 2", "Frames: 0"))
    assert err.line == 17 and "zero frames" in err.reason


@pytest.mark.parametrize("value", ["0", "-0.01"])
def test_frame_time_not_positive(tmp_path, value):
    err = parse_error(broken(tmp_path, "Frame Time: 0.5", f"Frame Time: {value}"))
    assert err.line == 18 and "Frame Time must be a positive number" in err.reason


def test_unknown_channel_lists_the_valid_ones(tmp_path):
    err = parse_error(broken(tmp_path, "CHANNELS 3 Zrotation Xrotation", "CHANNELS 3 Zrotation Wrotation"))
    assert err.line == 9 and "unknown channel 'Wrotation' in joint 'Spine'" in err.reason
    assert "valid: Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation" in err.reason


def test_duplicate_joint_name(tmp_path):
    err = parse_error(broken(tmp_path, "JOINT Spine", "JOINT Hips"))
    assert err.line == 6 and "duplicate joint name 'Hips' (first defined at line 2)" in err.reason


@pytest.mark.parametrize("content", [b"", b"  \r\n\n\t"])
def test_empty_file(tmp_path, content):
    path = tmp_path / "empty.bvh"
    path.write_bytes(content)
    err = parse_error(path)
    assert err.line == 1 and "empty file" in err.reason


def test_binary_file(tmp_path):
    path = tmp_path / "binary.bvh"
    path.write_bytes(bytes(range(256)) * 8)
    err = parse_error(path)
    assert err.line == 1 and "binary data" in err.reason


def test_missing_motion_section(tmp_path):
    err = parse_error(broken(tmp_path, "MOTION\nFrames: 2\nFrame Time: 0.5\n0 90 0 0 0 0 1 2 3\n0 91 0 0 0 0 4 5 6\n", ""))
    assert "missing MOTION section" in err.reason


def test_extra_motion_lines(tmp_path):
    err = parse_error(broken(tmp_path, "Frames: 2", "Frames: 1"))
    assert err.line == 20 and "'Frames: 1' but 2 motion lines follow" in err.reason


def test_bad_offset_number(tmp_path):
    err = parse_error(broken(tmp_path, "OFFSET 0 10 0\n    CHANNELS", "OFFSET 0 ten 0\n    CHANNELS"))
    assert err.line == 8 and "expected a number in the OFFSET of 'Spine', got 'ten'" in err.reason


def test_unreadable_path_names_the_file(tmp_path):
    with pytest.raises(BvhParseError, match="cannot read"):
        load_bvh(tmp_path / "missing.bvh")
