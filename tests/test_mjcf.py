"""retarget.mjcf and the bundled humanoid: compiled tree vs MuJoCo, FK vs mj_kinematics."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from retarget.errors import ModelError, UnknownNameError
from retarget.mjcf import BALL, FREE, HINGE, SLIDE, compile_mjcf, default_target_path, forward_kinematics, load_model
from retarget.resources import skeleton_path

HUMANOID = default_target_path()
BUNDLED_MUJOCO_HUMANOID = skeleton_path("mujoco_humanoid.xml")

# Every joint type, a hinge and a slide with a non-zero reference (qpos0 != 0), joint anchors off
# the body origin, rotated bodies: what the two humanoids do not cover.
ALL_JOINT_TYPES_XML = """
<mujoco>
  <worldbody>
    <body name="base" pos="0.1 0.2 1.0" quat="0.9 0.1 0.3 0.2">
      <freejoint/>
      <geom size="0.1"/>
      <body name="ball_link" pos="0 0.3 0" euler="10 20 30">
        <joint name="ball" type="ball" pos="0.01 0.02 0.03"/>
        <geom size="0.05"/>
        <body name="slide_link" pos="0.2 0 0">
          <joint name="slide" type="slide" axis="1 1 0" ref="0.05" range="-0.3 0.3"/>
          <joint name="hinge_ref" type="hinge" axis="0 1 1" pos="0 0 0.1" ref="20" range="-90 90"/>
          <geom size="0.05"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def random_qpos(model: mujoco.MjModel, frames: int, rng: np.random.Generator) -> np.ndarray:
    """(frames, nq): random free poses, unit quats for balls, hinges/slides inside their ranges."""
    qpos = np.tile(model.qpos0, (frames, 1))
    for j in range(model.njnt):
        adr = model.jnt_qposadr[j]
        jtype = model.jnt_type[j]
        if jtype == FREE:
            qpos[:, adr : adr + 3] = rng.uniform(-2.0, 2.0, (frames, 3))
            quat = rng.normal(size=(frames, 4))
            qpos[:, adr + 3 : adr + 7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        elif jtype == BALL:
            quat = rng.normal(size=(frames, 4))
            qpos[:, adr : adr + 4] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        else:
            low, high = model.jnt_range[j] if model.jnt_limited[j] else (-np.pi, np.pi)
            qpos[:, adr] = rng.uniform(low, high, frames)
    return qpos


@pytest.fixture()
def all_joint_types_path(tmp_path: Path) -> Path:
    path = tmp_path / "all_joint_types.xml"
    path.write_text(ALL_JOINT_TYPES_XML)
    return path


def test_the_tree_keeps_its_compiled_model_and_fk_is_mj_kinematics(all_joint_types_path):
    # The solver's own FK is checked against MuJoCo in test_ik_fk.py; outside the solver FK *is*
    # mj_kinematics on the one compiled model, so a run compiles its target once.
    tree = compile_mjcf(all_joint_types_path)
    assert sorted(set(tree.jnt_type.tolist())) == sorted({FREE, BALL, SLIDE, HINGE})
    assert isinstance(tree.model, mujoco.MjModel) and tree.model.nq == tree.nq
    qpos = random_qpos(tree.model, 5, np.random.default_rng(4))
    pos, quat = forward_kinematics(tree, qpos)
    data = mujoco.MjData(tree.model)
    data.qpos[:] = qpos[3]
    mujoco.mj_kinematics(tree.model, data)
    np.testing.assert_allclose(pos[3], data.xpos, rtol=0, atol=1e-12)  # [m]
    np.testing.assert_allclose(quat[3], data.xquat, rtol=0, atol=1e-12)


def test_fk_of_one_pose_has_a_frame_axis():
    tree = compile_mjcf(HUMANOID)
    pos, quat = forward_kinematics(tree, tree.qpos0)
    assert pos.shape == (1, tree.num_bodies, 3) and quat.shape == (1, tree.num_bodies, 4)


def test_fk_rejects_wrong_qpos_length():
    tree = compile_mjcf(HUMANOID)
    with pytest.raises(ModelError, match="nq=40"):
        forward_kinematics(tree, np.zeros((2, tree.nq - 1)))


@pytest.mark.parametrize("path", [HUMANOID, BUNDLED_MUJOCO_HUMANOID], ids=["humanoid", "mujoco_humanoid"])
def test_tree_mirrors_mjmodel(path: Path):
    model = load_model(path)
    tree = compile_mjcf(path)
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(model.nbody)]
    assert list(tree.body_names[1:]) == names[1:]
    assert tree.body_parent[0] == -1
    np.testing.assert_array_equal(tree.body_parent[1:], model.body_parentid[1:])
    np.testing.assert_array_equal(tree.body_pos, model.body_pos)
    np.testing.assert_array_equal(tree.body_quat, model.body_quat)
    assert list(tree.joint_names) == [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)]
    np.testing.assert_array_equal(tree.jnt_type, model.jnt_type)
    np.testing.assert_array_equal(tree.jnt_body, model.jnt_bodyid)
    np.testing.assert_array_equal(tree.jnt_axis, model.jnt_axis)
    np.testing.assert_array_equal(tree.jnt_range, model.jnt_range)
    np.testing.assert_array_equal(tree.jnt_limited, model.jnt_limited.astype(bool))
    np.testing.assert_array_equal(tree.qpos0, model.qpos0)
    assert tree.nq == model.nq
    assert list(tree.site_names) == [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, s) for s in range(model.nsite)]
    np.testing.assert_array_equal(tree.site_body, model.site_bodyid)
    np.testing.assert_array_equal(tree.site_pos, model.site_pos)


def test_tree_arrays_are_read_only():
    tree = compile_mjcf(HUMANOID)
    with pytest.raises(ValueError):
        tree.body_pos[1, 0] = 5.0


def test_tree_records_path_and_digest():
    tree = compile_mjcf(HUMANOID)
    assert tree.model_path == str(HUMANOID.resolve())
    assert len(tree.model_sha256) == 64


def test_unknown_names_list_the_valid_ones():
    tree = compile_mjcf(HUMANOID)
    with pytest.raises(UnknownNameError, match="left_thigh"):
        tree.body("left_thigh_typo")
    with pytest.raises(UnknownNameError, match="left_knee"):
        tree.joint("knee")
    with pytest.raises(UnknownNameError, match="left_heel"):
        tree.site("heel")


def test_missing_file_is_a_model_error(tmp_path: Path):
    missing = tmp_path / "nope.xml"
    with pytest.raises(ModelError) as info:
        compile_mjcf(missing)
    assert str(missing) in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize(
    "text",
    [
        "<mujoco>\n<worldbody>\n<body name='a'>\n</worldbody>\n</mujoco>\n",
        "<mujoco><worldbody><body><joint type='hinge' range='1'/></body></worldbody></mujoco>",
        "not xml at all",
    ],
    ids=["mismatched_tags", "bad_attribute", "not_xml"],
)
def test_broken_xml_is_a_one_line_model_error(tmp_path: Path, text: str):
    path = tmp_path / "broken.xml"
    path.write_text(text)
    with pytest.raises(ModelError) as info:
        compile_mjcf(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and "\n" not in message


# ---------------------------------------------------------------- the bundled humanoid (physics)

HINGE_DOF = [
    "lumbar_flexion",
    "lumbar_lateral",
    "lumbar_rotation",
    "chest_flexion",
    "chest_lateral",
    "chest_rotation",
    "neck_flexion",
    "neck_lateral",
    "neck_rotation",
    *[
        f"{side}_{name}"
        for side in ("left", "right")
        for name in (
            "shoulder_abduction",
            "shoulder_flexion",
            "shoulder_rotation",
            "elbow",
            "wrist_flexion",
            "wrist_deviation",
        )
    ],
    *[
        f"{side}_{name}"
        for side in ("left", "right")
        for name in ("hip_flexion", "hip_abduction", "hip_rotation", "knee", "ankle_flexion", "ankle_inversion")
    ],
]


@pytest.fixture(scope="module")
def humanoid() -> mujoco.MjModel:
    return load_model(HUMANOID)


def test_humanoid_degrees_of_freedom(humanoid):
    hinges = [
        mujoco.mj_id2name(humanoid, mujoco.mjtObj.mjOBJ_JOINT, j)
        for j in range(humanoid.njnt)
        if humanoid.jnt_type[j] == HINGE
    ]
    assert sorted(hinges) == sorted(HINGE_DOF)
    assert humanoid.jnt_type[0] == FREE and humanoid.jnt_bodyid[0] == humanoid.body("pelvis").id
    assert humanoid.njnt == len(HINGE_DOF) + 1 and humanoid.nq == 7 + len(HINGE_DOF)


def test_humanoid_ranges_contain_the_rest_pose(humanoid):
    hinge = humanoid.jnt_type == HINGE
    assert np.all(humanoid.jnt_limited[hinge])
    low, high = humanoid.jnt_range[hinge].T
    assert np.all(low <= 0.0) and np.all(high >= 0.0) and np.all(high > low)


def test_humanoid_every_hinge_has_a_position_actuator_over_its_range(humanoid):
    assert humanoid.nu == int(np.sum(humanoid.jnt_type == HINGE))
    driven = set()
    for a in range(humanoid.nu):
        joint = humanoid.actuator_trnid[a, 0]
        driven.add(int(joint))
        assert humanoid.actuator_gainprm[a, 0] > 0 and humanoid.actuator_biasprm[a, 1] < 0  # servo
        np.testing.assert_allclose(humanoid.actuator_ctrlrange[a], humanoid.jnt_range[joint], atol=1e-12)
        assert humanoid.actuator_forcelimited[a] and humanoid.actuator_forcerange[a, 1] > 0
    assert driven == set(np.flatnonzero(humanoid.jnt_type == HINGE).tolist())


def test_humanoid_rest_pose_stands_on_the_floor(humanoid):
    data = mujoco.MjData(humanoid)
    mujoco.mj_forward(humanoid, data)
    feet = {humanoid.body(f"{side}_foot").id for side in ("left", "right")}
    foot_bottoms = [lowest_point_z(humanoid, data, g) for g in range(humanoid.ngeom) if humanoid.geom_bodyid[g] in feet]
    assert foot_bottoms and max(abs(z) for z in foot_bottoms) < 2e-3  # [m]
    others = [
        lowest_point_z(humanoid, data, g) for g in range(humanoid.ngeom) if humanoid.geom_bodyid[g] not in feet | {0}
    ]
    assert min(others) > 0.05  # [m] only the feet touch the floor
    for site in ("left_heel", "left_toe", "right_heel", "right_toe"):
        assert abs(data.site(site).xpos[2]) < 1e-9
    assert 1.70 <= data.site("head_top").xpos[2] <= 1.80  # [m]
    assert 0.95 <= data.body("pelvis").xpos[2] <= 1.0  # [m]
    assert 70.0 <= humanoid.body_subtreemass[humanoid.body("pelvis").id] <= 75.0  # [kg]


def test_humanoid_rest_pose_is_a_t_pose_facing_x(humanoid):
    data = mujoco.MjData(humanoid)
    mujoco.mj_forward(humanoid, data)
    left, right = data.site("left_hand_site").xpos, data.site("right_hand_site").xpos
    shoulder = data.body("left_upper_arm").xpos
    assert left[1] > 0.6 and right[1] < -0.6  # [m] left is +Y
    assert abs(left[2] - shoulder[2]) < 0.03 and abs(right[2] - shoulder[2]) < 0.03  # arms level
    assert data.site("left_toe").xpos[0] > data.site("left_heel").xpos[0] + 0.2  # toes +X


def test_humanoid_stands_holding_its_rest_pose(humanoid):
    data = mujoco.MjData(humanoid)
    mujoco.mj_forward(humanoid, data)
    hinge_qpos = humanoid.jnt_qposadr[humanoid.actuator_trnid[:, 0]]
    data.ctrl[:] = humanoid.qpos0[hinge_qpos]
    start = data.body("pelvis").xpos[2]
    for _ in range(int(round(1.0 / humanoid.opt.timestep))):
        mujoco.mj_step(humanoid, data)
    assert np.all(np.isfinite(data.qpos))
    assert abs(data.body("pelvis").xpos[2] - start) < 0.05  # [m] after 1 s
    assert data.site("head_top").xpos[2] > 1.65  # [m] upright, not folded


def lowest_point_z(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> float:
    """World z [m] of the lowest point of a box, capsule, sphere or cylinder geom."""
    rot = data.geom_xmat[geom].reshape(3, 3)
    size = model.geom_size[geom]
    gtype = mujoco.mjtGeom(int(model.geom_type[geom]))
    if gtype == mujoco.mjtGeom.mjGEOM_BOX:
        return float(data.geom_xpos[geom][2] - np.abs(rot[2]) @ size)
    if gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
        return float(data.geom_xpos[geom][2] - size[0])
    if gtype in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
        axis_drop = abs(rot[2, 2]) * size[1]
        radius_drop = size[0] if gtype == mujoco.mjtGeom.mjGEOM_CAPSULE else size[0] * np.hypot(rot[2, 0], rot[2, 1])
        return float(data.geom_xpos[geom][2] - axis_drop - radius_drop)
    raise AssertionError(f"geom type {gtype} not handled")


def test_tree_walks_of_the_bundled_humanoid():
    # skeletons/humanoid.xml: world > pelvis > left_thigh > left_shin > left_foot, and the
    # lumbar > chest > neck > head trunk beside the legs.
    tree = compile_mjcf(default_target_path())

    def names(ids):
        return [tree.body_names[b] for b in ids]

    foot, thigh = tree.body("left_foot"), tree.body("left_thigh")
    assert names(tree.chain_to_world(foot)) == ["left_foot", "left_shin", "left_thigh", "pelvis", "world"]
    assert names(tree.ancestors(foot)) == ["left_shin", "left_thigh", "pelvis", "world"]  # itself excluded
    assert tree.ancestors(0) == [] and tree.chain_to_world(0) == [0]
    assert names(tree.subtree(thigh)) == ["left_thigh", "left_shin", "left_foot"]
    assert names(tree.children(tree.body("chest"))) == ["neck", "left_clavicle", "right_clavicle"]
    assert tree.depths()[foot] == 4 and tree.depths()[0] == 0
    assert tree.is_ancestor(thigh, foot) and tree.is_ancestor(foot, foot) and tree.is_ancestor(0, foot)
    assert not tree.is_ancestor(foot, thigh) and not tree.is_ancestor(tree.body("right_thigh"), foot)
    mask = tree.subtree_mask()
    assert list(np.flatnonzero(mask[:, thigh])) == list(tree.subtree(thigh))
    assert all(mask[b, 0] for b in range(tree.num_bodies))  # everything hangs from the world
