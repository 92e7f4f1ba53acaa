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
from retarget.jointmap import REQUIRED_ROLES, infer_source_map, resolve_source_map
from retarget.roles.source import InferenceError, infer_roles


def _limbs(hip, knee, ankle, toe, collar, shoulder, elbow, wrist, left="Left", right="Right"):
    """Both sides of a table whose names differ only by a side word (`{}` marks where it goes)."""
    table = {}
    for side, word in (("left", left), ("right", right)):
        for part, pattern in (("hip", hip), ("knee", knee), ("ankle", ankle), ("toe", toe),
                              ("collar", collar), ("shoulder", shoulder), ("elbow", elbow), ("wrist", wrist)):
            if pattern is not None:
                table[f"{side}_{part}"] = pattern.format(word)
    return table


def _centre(pelvis, spine, chest, neck, head):
    return {k: v for k, v in (("pelvis", pelvis), ("spine", spine), ("chest", chest), ("neck", neck),
                              ("head", head)) if v is not None}


CMU = {**_centre("Hips", "LowerBack", "Spine1", "Neck", "Head"),
       **_limbs("{}UpLeg", "{}Leg", "{}Foot", "{}ToeBase", "{}Shoulder", "{}Arm", "{}ForeArm", "{}Hand")}
MIXAMO_LIKE = {**_centre("Hips", "Spine", "Spine2", "Neck", "Head"),
               **_limbs("{}UpLeg", "{}Leg", "{}Foot", "{}ToeBase", "{}Shoulder", "{}Arm", "{}ForeArm", "{}Hand")}
VICON_LIKE = {**_centre("Hips", "Spine", "Spine3", "Neck", "Head"),
              **_limbs("{}UpLeg", "{}Leg", "{}Foot", "{}ToeBase", "{}Shoulder", "{}Arm", "{}ForeArm", "{}Hand")}

EXPECTED = {
    # pelvis -> lfemur.. / lowerback -> upperback -> (lclavicle, rclavicle, LowerNeck -> Neck); no head joint
    "asf_lower_noendsite_cartwheel_zup.bvh": {
        **_centre("pelvis", "lowerback", "upperback", "LowerNeck", "Neck"),
        **_limbs("{}femur", "{}tibia", "{}foot", "{}toes", "{}clavicle", "{}humerus", "{}radius", "{}hand",
                 left="l", right="r")},
    # joint_Root above Hips; Hips -> Spine -> Chest -> (Neck, Shoulder_L, Shoulder_R)
    "bandai_walk_6ch.bvh": {
        **_centre("Hips", "Spine", "Chest", "Neck", "Head"),
        **_limbs("UpperLeg_{}", "LowerLeg_{}", "Foot_{}", "Toes_{}", "Shoulder_{}", "UpperArm_{}",
                 "LowerArm_{}", "Hand_{}", left="L", right="R")},
    # Hips -> Chest -> (Neck, LeftCollar, RightCollar); no spine joint, no toes
    "biovision_2frames.bvh": {
        **_centre("Hips", None, "Chest", "Neck", "Head"),
        **_limbs("{}UpLeg", "{}LowLeg", "{}Foot", None, "{}Collar", "{}UpArm", "{}LowArm", "{}Hand")},
    "cmu_01_01_walk.bvh": CMU,
    "cmu_pfnn_metres_crlf.bvh": CMU,
    "cmu_rest_1frame.bvh": CMU,
    # CMU 3ds Max release: LeftHip is the thigh, LeftShoulder the upper arm, LeftCollar the clavicle
    "cmu_asf_names_units_jumpingjacks.bvh": {
        **_centre("Hips", "lowerback", "Chest2", "lowerneck", "Head"),
        **_limbs("{}Hip", "{}Knee", "{}Ankle", "{}Toe", "{}Collar", "{}Shoulder", "{}Elbow", "{}Wrist")},
    # video2bvh: Spine1 -> (LeftShoulder, Neck -> Neck1 -> End Site, RightShoulder); no toes, no head
    "cmu_like_video_zup_mm_cxk.bvh": {
        **_centre("Hips", "LowerBack", "Spine1", "Neck", "Neck1"),
        **_limbs("{}UpLeg", "{}Leg", "{}Foot", None, "{}Shoulder", "{}Arm", "{}ForeArm", "{}Hand")},
    # HumanIK with mesh leaf bones (L_Radius, L_Humerus, Pelvis ...) beside the real ones
    "hik_character1_kick_mass.bvh": {
        **_centre("Character1_Hips", "Character1_Spine", "Character1_Spine1", "Character1_Neck", "Character1_Head"),
        **_limbs("Character1_{}UpLeg", "Character1_{}Leg", "Character1_{}Foot", "Character1_{}ToeBase",
                 "Character1_{}Shoulder", "Character1_{}Arm", "Character1_{}ForeArm", "Character1_{}Hand")},
    "lafan_names_metres_momask_template.bvh": {
        **_centre("Hips", "Spine", "Spine2", "Neck", "Head"),
        **_limbs("{}UpLeg", "{}Leg", "{}Foot", "{}Toe", "{}Shoulder", "{}Arm", "{}ForeArm", "{}Hand")},
    "mixamo_free_lf.bvh": {role: "mixamorig:" + joint for role, joint in MIXAMO_LIKE.items()},
    "mixamo_free_crlf.bvh": {role: "mixamorig:" + joint for role, joint in MIXAMO_LIKE.items()},
    "mixamo_noprefix_flyingkick.bvh": MIXAMO_LIKE,
    # legs first; Spine..Spine3 -> (Neck, RightShoulder, LeftShoulder); feet without toe joints
    "perception_neuron_axis_first1400f.bvh": {
        **_centre("Hips", "Spine", "Spine3", "Neck", "Head"),
        **_limbs("{}UpLeg", "{}Leg", "{}Foot", None, "{}Shoulder", "{}Arm", "{}ForeArm", "{}Hand")},
    "rokoko_video_dance_jesse.bvh": MIXAMO_LIKE,
    # root above pelvis; pelvis -> thorax -> (rclavicle, lclavicle, head); no spine, no neck
    "root_above_pelvis_walkcircle_sst.bvh": {
        **_centre("pelvis", None, "thorax", None, "head"),
        **_limbs("{}femur", "{}tibia", "{}foot", "{}toes", "{}clavicle", "{}humerus", "{}radius", "{}hand",
                 left="l", right="r")},
    # SMPL: Left_foot is the toe joint (after the ankle), Left_palm follows the wrist
    "smpl_smpl2bvh_names_momask.bvh": {
        **_centre("Pelvis", "Spine1", "Spine3", "Neck", "Head"),
        **_limbs("{}_hip", "{}_knee", "{}_ankle", "{}_foot", "{}_collar", "{}_shoulder", "{}_elbow",
                 "{}_wrist")},
    # Vicon Blade: Neck -> Neck1 -> Head; RightFoot -> RightForeFoot -> RightToeBase
    "trinity_tcd_vicon_talking.bvh": VICON_LIKE,
    "vicon_handend_child_jump_zup.bvh": VICON_LIKE,
    # Xsens MVN: Hips -> Chest..Chest4 -> (Neck, RightCollar, LeftCollar); LeftHip is the thigh
    "xsens_100style_deg0to360_camdm.bvh": {
        **_centre("Hips", "Chest", "Chest4", "Neck", "Head"),
        **_limbs("{}Hip", "{}Knee", "{}Ankle", "{}Toe", "{}Collar", "{}Shoulder", "{}Elbow", "{}Wrist")},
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
