"""retarget.roles.words: the parts a joint name suggests (expected from the rigs' documentation)."""

from __future__ import annotations

import pytest

from retarget.roles.words import is_detail, is_helper, is_tip, suggested_parts


@pytest.mark.parametrize(
    "name, parts",
    [
        ("LeftUpLeg", ("hip",)),  # CMU / Mixamo thigh
        ("thigh.L", ("hip",)),  # Rigify
        ("lfemur", ("hip",)),  # ASF
        ("LeftHip", ("pelvis", "hip")),  # CMU 3ds Max / Xsens thigh, elsewhere a pelvis bone
        ("LeftLeg", ("hip", "knee")),  # Mixamo shin, SOMA thigh: both
        ("LeftShin", ("knee",)),  # SOMA
        ("LowerLeg_L", ("knee",)),  # Bandai
        ("rtibia", ("knee",)),
        ("Left_ankle", ("ankle",)),
        ("LeftToeBase", ("toe",)),
        ("LeftShoulder", ("collar", "shoulder")),  # Mixamo clavicle, CMU 3ds Max upper arm
        ("upper_arm.R", ("shoulder",)),
        ("rhumerus", ("shoulder",)),
        ("LeftArm", ("shoulder",)),
        ("LeftForeArm", ("elbow",)),
        ("LeftLowArm", ("elbow",)),
        ("lradius", ("elbow",)),
        ("Left_wrist", ("wrist",)),
        ("lhand", ("wrist",)),
        ("Character1_Spine1", ("spine", "chest")),
        ("upperback", ("chest",)),
        ("lowerneck", ("neck",)),
        ("face", ("head",)),
    ],
)
def test_suggested_parts(name, parts):
    assert suggested_parts(name) == parts


@pytest.mark.parametrize("name", ["LeftHandIndex1", "RightInHandPinky", "LThumb", "LeftEye", "LFingers"])
def test_details_suggest_nothing(name):
    assert suggested_parts(name) == () and is_detail(name)


def test_tips_and_helpers():
    assert is_tip("HeadTop_End") and is_tip("LeftToe_End") and suggested_parts("HeadTop_End") == ()
    assert is_helper("LeftArmTwist") and is_helper("upperarm_roll_l") and not is_helper("LeftArm")
