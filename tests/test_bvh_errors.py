"""Malformed BVH: every failure is a BvhParseError naming the file and the line."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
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
    err = parse_error(
        broken(tmp_path, "MOTION\nFrames: 2\nFrame Time: 0.5\n0 90 0 0 0 0 1 2 3\n0 91 0 0 0 0 4 5 6\n", "")
    )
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


# --- the fuzz's findings (see also tests/test_fuzz_inputs.py) ----------------------------------


@pytest.mark.parametrize("digit", ["³", "²", "٣", "６"])
def test_a_non_ascii_channel_count_is_refused(tmp_path, digit):
    # str.isdigit() is True for all of these; int() refuses or misreads them.
    err = parse_error(broken(tmp_path, "CHANNELS 3", f"CHANNELS {digit}"))
    assert err.line == 9 and f"expected a channel count 0..6 for 'Spine', got '{digit}'" in err.reason


@pytest.mark.parametrize("digit", ["²", "٢"])
def test_a_non_ascii_frame_count_is_refused(tmp_path, digit):
    err = parse_error(broken(tmp_path, "Frames: 2", f"Frames: {digit}"))
    assert err.line == 17 and f"expected a whole number of frames, got '{digit}'" in err.reason


def test_a_2000_deep_chain_parses_without_recursion(tmp_path):
    depth = 2000
    body = "".join(f"JOINT j{i} {{ OFFSET 0 1 0 CHANNELS 1 Zrotation\n" for i in range(depth))
    text = (
        f"HIERARCHY\nROOT r {{ OFFSET 0 0 0 CHANNELS 3 Xposition Yposition Zposition\n{body}"
        + "}\n" * (depth + 1)
        + "MOTION\nFrames: 1\nFrame Time: 0.01\n"
        + "0 " * (3 + depth)
        + "\n"
    )
    path = tmp_path / "deep.bvh"
    path.write_text(text)
    clip = load_bvh(path, scale=0.01, up="Y")
    assert clip.skeleton.num_joints == depth + 1
    assert clip.skeleton.parents[-1] == depth - 1  # a chain: each joint's parent is the one before
    # 2000 links of 1 cm straight up (Y-up -> Z): the tip's offset chain is 20 m long
    assert np.sum(clip.skeleton.offsets[:, 2]) == pytest.approx(depth * 0.01, abs=1e-9)


def test_a_2000_deep_chain_left_open_names_the_innermost_joint(tmp_path):
    depth = 2000
    body = "".join(f"JOINT j{i} {{ OFFSET 0 1 0 CHANNELS 1 Zrotation\n" for i in range(depth))
    path = tmp_path / "open.bvh"
    path.write_text(f"HIERARCHY\nROOT r {{ OFFSET 0 0 0 CHANNELS 1 Zrotation\n{body}MOTION\n")
    err = parse_error(path)
    assert (
        err.line == depth + 3
        and f"missing '}}' closing joint 'j{depth - 1}' (opened at line {depth + 2})" in err.reason
    )


@pytest.mark.parametrize("value", ["1e308", "-1e10", "1e300"])
def test_an_absurd_motion_value_is_refused_naming_the_line(tmp_path, value):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy overflow warning on the way
        err = parse_error(broken(tmp_path, "0 91 0 0 0 0 4 5 6", f"0 91 0 0 {value} 0 4 5 6"))
    assert err.line == 20 and f"motion value {value} is beyond +-1e+09" in err.reason


def test_an_absurd_offset_is_refused(tmp_path):
    err = parse_error(broken(tmp_path, "OFFSET 0 10 0\n    CHANNELS", "OFFSET 0 1e300 0\n    CHANNELS"))
    assert err.line == 8 and "1e300 in the OFFSET of 'Spine' is beyond +-1e+09" in err.reason


def test_the_largest_accepted_value_loads(tmp_path):
    # 1e9 file units (1000 km in mm) is the documented limit, accepted as is.
    path = broken(tmp_path, "0 91 0 0 0 0 4 5 6", "0 1e9 0 0 0 0 4 5 6")
    assert load_bvh(path, scale=0.001, up="Y").motion.root_translation[1, 2] == pytest.approx(1e6)


@pytest.mark.parametrize(
    "text, fps", [("1e-12", "1e+12"), ("5e-324", "inf"), ("1e-6", "1e+06"), ("3600", "0.000277778")]
)
def test_an_absurd_frame_time_is_refused(tmp_path, text, fps):
    err = parse_error(broken(tmp_path, "Frame Time: 0.5", f"Frame Time: {text}"))
    assert err.line == 18
    assert err.reason == (f"Frame Time {text} s is {fps} fps; expected 1e-05 to 60 s per frame (0.0167 to 100000 fps)")


def test_frame_times_at_the_limits_load(tmp_path):
    for text, fps in (("0.00001", 1e5), ("60", 1 / 60)):
        clip = load_bvh(broken(tmp_path, "Frame Time: 0.5", f"Frame Time: {text}"), scale=0.01, up="Y")
        assert clip.motion.fps == pytest.approx(fps, rel=1e-12)


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    plain, bom = tmp_path / "plain.bvh", tmp_path / "bom.bvh"
    plain.write_text(GOOD)
    bom.write_bytes(b"\xef\xbb\xbf" + GOOD.encode())
    a, b = load_bvh(plain, scale=0.01, up="Y"), load_bvh(bom, scale=0.01, up="Y")
    assert a.skeleton.names == b.skeleton.names == ("Hips", "Spine", "Spine_end")
    np.testing.assert_array_equal(a.motion.local_rotations, b.motion.local_rotations)


def test_a_nul_byte_anywhere_is_binary_data(tmp_path):
    path = tmp_path / "nul.bvh"
    # past the first 4 kB, where only the start used to be looked at
    path.write_bytes(b"\n" * 5000 + GOOD.encode().replace(b"Spine", b"Spi\x00ne"))
    err = parse_error(path)
    assert err.line == 1 and err.reason == "binary data, not a BVH text file"


def test_a_fifo_is_refused_without_opening_it(tmp_path):
    fifo = tmp_path / "pipe.bvh"
    os.mkfifo(fifo)
    with pytest.raises(BvhParseError) as info:  # opening it would block until a writer comes
        load_bvh(fifo)
    assert str(info.value) == f"{fifo}: a FIFO (named pipe), expected a regular file"


def test_a_folder_is_refused(tmp_path):
    with pytest.raises(BvhParseError, match="a folder, expected a regular file"):
        load_bvh(tmp_path)
