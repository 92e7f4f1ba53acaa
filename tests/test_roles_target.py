"""Target roles inferred from the model: the bundled humanoids and, with the `robots` extra,
dm_control's humanoid_CMU and the Menagerie robots. Expected tables come from reading each model
file (its body tree, joint axes and rest-pose positions), not from running the code."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from robot_models import require

from retarget.jointmap import load_target_map
from retarget.mjcf import compile_mjcf, prepare_target
from retarget.roles.target import infer_target_roles


def sided(left: dict[str, str], mirror) -> dict[str, str]:
    out = {f"left_{k}": v for k, v in left.items()}
    out.update({f"right_{k}": mirror(v) for k, v in left.items()})
    return out


G1_LIMBS = sided(
    {
        "hip": "left_hip_pitch_link",
        "knee": "left_knee_link",
        "ankle": "left_ankle_pitch_link",
        "shoulder": "left_shoulder_pitch_link",
        "elbow": "left_elbow_link",
        "wrist": "left_wrist_roll_link",
    },
    lambda n: n.replace("left", "right"),
)

EXPECTED = {
    # skeletons/humanoid.xml: lumbar and chest carry 3 hinges each, clavicles and head no joint.
    "humanoid": {
        "pelvis": "pelvis",
        "spine": "lumbar",
        "chest": "chest",
        "neck": "neck",
        "head": "head",
        **sided(
            {
                "hip": "left_thigh",
                "knee": "left_shin",
                "ankle": "left_foot",
                "collar": "left_clavicle",
                "shoulder": "left_upper_arm",
                "elbow": "left_forearm",
                "wrist": "left_hand",
            },
            lambda n: n.replace("left", "right"),
        ),
    },
    # The classic MuJoCo humanoid is rooted at its torso; the pelvis hangs below waist_lower.
    "mujoco_humanoid": {
        "pelvis": "pelvis",
        "spine": "waist_lower",
        "chest": "torso",
        "head": "head",
        **sided(
            {
                "hip": "thigh_left",
                "knee": "shin_left",
                "ankle": "foot_left",
                "shoulder": "upper_arm_left",
                "elbow": "lower_arm_left",
                "wrist": "hand_left",
            },
            lambda n: n.replace("left", "right"),
        ),
    },
    # humanoid_CMU: glued side letters (lfemur), lhipjoint has no joint, l bodies at +x facing -y;
    # lowerback's origin is the root's (0 0 1), upperback 0.1 m above it is the spine.
    "humanoid_CMU": {
        "pelvis": "root",
        "spine": "upperback",
        "chest": "thorax",
        "neck": "lowerneck",
        "head": "head",
        **sided(
            {
                "hip": "lfemur",
                "knee": "ltibia",
                "ankle": "lfoot",
                "toe": "ltoes",
                "collar": "lclavicle",
                "shoulder": "lhumerus",
                "elbow": "lradius",
                "wrist": "lwrist",
            },
            lambda n: "r" + n[1:],
        ),
    },
    # G1: hips, shoulders, waist and wrists are serial chains of one-hinge links; no head body.
    # The waist chain starts at the pelvis origin: no trunk role (it turns between pelvis and arms).
    "g1": {"pelvis": "pelvis", **G1_LIMBS},
    "g1_with_hands": {"pelvis": "pelvis", **G1_LIMBS},
    # Apollo: torso yaw/roll/pitch at one point, neck chain carrying the head mesh, wrist roll at
    # the top of the forearm.
    "apollo": {
        "pelvis": "base_link",
        "spine": "torso_roll_link",
        "neck": "neck_yaw_link",
        **sided(
            {
                "hip": "l_hip_ie_link",
                "knee": "l_knee_fe_link",
                "ankle": "l_ankle_ie_link",
                "shoulder": "l_shoulder_aa_link",
                "elbow": "l_elbow_fe_link",
                "wrist": "l_wrist_roll_link",
            },
            lambda n: "r" + n[1:],
        ),
    },
    # Berkeley Humanoid: legs and a trunk only; ll_* at +y (left of a robot facing +x).
    "berkeley_humanoid": {
        "pelvis": "torso",
        **sided({"hip": "ll_hr", "knee": "ll_kfe", "ankle": "ll_ffe"}, lambda n: "lr" + n[2:]),
    },
    # OP3: arms end at the elbow link (no wrist), the head pans and tilts.
    "op3": {
        "pelvis": "body_link",
        "head": "head_pan_link",
        **sided(
            {
                "hip": "l_hip_yaw_link",
                "knee": "l_knee_link",
                "ankle": "l_ank_pitch_link",
                "shoulder": "l_sho_pitch_link",
                "elbow": "l_el_link",
            },
            lambda n: "r" + n[1:],
        ),
    },
}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_inferred_roles(name):
    model, _ = prepare_target(require(name))
    assert dict(infer_target_roles(model).roles) == EXPECTED[name]


def test_g1_chains_belong_to_one_role():
    model, _ = prepare_target(require("g1"))
    found = infer_target_roles(model)
    assert found.joints["left_hip"] == ("left_hip_pitch_joint", "left_hip_roll_joint", "left_hip_yaw_joint")
    assert found.joints["right_wrist"] == ("right_wrist_roll_joint", "right_wrist_pitch_joint", "right_wrist_yaw_joint")
    assert found.joints["left_knee"] == ("left_knee_joint",)


def test_g1_with_hands_wrist_stops_at_the_palm():
    model, _ = prepare_target(require("g1_with_hands"))
    joints = infer_target_roles(model).joints["left_wrist"]
    assert joints == ("left_wrist_roll_joint", "left_wrist_pitch_joint", "left_wrist_yaw_joint")


def world_point(model, body_name, point):
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name)
    return data.xpos[b] + data.xmat[b].reshape(3, 3) @ np.asarray(point)


def test_g1_head_top_is_above_the_torso():
    model, _ = prepare_target(require("g1"))
    found = infer_target_roles(model)
    head = found.points["head"]
    assert head.body == "torso_link"
    top = world_point(model, head.body, head.point)
    # G1 stands 1.33 m tall at qpos0 (its highest geom, the head mesh on torso_link).
    assert top[2] == pytest.approx(found.height_m, abs=0.02)
    assert abs(top[1]) < 1e-6  # on the midline


def test_op3_hands_at_the_end_of_the_elbow_links():
    model, _ = prepare_target(require("op3"))
    found = infer_target_roles(model)
    for side, sign in (("left", 1), ("right", -1)):
        point = found.points[f"{side}_hand"]
        assert point.body == f"{side[0]}_el_link"
        hand = world_point(model, point.body, point.point)
        elbow = world_point(model, point.body, (0, 0, 0))
        # The forearm reaches outwards (arms spread at qpos0): the hand is farther out than the elbow.
        assert sign * (hand[1] - elbow[1]) > 0.05


def test_sides_from_geometry_when_names_say_nothing(tmp_path):
    # Legs named by number only: the side comes from where the toes point (forward +X here).
    legs = "".join(
        f"""<body name="leg{i}" pos="0 {y} 0"><joint axis="0 1 0"/><geom type="capsule" size="0.03" fromto="0 0 0 0 0 -0.4"/>
        <body name="shin{i}" pos="0 0 -0.4"><joint axis="0 1 0"/><geom type="capsule" size="0.03" fromto="0 0 0 0 0 -0.4"/>
        <body name="end{i}" pos="0 0 -0.4"><joint axis="0 1 0"/><geom type="box" size="0.1 0.04 0.02" pos="0.07 0 -0.03"/>
        </body></body></body>"""
        for i, y in ((1, -0.1), (2, 0.1))
    )
    path = tmp_path / "m.xml"
    path.write_text(
        f'<mujoco><worldbody><body name="base" pos="0 0 0.9"><freejoint/><geom size="0.1"/>{legs}'
        "</body></worldbody></mujoco>"
    )
    model, _ = prepare_target(path)
    roles = infer_target_roles(model).roles
    assert roles["left_hip"] == "leg2" and roles["right_hip"] == "leg1"  # +y is left when facing +x
    assert roles["left_knee"] == "shin2" and roles["right_ankle"] == "end1"


def test_sidecar_effector_sites_are_used():
    tree = compile_mjcf(require("humanoid"))
    target = load_target_map(tree)
    # skeletons/humanoid.toml: head = "head_top" (0.15 m above the head body), left_hand = "left_hand_site".
    assert target.points["head"] == ("head", (0.0, 0.0, 0.15))
    assert target.points["left_hand"] == ("left_hand", (0.0, 0.07, -0.015))
    assert target.evidence["head"].startswith("given in")
