"""Name splitting: side, words and index of bone names from many rigs (expected by reading them)."""

from __future__ import annotations

import pytest

from retarget.roles.names import common_prefix, split_name


@pytest.mark.parametrize(
    ("name", "side", "words", "index"),
    [
        ("LeftUpLeg", "left", ("up", "leg"), None),
        ("mixamorig:RightForeArm", "right", ("fore", "arm"), None),
        ("thigh.L", "left", ("thigh",), None),
        ("upper_arm.R", "right", ("upper", "arm"), None),
        ("lfemur", "left", ("femur",), None),
        ("rtibia", "right", ("tibia",), None),
        ("LHipJoint", "left", ("hip", "joint"), None),
        ("lhand", "left", ("hand",), None),
        ("rShldr", "right", ("shldr",), None),
        ("lowerback", None, ("lowerback",), None),
        ("lowerneck", None, ("lower", "neck"), None),
        ("spine.001", None, ("spine",), 1),
        ("Spine2", None, ("spine",), 2),
        ("Left_knee", "left", ("knee",), None),
        ("left_hip_pitch_link", "left", ("hip", "pitch", "link"), None),
        ("RightToeBase", "right", ("toe", "base"), None),
        ("root", None, ("root",), None),
        ("UpperLeg_L", "left", ("upper", "leg"), None),
        ("L_Radius", "left", ("radius",), None),
        ("RightInHandIndex", "right", ("in", "hand", "index"), None),
        ("Hips", None, ("hips",), None),
        ("head_end", None, ("head", "end"), None),
    ],
)
def test_split_name(name, side, words, index):
    split = split_name(name)
    assert (split.side, split.words, split.index) == (side, words, index)


def test_unknown_glued_words_stay_whole():
    # "lumbar" starts with l but "umbar" is no word: no side is invented.
    assert split_name("lumbar").side is None
    assert split_name("Xyzzy").words == ("xyzzy",)


def test_common_prefix_ends_at_a_separator():
    assert common_prefix(["Character1_Hips", "Character1_LeftLeg", "Character1_Spine"]) == "Character1_"
    assert common_prefix(["LeftLeg", "LeftArm"]) == ""
    assert common_prefix(["Hips"]) == ""
