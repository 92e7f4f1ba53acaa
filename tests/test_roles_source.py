"""retarget.roles.source: roles of any humanoid skeleton from its tree, first pose and names.

The expected role tables of the real clips were written by reading each file's HIERARCHY (which
joint the legs, the arms and the head chain hang from, which joint starts the thigh, the upper
arm ...), not by running the code.
"""

from __future__ import annotations

import numpy as np
import pytest

from retarget.errors import JointMapError
from retarget.io import load_clip
from retarget.jointmap import resolve_source_map
from retarget.roles.source import InferenceError, infer_roles


def _limbs(hip, knee, ankle, toe, collar, shoulder, elbow, wrist, left="Left", right="Right"):
    """Both sides of a table whose names differ only by a side word (`{}` marks where it goes)."""
    table = {}
    for side, word in (("left", left), ("right", right)):
        for part, pattern in (
            ("hip", hip),
            ("knee", knee),
            ("ankle", ankle),
            ("toe", toe),
            ("collar", collar),
            ("shoulder", shoulder),
            ("elbow", elbow),
            ("wrist", wrist),
        ):
            if pattern is not None:
                table[f"{side}_{part}"] = pattern.format(word)
    return table


def _centre(pelvis, spine, chest, neck, head):
    return {
        k: v
        for k, v in (("pelvis", pelvis), ("spine", spine), ("chest", chest), ("neck", neck), ("head", head))
        if v is not None
    }


CMU = {
    **_centre("Hips", "LowerBack", "Spine1", "Neck", "Head"),
    **_limbs("{}UpLeg", "{}Leg", "{}Foot", "{}ToeBase", "{}Shoulder", "{}Arm", "{}ForeArm", "{}Hand"),
}
MIXAMO_LIKE = {
    **_centre("Hips", "Spine", "Spine2", "Neck", "Head"),
    **_limbs("{}UpLeg", "{}Leg", "{}Foot", "{}ToeBase", "{}Shoulder", "{}Arm", "{}ForeArm", "{}Hand"),
}
VICON_LIKE = {
    **_centre("Hips", "Spine", "Spine3", "Neck", "Head"),
    **_limbs("{}UpLeg", "{}Leg", "{}Foot", "{}ToeBase", "{}Shoulder", "{}Arm", "{}ForeArm", "{}Hand"),
}

EXPECTED = {
    # pelvis -> lfemur.. / lowerback -> upperback -> (lclavicle, rclavicle, LowerNeck -> Neck); no head joint
    "asf_lower_noendsite_cartwheel_zup.bvh": {
        **_centre("pelvis", "lowerback", "upperback", "LowerNeck", "Neck"),
        **_limbs(
            "{}femur",
            "{}tibia",
            "{}foot",
            "{}toes",
            "{}clavicle",
            "{}humerus",
            "{}radius",
            "{}hand",
            left="l",
            right="r",
        ),
    },
    # joint_Root above Hips; Hips -> Spine -> Chest -> (Neck, Shoulder_L, Shoulder_R)
    "bandai_walk_6ch.bvh": {
        **_centre("Hips", "Spine", "Chest", "Neck", "Head"),
        **_limbs(
            "UpperLeg_{}",
            "LowerLeg_{}",
            "Foot_{}",
            "Toes_{}",
            "Shoulder_{}",
            "UpperArm_{}",
            "LowerArm_{}",
            "Hand_{}",
            left="L",
            right="R",
        ),
    },
    # Hips -> Chest -> (Neck, LeftCollar, RightCollar); no spine joint, no toes
    "biovision_2frames.bvh": {
        **_centre("Hips", None, "Chest", "Neck", "Head"),
        **_limbs("{}UpLeg", "{}LowLeg", "{}Foot", None, "{}Collar", "{}UpArm", "{}LowArm", "{}Hand"),
    },
    "cmu_01_01_walk.bvh": CMU,
    "cmu_pfnn_metres_crlf.bvh": CMU,
    "cmu_rest_1frame.bvh": CMU,
    # CMU 3ds Max release: LeftHip is the thigh, LeftShoulder the upper arm, LeftCollar the clavicle
    "cmu_asf_names_units_jumpingjacks.bvh": {
        **_centre("Hips", "lowerback", "Chest2", "lowerneck", "Head"),
        **_limbs("{}Hip", "{}Knee", "{}Ankle", "{}Toe", "{}Collar", "{}Shoulder", "{}Elbow", "{}Wrist"),
    },
    # video2bvh: Spine1 -> (LeftShoulder, Neck -> Neck1 -> End Site, RightShoulder); no toes, no head
    "cmu_like_video_zup_mm_cxk.bvh": {
        **_centre("Hips", "LowerBack", "Spine1", "Neck", "Neck1"),
        **_limbs("{}UpLeg", "{}Leg", "{}Foot", None, "{}Shoulder", "{}Arm", "{}ForeArm", "{}Hand"),
    },
    # HumanIK with mesh leaf bones (L_Radius, L_Humerus, Pelvis ...) beside the real ones
    "hik_character1_kick_mass.bvh": {
        **_centre("Character1_Hips", "Character1_Spine", "Character1_Spine1", "Character1_Neck", "Character1_Head"),
        **_limbs(
            "Character1_{}UpLeg",
            "Character1_{}Leg",
            "Character1_{}Foot",
            "Character1_{}ToeBase",
            "Character1_{}Shoulder",
            "Character1_{}Arm",
            "Character1_{}ForeArm",
            "Character1_{}Hand",
        ),
    },
    "lafan_names_metres_momask_template.bvh": {
        **_centre("Hips", "Spine", "Spine2", "Neck", "Head"),
        **_limbs("{}UpLeg", "{}Leg", "{}Foot", "{}Toe", "{}Shoulder", "{}Arm", "{}ForeArm", "{}Hand"),
    },
    "mixamo_free_lf.bvh": {role: "mixamorig:" + joint for role, joint in MIXAMO_LIKE.items()},
    "mixamo_free_crlf.bvh": {role: "mixamorig:" + joint for role, joint in MIXAMO_LIKE.items()},
    "mixamo_noprefix_flyingkick.bvh": MIXAMO_LIKE,
    # legs first; Spine..Spine3 -> (Neck, RightShoulder, LeftShoulder); feet without toe joints
    "perception_neuron_axis_first1400f.bvh": {
        **_centre("Hips", "Spine", "Spine3", "Neck", "Head"),
        **_limbs("{}UpLeg", "{}Leg", "{}Foot", None, "{}Shoulder", "{}Arm", "{}ForeArm", "{}Hand"),
    },
    "rokoko_video_dance_jesse.bvh": MIXAMO_LIKE,
    # root above pelvis; pelvis -> thorax -> (rclavicle, lclavicle, head); no spine, no neck
    "root_above_pelvis_walkcircle_sst.bvh": {
        **_centre("pelvis", None, "thorax", None, "head"),
        **_limbs(
            "{}femur",
            "{}tibia",
            "{}foot",
            "{}toes",
            "{}clavicle",
            "{}humerus",
            "{}radius",
            "{}hand",
            left="l",
            right="r",
        ),
    },
    # SMPL: Left_foot is the toe joint (after the ankle), Left_palm follows the wrist
    "smpl_smpl2bvh_names_momask.bvh": {
        **_centre("Pelvis", "Spine1", "Spine3", "Neck", "Head"),
        **_limbs("{}_hip", "{}_knee", "{}_ankle", "{}_foot", "{}_collar", "{}_shoulder", "{}_elbow", "{}_wrist"),
    },
    # Vicon Blade: Neck -> Neck1 -> Head; RightFoot -> RightForeFoot -> RightToeBase
    "trinity_tcd_vicon_talking.bvh": VICON_LIKE,
    "vicon_handend_child_jump_zup.bvh": VICON_LIKE,
    # Xsens MVN: Hips -> Chest..Chest4 -> (Neck, RightCollar, LeftCollar); LeftHip is the thigh
    "xsens_100style_deg0to360_camdm.bvh": {
        **_centre("Hips", "Chest", "Chest4", "Neck", "Head"),
        **_limbs("{}Hip", "{}Knee", "{}Ankle", "{}Toe", "{}Collar", "{}Shoulder", "{}Elbow", "{}Wrist"),
    },
}
EXPECTED["hik_character1_squat_mass.bvh"] = EXPECTED["hik_character1_kick_mass.bvh"]
NOT_HUMANOID = ("tiny_2joint_crlf.bvh", "chain_no_endsite.bvh")


def test_every_shared_clip_is_covered(shared_dir):
    on_disk = {p.name for p in (shared_dir / "mocap" / "bvh").glob("*.bvh")}
    assert on_disk == set(EXPECTED) | set(NOT_HUMANOID)


@pytest.mark.parametrize("clip", sorted(EXPECTED))
def test_real_clip_full_role_table(shared_dir, clip):
    motion = load_clip(shared_dir / "mocap" / "bvh" / clip).motion
    found = resolve_source_map(motion)
    assert dict(found.roles) == EXPECTED[clip]
    assert found.warnings == ()


@pytest.mark.parametrize("clip", NOT_HUMANOID)
def test_non_humanoid_clip_is_refused_with_the_joint_names(shared_dir, clip):
    motion = load_clip(shared_dir / "mocap" / "bvh" / clip).motion
    with pytest.raises(JointMapError, match="cannot infer the roles") as info:
        resolve_source_map(motion)
    assert "retarget map" in str(info.value) and "\n" not in str(info.value)
    assert info.value.found == list(motion.skeleton.names)


# ------------------------------------------------------------------------- synthetic skeletons
# A 1.7 m body facing +X, Z-up, so its left is +Y. Offsets [m] from the parent joint.
BODY = [  # (role or None, parent role/key, offset)
    ("root", None, (0.0, 0.0, 0.0)),
    ("pelvis", "root", (0.0, 0.0, 0.95)),
    ("spine", "pelvis", (0.0, 0.0, 0.12)),
    ("chest", "spine", (0.0, 0.0, 0.25)),
    ("neck", "chest", (0.0, 0.0, 0.2)),
    ("head", "neck", (0.0, 0.0, 0.1)),
    ("head_top", "head", (0.0, 0.0, 0.2)),
]
for _side, _y in (("left", 1.0), ("right", -1.0)):
    BODY += [
        (f"{_side}_hip", "pelvis", (0.0, 0.1 * _y, -0.05)),
        (f"{_side}_knee", f"{_side}_hip", (0.0, 0.0, -0.42)),
        (f"{_side}_ankle", f"{_side}_knee", (0.0, 0.0, -0.41)),
        (f"{_side}_toe", f"{_side}_ankle", (0.13, 0.0, -0.07)),
        (f"{_side}_toe_tip", f"{_side}_toe", (0.05, 0.0, 0.0)),
        (f"{_side}_collar", "chest", (0.0, 0.03 * _y, 0.15)),
        (f"{_side}_shoulder", f"{_side}_collar", (0.0, 0.16 * _y, 0.0)),
        (f"{_side}_elbow", f"{_side}_shoulder", (0.0, 0.28 * _y, 0.0)),
        (f"{_side}_wrist", f"{_side}_elbow", (0.0, 0.25 * _y, 0.0)),
        (f"{_side}_finger", f"{_side}_wrist", (0.0, 0.08 * _y, 0.0)),
        (f"{_side}_finger_tip", f"{_side}_finger", (0.0, 0.04 * _y, 0.0)),
        (f"{_side}_thumb", f"{_side}_wrist", (0.03, 0.03 * _y, 0.0)),
        (f"{_side}_thumb_tip", f"{_side}_thumb", (0.03, 0.0, 0.0)),
    ]
TIPS = {
    "head_top",
    "left_toe_tip",
    "right_toe_tip",
    "left_finger_tip",
    "right_finger_tip",
    "left_thumb_tip",
    "right_thumb_tip",
}


def synthetic(names: dict[str, str], drop=(), yaw_deg: float = 0.0, body=None):
    """(names, parents, positions, end_site, key of each joint) of BODY without the keys in `drop`.

    A dropped joint takes its subtree with it; a chain that loses its last joint ends in an End
    Site at the dropped joint's place (so a body without hands has forearm End Sites).
    """
    body = BODY if body is None else body
    keys, parents, offsets, end_site = [], [], [], []
    for key, parent, offset in body:
        if key in drop or (parent is not None and parent not in keys):
            continue
        keys.append(key)
        parents.append(-1 if parent is None else keys.index(parent))
        offsets.append(offset)
        end_site.append(key in TIPS)
    for key, parent, offset in body:  # End Sites where a chain was cut
        if key in drop and parent in keys and not any(parents[k] == keys.index(parent) for k in range(len(keys))):
            keys.append(f"{parent}_cut")
            parents.append(keys.index(parent))
            offsets.append(offset)
            end_site.append(True)
    turn = np.radians(yaw_deg)
    yaw = np.array([[np.cos(turn), -np.sin(turn), 0], [np.sin(turn), np.cos(turn), 0], [0, 0, 1]])
    positions = np.zeros((len(keys), 3))
    for k in range(1, len(keys)):
        positions[k] = positions[parents[k]] + yaw @ np.array(offsets[k])
    return [names.get(k, k) for k in keys], parents, positions, end_site, keys


def random_names(seed: int) -> dict[str, str]:
    rng = np.random.default_rng(seed)
    return {key: "j" + "".join(rng.choice(list("qwxzvbk"), 6)) + str(i) for i, (key, _, _) in enumerate(BODY)}


def truth(keys, names) -> dict[str, str]:
    from retarget.jointmap import ROLES

    return {key: name for key, name in zip(keys, names) if key in ROLES}


@pytest.mark.parametrize("seed", range(5))
def test_random_names_tree_and_pose_decide(seed):
    rng = np.random.default_rng(100 + seed)
    names, parents, positions, end_site, keys = synthetic(random_names(seed), yaw_deg=float(rng.uniform(-180, 180)))
    found = infer_roles(names, parents, positions, end_site)
    assert found.roles == truth(keys, names)
    assert found.warnings == () and found.unsure == ()


def test_plain_names_agree_and_say_so():
    names, parents, positions, end_site, keys = synthetic({})
    found = infer_roles(names, parents, positions, end_site)
    assert found.roles == truth(keys, names)
    assert "name agrees" in found.guesses["left_elbow"].evidence


def test_mirrored_names_the_pose_wins_with_a_warning():
    swap = {key: key.replace("left", "R_").replace("right", "L_") for key, _, _ in BODY}
    names, parents, positions, end_site, keys = synthetic(swap)
    found = infer_roles(names, parents, positions, end_site)
    assert found.roles["left_hip"] == "R__hip" and found.roles["left_wrist"] == "R__wrist"
    assert found.roles["right_shoulder"] == "L__shoulder"
    assert len(found.warnings) == 2 and all("the pose wins" in w for w in found.warnings)


def test_missing_hands_the_forearm_end_site_is_the_wrist():
    drop = {f"{s}_{p}" for s in ("left", "right") for p in ("wrist", "finger", "finger_tip", "thumb", "thumb_tip")}
    names, parents, positions, end_site, keys = synthetic(random_names(7), drop=drop)
    found = infer_roles(names, parents, positions, end_site)
    elbow = names[keys.index("left_elbow")]
    assert found.roles["left_wrist"] == names[keys.index("left_elbow_cut")]
    assert end_site[names.index(found.roles["left_wrist"])] and found.roles["left_elbow"] == elbow
    assert found.roles["left_shoulder"] == names[keys.index("left_shoulder")]


def test_missing_toes_no_toe_role_and_sides_still_from_the_feet():
    drop = {"left_toe_tip", "right_toe_tip"}  # the toe joints become foot End Sites
    names, parents, positions, end_site, keys = synthetic(random_names(8), drop=drop | {"left_toe", "right_toe"})
    found = infer_roles(names, parents, positions, end_site)
    assert "left_toe" not in found.roles and "right_toe" not in found.roles
    assert found.roles["left_hip"] == names[keys.index("left_hip")]
    assert found.roles["left_ankle"] == names[keys.index("left_ankle")]
    assert found.unsure == ()


def test_no_feet_and_no_side_names_is_unsure_with_a_warning():
    drop = {f"{s}_{p}" for s in ("left", "right") for p in ("toe", "toe_tip")}
    names, parents, positions, end_site, keys = synthetic(random_names(9), drop=drop)
    for side in ("left", "right"):  # legs ending in End Sites straight below the ankles
        positions[keys.index(f"{side}_ankle_cut")] = positions[keys.index(f"{side}_ankle")] - [0, 0, 0.07]
    found = infer_roles(names, parents, positions, end_site)
    assert {found.roles["left_hip"], found.roles["right_hip"]} == {
        names[keys.index("left_hip")],
        names[keys.index("right_hip")],
    }
    assert "left_hip" in found.unsure and any("cannot tell the left leg" in w for w in found.warnings)


def test_twist_bone_inside_the_upper_arm_takes_no_role():
    body = list(BODY)
    index = next(i for i, (k, _, _) in enumerate(body) if k == "left_elbow")
    body[index] = ("left_elbow", "left_arm_twist", (0.0, 0.14, 0.0))
    body.insert(index, ("left_arm_twist", "left_shoulder", (0.0, 0.14, 0.0)))
    names = {"left_arm_twist": "LeftArmTwist"}
    keys, parents, offsets, end_site = [], [], [], []
    for key, parent, offset in body:
        keys.append(key)
        parents.append(-1 if parent is None else keys.index(parent))
        offsets.append(offset)
        end_site.append(key in TIPS)
    positions = np.zeros((len(keys), 3))
    for k in range(1, len(keys)):
        positions[k] = positions[parents[k]] + offsets[k]
    found = infer_roles([names.get(k, k) for k in keys], parents, positions, end_site)
    assert found.roles["left_shoulder"] == "left_shoulder" and found.roles["left_elbow"] == "left_elbow"


def test_a_chain_is_not_a_humanoid():
    names = ["a", "b", "c", "d"]
    with pytest.raises(InferenceError, match="two legs and a trunk"):
        infer_roles(names, [-1, 0, 1, 2], np.array([[0, 0, 0], [0, 0, 1], [0, 0, 2], [0, 0, 3.0]]), [False] * 4)


def test_soma_style_file_maps_by_tree_and_lengths():
    """SOMA: Root above Hips, bones along local X, A-pose, LeftLeg = thigh, LeftShin = shin."""
    from pathlib import Path

    clip = load_clip(Path(__file__).parent / "data" / "soma_style_apose.bvh")
    found = resolve_source_map(clip.motion)
    assert dict(found.roles) == {
        **_centre("Hips", "Spine1", "Chest", "Neck1", "Head"),
        **_limbs("{}Leg", "{}Shin", "{}Foot", "{}ToeBase", "{}Shoulder", "{}Arm", "{}ForeArm", "{}Hand"),
    }
    assert found.name == "inferred" and found.warnings == ()


def test_biped_arms_hang_from_the_neck():
    """3ds Max Biped: `Bip01 L Clavicle` is a child of `Bip01 Neck`, the head its sibling."""
    body = [(k, "neck" if k.endswith("collar") else p, o) for k, p, o in BODY]
    body = [(k, p, (0.0, 0.0, 0.08) if k == "head" else o) for k, p, o in body]
    names = {
        "root": "Bip01",
        "pelvis": "Bip01 Pelvis",
        "spine": "Bip01 Spine",
        "chest": "Bip01 Spine1",
        "neck": "Bip01 Neck",
        "head": "Bip01 Head",
        "head_top": "Bip01 HeadNub",
    }
    for side, s in (("left", "L"), ("right", "R")):
        names.update(
            {
                f"{side}_collar": f"Bip01 {s} Clavicle",
                f"{side}_shoulder": f"Bip01 {s} UpperArm",
                f"{side}_elbow": f"Bip01 {s} Forearm",
                f"{side}_wrist": f"Bip01 {s} Hand",
                f"{side}_hip": f"Bip01 {s} Thigh",
                f"{side}_knee": f"Bip01 {s} Calf",
                f"{side}_ankle": f"Bip01 {s} Foot",
                f"{side}_toe": f"Bip01 {s} Toe0",
            }
        )
    keys, parents, positions = [], [], []
    ordered = [
        e
        for e in body
        if not e[0].endswith(("collar", "shoulder", "elbow", "wrist", "finger", "thumb", "finger_tip", "thumb_tip"))
    ]
    ordered += [e for e in body if e not in ordered]  # parents first: the arms after the neck
    for key, parent, offset in ordered:
        keys.append(key)
        parents.append(-1 if parent is None else keys.index(parent))
        positions.append((0.0, 0.0, 0.0) if parent is None else tuple(np.add(positions[keys.index(parent)], offset)))
    found = infer_roles([names.get(k, k) for k in keys], parents, np.array(positions), [k in TIPS for k in keys])
    assert found.roles["neck"] == "Bip01 Neck" and found.roles["chest"] == "Bip01 Spine1"
    assert found.roles["spine"] == "Bip01 Spine" and found.roles["head"] == "Bip01 Head"
    assert found.roles["left_collar"] == "Bip01 L Clavicle" and found.roles["left_wrist"] == "Bip01 L Hand"


def test_trunk_hanging_from_the_root_beside_the_leg_joint():
    """Root -> (Hips -> legs, Spine -> ... arms, head): the legs' joint is the pelvis."""
    body = [(k, "root" if k == "spine" else p, (0.0, 0.0, 1.02) if k == "spine" else o) for k, p, o in BODY]
    keys, parents, positions = [], [], []
    for key, parent, offset in body:
        keys.append(key)
        parents.append(-1 if parent is None else keys.index(parent))
        positions.append((0.0, 0.0, 0.0) if parent is None else tuple(np.add(positions[keys.index(parent)], offset)))
    names = random_names(11)
    found = infer_roles([names[k] for k in keys], parents, np.array(positions), [k in TIPS for k in keys])
    assert found.roles == truth(keys, [names[k] for k in keys])
    assert "trunk hangs from its parent" in found.guesses["pelvis"].evidence


try:
    from hypothesis import given, settings
    from hypothesis import strategies as st
except ImportError:  # pragma: no cover - hypothesis comes with the test extra
    given = None

if given is not None:

    @settings(max_examples=40, deadline=None)
    @given(seed=st.integers(0, 10**6), yaw=st.floats(-180.0, 180.0), tilt=st.floats(-0.3, 0.3))
    def test_any_names_any_heading_same_roles(seed, yaw, tilt):
        """Random names, any heading, feet a little turned in or out: the tree and pose decide."""
        body = [(k, p, (o[0], o[1] + tilt * o[0], o[2]) if k.endswith("toe") else o) for k, p, o in BODY]
        names, parents, positions, end_site, keys = synthetic(random_names(seed), yaw_deg=yaw, body=body)
        found = infer_roles(names, parents, positions, end_site)
        assert found.roles == truth(keys, names) and found.warnings == ()
