"""retarget.jointmap: source conventions from joint names, target roles from sidecars or guesses."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from retarget.errors import JointMapError
from retarget.jointmap import (
    EFFECTORS,
    REQUIRED_ROLES,
    ROLES,
    SourceMap,
    TargetMap,
    _guess_by_names,
    builtin_conventions,
    detect_source_map,
    effector_anchor,
    guess_target_roles,
    load_target_map,
    resolve_source_map,
)
from retarget.mjcf import compile_mjcf, default_target_path
from retarget.resources import skeleton_path

_JOINT = re.compile(r"^[ \t]*(?:ROOT|JOINT)[ \t]+(\S+)", re.MULTILINE)


def bvh_joint_names(path: Path) -> list[str]:
    """Joint names of a BVH HIERARCHY (independent of the BVH reader)."""
    text = path.read_text(encoding="utf-8", errors="replace")
    return _JOINT.findall(text.split("MOTION", 1)[0])


EXPECTED_CONVENTION = {
    "cmu_01_01_walk.bvh": "cmu",
    "cmu_pfnn_metres_crlf.bvh": "cmu",
    "cmu_rest_1frame.bvh": "cmu",
    "mixamo_free_lf.bvh": "mixamo",
    "mixamo_free_crlf.bvh": "mixamo",
    "biovision_2frames.bvh": "biovision",
    "bandai_walk_6ch.bvh": "bandai",
    "tiny_2joint_crlf.bvh": None,
    "chain_no_endsite.bvh": None,
}

# LAFAN1's hierarchy (ubisoft-laforge-animation-dataset, e.g. walk1_subject1.bvh).
LAFAN_NAMES = [
    "Hips",
    "LeftUpLeg",
    "LeftLeg",
    "LeftFoot",
    "LeftToe",
    "RightUpLeg",
    "RightLeg",
    "RightFoot",
    "RightToe",
    "Spine",
    "Spine1",
    "Spine2",
    "Neck",
    "Head",
    "LeftShoulder",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
    "RightShoulder",
    "RightArm",
    "RightForeArm",
    "RightHand",
]
MIXAMO_BASE = [
    "Hips",
    "Spine",
    "Spine1",
    "Spine2",
    "Neck",
    "Head",
    "HeadTop_End",
    "LeftShoulder",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
    "RightShoulder",
    "RightArm",
    "RightForeArm",
    "RightHand",
    "LeftUpLeg",
    "LeftLeg",
    "LeftFoot",
    "LeftToeBase",
    "RightUpLeg",
    "RightLeg",
    "RightFoot",
    "RightToeBase",
]


@pytest.mark.parametrize("clip", sorted(EXPECTED_CONVENTION))
def test_real_clip_maps_to_its_convention(shared_dir, clip):
    names = bvh_joint_names(shared_dir / "mocap" / "bvh" / clip)
    found = detect_source_map(names)
    expected = EXPECTED_CONVENTION[clip]
    if expected is None:
        assert found is None
        return
    assert found is not None and found.name == expected
    assert set(REQUIRED_ROLES) <= set(found.roles)
    assert set(found.roles.values()) <= set(names)
    assert len(set(found.roles.values())) == len(found.roles)  # one joint per role


def test_cmu_roles_sit_at_the_anatomical_joints(shared_dir):
    roles = detect_source_map(bvh_joint_names(shared_dir / "mocap" / "bvh" / "cmu_01_01_walk.bvh")).roles
    assert roles["left_hip"] == "LeftUpLeg"  # not LHipJoint, whose origin is the pelvis centre
    assert roles["left_collar"] == "LeftShoulder" and roles["left_shoulder"] == "LeftArm"
    assert roles["spine"] == "LowerBack" and roles["chest"] == "Spine1" and roles["neck"] == "Neck"
    assert roles["left_toe"] == "LeftToeBase" and roles["right_wrist"] == "RightHand"


def test_mixamo_keeps_the_prefixed_names(shared_dir):
    roles = detect_source_map(bvh_joint_names(shared_dir / "mocap" / "bvh" / "mixamo_free_lf.bvh")).roles
    assert roles["pelvis"] == "mixamorig:Hips"
    assert roles["chest"] == "mixamorig:Spine2" and roles["left_shoulder"] == "mixamorig:LeftArm"


def test_bandai_skips_the_extra_root(shared_dir):
    roles = detect_source_map(bvh_joint_names(shared_dir / "mocap" / "bvh" / "bandai_walk_6ch.bvh")).roles
    assert roles["pelvis"] == "Hips" and roles["left_shoulder"] == "UpperArm_L" and roles["left_toe"] == "Toes_L"


def test_walk01_maps_with_the_right_roles(shared_dir):
    names = bvh_joint_names(shared_dir / "mocap" / "ground_truth" / "walk01_fk" / "walk01.bvh")
    found = detect_source_map(names)
    assert found is not None
    assert found.roles["left_hip"] == "LeftUpLeg" and found.roles["left_knee"] == "LeftLeg"
    assert found.roles["left_shoulder"] == "LeftArm" and found.roles["left_collar"] == "LeftShoulder"
    assert found.roles["chest"] == "Spine1" and found.roles["spine"] == "Spine"


@pytest.mark.parametrize("prefix", ["mixamorig:", "mixamorig1:", "mixamorig12:"])
def test_mixamo_prefix_variants(prefix):
    found = detect_source_map([prefix + n for n in MIXAMO_BASE])
    assert found.name == "mixamo" and found.roles["pelvis"] == prefix + "Hips"


def test_mixamo_without_prefix_is_still_mixamo():
    found = detect_source_map(MIXAMO_BASE)
    assert found.name == "mixamo" and found.roles["chest"] == "Spine2"


def test_lafan_names():
    found = detect_source_map(LAFAN_NAMES)
    assert found.name == "lafan" and found.roles["left_toe"] == "LeftToe"


def test_matching_ignores_case_and_foreign_namespaces():
    found = detect_source_map(["Char:" + n.lower() for n in LAFAN_NAMES])
    assert found.name == "lafan" and found.roles["left_hip"] == "Char:leftupleg"


def test_biovision_split_chest():
    names = [
        "Hips",
        "Chest",
        "Chest2",
        "Neck",
        "Head",
        "LeftCollar",
        "LeftUpArm",
        "LeftLowArm",
        "LeftHand",
        "RightCollar",
        "RightUpArm",
        "RightLowArm",
        "RightHand",
        "LeftUpLeg",
        "LeftLowLeg",
        "LeftFoot",
        "RightUpLeg",
        "RightLowLeg",
        "RightFoot",
    ]
    found = detect_source_map(names)
    assert found.name == "biovision"
    assert found.roles["chest"] == "Chest2" and found.roles["spine"] == "Chest"


def test_builtin_maps_use_known_roles_and_cover_the_required_ones():
    conventions = builtin_conventions()
    assert {c.name for c in conventions} >= {"cmu", "mixamo", "biovision", "bandai", "lafan"}
    for convention in conventions:
        assert set(convention.roles) <= set(ROLES)
        assert set(REQUIRED_ROLES) <= set(convention.roles), convention.name
        assert convention.description


def test_user_map_file_overrides_names(tmp_path):
    names = [
        "Root",
        "Pelvis",
        "Torso",
        "Skull",
        "L_Thigh",
        "L_Calf",
        "L_Ankle",
        "R_Thigh",
        "R_Calf",
        "R_Ankle",
        "L_Arm",
        "L_Elbow",
        "L_Wrist",
        "R_Arm",
        "R_Elbow",
        "R_Wrist",
    ]
    assert detect_source_map(names) is None
    user = tmp_path / "studio.toml"
    user.write_text("""
name = "studio"
description = "our capture studio"
[roles]
pelvis = "Pelvis"
chest = "Torso"
head = "Skull"
left_hip = "L_Thigh"
left_knee = "L_Calf"
left_ankle = "L_Ankle"
right_hip = "R_Thigh"
right_knee = "R_Calf"
right_ankle = "R_Ankle"
left_shoulder = "L_Arm"
left_elbow = "L_Elbow"
left_wrist = ["L_Hand", "L_Wrist"]
right_shoulder = "R_Arm"
right_elbow = "R_Elbow"
right_wrist = ["R_Hand", "R_Wrist"]
""")
    found = resolve_source_map(names, user)
    assert isinstance(found, SourceMap) and found.name == "studio" and found.path == str(user)
    assert found.roles["left_wrist"] == "L_Wrist" and found.roles["chest"] == "Torso"
    assert "spine" not in found.roles


def test_user_map_extends_a_builtin(tmp_path):
    names = [n.replace("LeftHand", "LeftPalm") for n in LAFAN_NAMES]
    with pytest.raises(JointMapError):
        resolve_source_map(names)
    user = tmp_path / "palm.toml"
    user.write_text('extends = "lafan"\n[roles]\nleft_wrist = "LeftPalm"\n')
    found = resolve_source_map(names, user)
    assert found.name == "palm" and found.roles["left_wrist"] == "LeftPalm"
    assert found.roles["left_toe"] == "LeftToe"


def test_missing_required_role_lists_the_names_found():
    names = [n for n in LAFAN_NAMES if n != "LeftForeArm"]
    with pytest.raises(JointMapError) as info:
        resolve_source_map(names)
    message = str(info.value)
    assert "left_elbow" in message
    assert "joint names found: Hips, LeftUpLeg" in message and "RightHand" in message
    assert info.value.found == names


def test_missing_required_role_in_a_user_map_names_the_role(tmp_path):
    user = tmp_path / "short.toml"
    user.write_text('[roles]\npelvis = "Hips"\nhead = "Head"\n')
    with pytest.raises(JointMapError) as info:
        resolve_source_map(LAFAN_NAMES, user)
    assert "left_hip" in str(info.value) and "joint names found: Hips" in str(info.value)


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("[roles\npelvis = 1", "not a valid TOML"),
        ('[roles]\nbelly_button = "Hips"\n', "unknown role"),
        ("[roles]\npelvis = 3\n", "expected a joint name"),
        ('extends = "nope"\n', "extends unknown map"),
    ],
)
def test_bad_user_map_file(tmp_path, text, fragment):
    user = tmp_path / "bad.toml"
    user.write_text(text)
    with pytest.raises(JointMapError, match=fragment) as info:
        resolve_source_map(LAFAN_NAMES, user)
    assert str(user) in str(info.value)


def test_missing_user_map_file(tmp_path):
    with pytest.raises(JointMapError, match="no such joint map file"):
        resolve_source_map(LAFAN_NAMES, tmp_path / "absent.toml")


# ------------------------------------------------------------------------- targets


@pytest.fixture(scope="module")
def humanoid():
    return compile_mjcf(default_target_path())


def test_humanoid_sidecar_roles_are_bodies(humanoid):
    target = load_target_map(humanoid)
    assert target.name == "humanoid" and not target.guessed
    assert Path(target.path) == skeleton_path("humanoid.toml")
    assert set(REQUIRED_ROLES) <= set(target.roles)
    assert set(target.roles.values()) <= set(humanoid.body_names)
    assert set(target.effectors) == set(EFFECTORS)
    for frame in target.effectors.values():
        assert frame in humanoid.site_names or frame in humanoid.body_names


def test_humanoid_sidecar_agrees_with_the_guess(humanoid):
    assert guess_target_roles(humanoid) == dict(load_target_map(humanoid).roles)


def test_humanoid_solver_hints_are_data(humanoid):
    joints = load_target_map(humanoid).solver["joints"]
    assert joints["left_knee"]["reach_deg"] == [5, 150]
    assert joints["right_elbow"]["reach_deg"][0] == 10
    assert joints["chest_flexion"]["comfort_m"] == 0.02


def test_effector_anchor_on_the_sole(humanoid):
    body, point = effector_anchor(humanoid, load_target_map(humanoid).effectors["left_foot_heel"])
    assert humanoid.body_names[body] == "left_foot"
    assert point[2] == pytest.approx(-0.08, abs=1e-12)  # [m] ankle height above the sole


MUJOCO_HUMANOID_ROLES = {
    "pelvis": "pelvis",
    "spine": "waist_lower",
    "chest": "torso",
    "head": "head",
    "left_hip": "thigh_left",
    "left_knee": "shin_left",
    "left_ankle": "foot_left",
    "right_hip": "thigh_right",
    "right_knee": "shin_right",
    "right_ankle": "foot_right",
    "left_shoulder": "upper_arm_left",
    "left_elbow": "lower_arm_left",
    "left_wrist": "hand_left",
    "right_shoulder": "upper_arm_right",
    "right_elbow": "lower_arm_right",
    "right_wrist": "hand_right",
}


def test_mujoco_humanoid_roles_guessed_without_sidecar(shared_dir):
    tree = compile_mjcf(shared_dir / "mocap" / "mjcf" / "mujoco_humanoid.xml")
    assert guess_target_roles(tree) == MUJOCO_HUMANOID_ROLES
    # torso carries the free joint; pelvis is a child of waist_lower; hands have no joint
    assert tree.body_names[tree.jnt_body[tree.root_free_joint()]] == "torso"
    assert tree.body_jntnum[tree.body("hand_left")] == 0


def test_mujoco_humanoid_bundled_sidecar(shared_dir):
    for path in (skeleton_path("mujoco_humanoid.xml"), shared_dir / "mocap" / "mjcf" / "mujoco_humanoid.xml"):
        target = load_target_map(compile_mjcf(path))
        assert not target.guessed and Path(target.path) == skeleton_path("mujoco_humanoid.toml")
        assert dict(target.roles) == MUJOCO_HUMANOID_ROLES


def write_model(folder: Path, name: str, body_xml: str) -> Path:
    path = folder / name
    path.write_text(f"<mujoco><worldbody>{body_xml}</worldbody></mujoco>")
    return path


# A robot in the Unitree style: several hinge links per hip, no spine, no neck, fingers.
ROBOT_XML = "".join(
    [
        '<body name="pelvis" pos="0 0 0.8"><freejoint/><geom size="0.1"/>',
        '<body name="torso_link" pos="0 0 0.1"><joint axis="0 0 1"/><geom size="0.1"/>',
        '<body name="head_link" pos="0 0 0.4"><geom size="0.1"/></body>',
        *[
            f'''<body name="{s}_shoulder_pitch_link" pos="0 {y * 0.2} 0.3"><joint axis="0 1 0"/><geom size="0.05"/>
          <body name="{s}_shoulder_roll_link"><joint axis="1 0 0"/><geom size="0.05"/>
           <body name="{s}_shoulder_yaw_link"><joint axis="0 0 1"/><geom size="0.05"/>
            <body name="{s}_elbow_link" pos="0 0 -0.3"><joint axis="0 1 0"/><geom size="0.05"/>
             <body name="{s}_wrist_link" pos="0 0 -0.25"><joint axis="0 1 0"/><geom size="0.03"/>
              <body name="{s}_hand_palm"><geom size="0.03"/>
               <body name="{s}_hand_index"><joint axis="0 1 0"/><geom size="0.01"/></body>
               <body name="{s}_hand_thumb"><joint axis="0 1 0"/><geom size="0.01"/></body>
              </body></body></body></body></body></body>'''
            for s, y in (("left", 1), ("right", -1))
        ],
        "</body>",
        *[
            f'''<body name="{s}_hip_pitch_link" pos="0 {y * 0.1} -0.1"><joint axis="0 1 0"/><geom size="0.05"/>
          <body name="{s}_hip_roll_link"><joint axis="1 0 0"/><geom size="0.05"/>
           <body name="{s}_hip_yaw_link"><joint axis="0 0 1"/><geom size="0.05"/>
            <body name="{s}_knee_link" pos="0 0 -0.3"><joint axis="0 1 0"/><geom size="0.05"/>
             <body name="{s}_ankle_pitch_link" pos="0 0 -0.3"><joint axis="0 1 0"/><geom size="0.05"/>
              <body name="{s}_ankle_roll_link"><joint axis="1 0 0"/><geom size="0.05"/>
              </body></body></body></body></body></body>'''
            for s, y in (("left", 1), ("right", -1))
        ],
        "</body>",
    ]
)


def test_guess_a_robot_without_spine(tmp_path):
    tree = compile_mjcf(write_model(tmp_path, "robot.xml", ROBOT_XML))
    roles = guess_target_roles(tree)
    # The one-hinge waist link 0.1 m above the pelvis is the spine; the arms ride on it.
    assert roles["pelvis"] == "pelvis" and roles["spine"] == "torso_link" and roles["head"] == "head_link"
    assert "chest" not in roles and "neck" not in roles
    # A serial chain of one-hinge links is one role: its body is the chain's first link.
    assert roles["left_hip"] == "left_hip_pitch_link"
    assert roles["left_shoulder"] == "left_shoulder_pitch_link" and roles["right_elbow"] == "right_elbow_link"
    assert roles["left_wrist"] == "left_wrist_link"  # not the palm, not a finger
    assert roles["right_ankle"] == "right_ankle_pitch_link"
    target = load_target_map(tree)
    assert target.guessed and target.path == ""
    assert len(target.joints["left_hip"]) == 3 and len(target.joints["right_shoulder"]) == 3
    assert target.points["left_hand"] == ("left_wrist_link", (0.0, 0.0, 0.0))


@pytest.mark.parametrize(
    "names",
    [
        (
            "LThigh",
            "LShin",
            "LFoot",
            "RThigh",
            "RShin",
            "RFoot",
            "LUpperArm",
            "LForeArm",
            "LHand",
            "RUpperArm",
            "RForeArm",
            "RHand",
        ),
        (
            "thigh_l",
            "calf_l",
            "foot_l",
            "thigh_r",
            "calf_r",
            "foot_r",
            "upperarm_l",
            "lowerarm_l",
            "hand_l",
            "upperarm_r",
            "lowerarm_r",
            "hand_r",
        ),
        (
            "lthigh",
            "lshin",
            "lfoot",
            "rthigh",
            "rshin",
            "rfoot",
            "luparm",
            "lforearm",
            "lhand",
            "ruparm",
            "rforearm",
            "rhand",
        ),
    ],
    ids=["camel_prefix", "suffix", "glued_lower_case"],
)
def test_guess_side_prefixes_and_suffixes(tmp_path, names):
    leg_l, shin_l, foot_l, leg_r, shin_r, foot_r, arm_l, fore_l, hand_l, arm_r, fore_r, hand_r = names

    def chain(step, *links):
        return "".join(
            f'<body name="{n}" pos="{step}"><joint axis="0 1 0"/><geom size="0.03"/>' for n in links
        ) + "</body>" * len(links)

    # Legs hang 0.1 m to each side of the hips; arms reach sideways at shoulder height.
    xml = (
        f'<body name="hips" pos="0 0 1"><freejoint/><geom size="0.1"/>'
        f'<body name="legs_l" pos="0 0.1 0">{chain("0 0 -0.3", leg_l, shin_l, foot_l)}</body>'
        f'<body name="legs_r" pos="0 -0.1 0">{chain("0 0 -0.3", leg_r, shin_r, foot_r)}</body>'
        f'<body name="head" pos="0 0 0.6"><geom size="0.1"/></body>'
        f'<body name="arms_l" pos="0 0 0.45">{chain("0 0.2 0", arm_l, fore_l, hand_l)}</body>'
        f'<body name="arms_r" pos="0 0 0.45">{chain("0 -0.2 0", arm_r, fore_r, hand_r)}</body></body>'
    )
    tree = compile_mjcf(write_model(tmp_path, "m.xml", xml))
    # From the model (structure and geometry), and from the body names alone: the same table.
    for roles in (guess_target_roles(tree), _guess_by_names(tree)):
        assert roles["pelvis"] == "hips"
        assert [roles[f"left_{p}"] for p in ("hip", "knee", "ankle")] == [leg_l, shin_l, foot_l]
        assert [roles[f"right_{p}"] for p in ("shoulder", "elbow", "wrist")] == [arm_r, fore_r, hand_r]


def test_guess_fills_a_chain_by_structure(tmp_path):
    xml = (
        '<body name="base" pos="0 0 1"><freejoint/><geom size="0.1"/>'
        '<body name="head" pos="0 0 0.5"><geom size="0.1"/></body>'
        + "".join(
            f'''<body name="{s}_thigh" pos="0 {y * 0.1} 0"><joint axis="0 1 0"/><geom size="0.03"/>
                 <body name="{s}_segment2" pos="0 0 -0.4"><joint axis="0 1 0"/><geom size="0.03"/>
                  <body name="{s}_foot" pos="0 0 -0.4"><joint axis="0 1 0"/><geom size="0.03"/>
                 </body></body></body>
                 <body name="{s}_upper_arm" pos="0 {y * 0.2} 0.4"><joint axis="1 0 0"/><geom size="0.03"/>
                  <body name="{s}_forearm" pos="0 {y * 0.3} 0"><joint axis="0 0 1"/><geom size="0.03"/>
                   <body name="{s}_link7" pos="0 {y * 0.25} 0"><geom size="0.03"/></body></body></body>'''
            for s, y in (("left", 1), ("right", -1))
        )
        + "</body>"
    )
    roles = guess_target_roles(compile_mjcf(write_model(tmp_path, "m.xml", xml)))
    assert roles["pelvis"] == "base"  # the free-joint body
    assert roles["left_knee"] == "left_segment2"  # between thigh and foot
    assert roles["right_wrist"] == "right_link7"  # the forearm's only child


def test_target_missing_required_roles_lists_the_bodies(tmp_path):
    xml = (
        '<body name="base" pos="0 0 1"><freejoint/><geom size="0.1"/>'
        '<body name="arm"><joint axis="0 1 0"/><geom size="0.03"/></body></body>'
    )
    tree = compile_mjcf(write_model(tmp_path, "stick.xml", xml))
    with pytest.raises(JointMapError) as info:
        load_target_map(tree)
    message = str(info.value)
    assert "left_hip" in message and "bodies in the model: base, arm" in message


def test_user_map_target_table_wins(tmp_path, humanoid):
    roles = dict(load_target_map(humanoid).roles)
    user = tmp_path / "with_target.toml"
    # A [target] table amends the inferred and sidecar roles: it names what changes, "" drops one.
    user.write_text('extends = "cmu"\n[target]\nchest = "lumbar"\nspine = ""\n')
    target = load_target_map(humanoid, user)
    assert target.path == str(user) and target.roles["chest"] == "lumbar" and "spine" not in target.roles
    kept = {r: b for r, b in roles.items() if r not in ("chest", "spine")}
    assert {r: b for r, b in target.roles.items() if r != "chest"} == kept
    assert target.evidence["chest"] == f"given in {user}"


def test_user_map_without_target_table_falls_back_to_the_sidecar(tmp_path, humanoid):
    user = tmp_path / "plain.toml"
    user.write_text('extends = "cmu"\n')
    assert load_target_map(humanoid, user).name == "humanoid"


def test_sidecar_beside_the_model_is_authoritative(tmp_path):
    model = write_model(
        tmp_path, "humanoid.xml", '<body name="torso" pos="0 0 1"><freejoint/><geom size="0.1"/></body>'
    )
    tree = compile_mjcf(model)
    # Same stem as the bundled humanoid, other bodies: the bundled sidecar is ignored.
    with pytest.raises(JointMapError, match="roles inferred from the model"):
        load_target_map(tree)
    (tmp_path / "humanoid.toml").write_text('[roles]\npelvis = "torso"\nhead = "skull"\n')
    with pytest.raises(JointMapError, match=r"no such body for head = 'skull'; bodies in the model: torso"):
        load_target_map(tree)


@pytest.mark.parametrize(
    "solver, fragment",
    [
        ("[solver.joints]\nleft_knee = { reach_deg = [-5, 140] }\n", "inside"),
        (
            "[solver.joints]\nleft_knee = { comfort_deg = [5, 140] }\n",
            "unknown key.*comfort_deg; valid: reach_deg, comfort_m",
        ),
        ("[solver.joints]\nleft_knee = { comfort_m = -1 }\n", "comfort_m must be a distance"),
        ("[solver.joints]\nleft_knee = { reach_deg = [10, 5] }\n", "lo <= hi"),
        ("[solver.joints]\nknee = { reach_deg = [0, 5] }\n", "unknown joint 'knee'"),
        ('[effectors]\nleft_hand = "nowhere"\n', "neither a site nor a body"),
        ('[effectors]\nleft_elbow = "left_forearm"\n', "unknown effector"),
    ],
)
def test_bad_sidecar_tables(tmp_path, solver, fragment):
    model = tmp_path / "copy.xml"
    model.write_bytes(default_target_path().read_bytes())
    sidecar = skeleton_path("humanoid.toml").read_text().split("\n[effectors]")[0] + "\n"
    (tmp_path / "copy.toml").write_text(sidecar + solver)
    with pytest.raises(JointMapError, match=fragment):
        load_target_map(compile_mjcf(model))


def test_target_map_is_read_only(humanoid):
    target = load_target_map(humanoid)
    assert isinstance(target, TargetMap)
    with pytest.raises(TypeError):
        target.roles["pelvis"] = "head"  # type: ignore[index]


# ------------------------------------------------------------------------- inferred source maps

DATA = Path(__file__).resolve().parent / "data"


def _mixamo():
    from retarget.io import load_clip

    return load_clip(DATA / "mixamo_free_lf.bvh").motion


def test_inferred_table_is_named_by_the_bundled_convention_it_equals():
    found = resolve_source_map(_mixamo())
    assert found.name == "mixamo" and found.path == ""
    assert found.roles["left_collar"] == "mixamorig:LeftShoulder"
    assert "upper arm start" in found.evidence["left_shoulder"]


def test_map_file_amends_only_what_it_states(tmp_path):
    user = tmp_path / "wrists.toml"
    user.write_text('[roles]\nleft_wrist = "mixamorig:LeftHandMiddle1"\n')
    base, found = resolve_source_map(_mixamo()), resolve_source_map(_mixamo(), user)
    assert found.roles["left_wrist"] == "mixamorig:LeftHandMiddle1"
    assert {r: j for r, j in found.roles.items() if r != "left_wrist"} == {
        r: j for r, j in base.roles.items() if r != "left_wrist"
    }
    assert found.evidence["left_wrist"] == f"map file {user}" and found.name == "wrists"


def test_a_joint_moved_to_another_role_leaves_its_old_role(tmp_path):
    user = tmp_path / "move.toml"
    user.write_text('[roles]\nchest = "mixamorig:Spine1"\nspine = "mixamorig:Spine2"\n')
    found = resolve_source_map(_mixamo(), user)
    assert (found.roles["chest"], found.roles["spine"]) == ("mixamorig:Spine1", "mixamorig:Spine2")


def test_a_stated_joint_absent_from_the_clip_is_an_error(tmp_path):
    user = tmp_path / "typo.toml"
    user.write_text('[roles]\nleft_wrist = "mixamorig:LeftPalm"\n')
    with pytest.raises(JointMapError, match=r"roles.left_wrist names 'mixamorig:LeftPalm', not a joint"):
        resolve_source_map(_mixamo(), user)


def test_extends_with_inference_keeps_the_bundled_names(tmp_path):
    user = tmp_path / "ext.toml"
    user.write_text('extends = "mixamo"\n[roles]\nhead = "mixamorig:HeadTop_End"\n')
    found = resolve_source_map(_mixamo(), user)
    assert found.roles["head"] == "mixamorig:HeadTop_End" and found.roles["left_hip"] == "mixamorig:LeftUpLeg"


def test_unmapped_clip_error_points_to_files_that_exist():
    names = ["Root", "Pelvis", "Torso", "Skull"]
    with pytest.raises(JointMapError) as info:
        resolve_source_map(names)
    message = str(info.value)
    assert "retarget map CLIP -o map.toml" in message
    schema = Path(message.split("schema: ", 1)[1].split(")", 1)[0])
    assert schema.is_absolute() and schema.is_file()


def test_missing_required_role_lists_candidates_and_toml_lines(tmp_path):
    user = tmp_path / "drop.toml"
    # a map cannot remove roles, so take the wrist away by giving it to a finger of the other hand
    user.write_text('[roles]\nright_wrist = "mixamorig:LeftHand"\n')
    with pytest.raises(JointMapError) as info:
        resolve_source_map(_mixamo(), user)
    message = str(info.value)
    assert "left_wrist (candidates considered: mixamorig:LeftHand)" in message
    assert "'[roles]'; 'left_wrist = \"mixamorig:LeftHand\"'" in message and "\n" not in message


def test_a_role_the_tree_cannot_give_is_an_error_with_the_lines_to_add():
    """A body without a head chain: the head role has no joint; the message says what to write."""
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    import numpy as np
    from test_roles_source import synthetic

    from retarget.skeleton import Skeleton

    names, parents, positions, end_site, keys = synthetic({}, drop={"neck", "head", "head_top"})
    offsets = positions - positions[np.maximum(parents, 0)]
    skeleton = Skeleton(tuple(names), np.array(parents), offsets, np.array(end_site))
    with pytest.raises(JointMapError) as info:
        resolve_source_map(skeleton)
    message = str(info.value)
    assert "no joint for required role(s) head (candidates considered: none by name)" in message
    assert "'[roles]'; 'head = \"JOINT_NAME\"'" in message and "\n" not in message
