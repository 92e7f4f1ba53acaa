"""Loading a target the way `run` and `validate` do: free joint added, turned upright, URDF, floor."""

from __future__ import annotations

import struct

import mujoco
import numpy as np
import pytest

from retarget.errors import ModelError
from retarget.mjcf import FREE, compile_mjcf, detect_up_axis, forward_kinematics, prepare_target
from retarget.resources import skeleton_path

HUMANOID = skeleton_path("humanoid.xml")


def without_free_joint(tmp_path):
    path = tmp_path / "fixed.xml"
    path.write_text(HUMANOID.read_text().replace('<freejoint name="root"/>', ""))
    return path


def test_a_model_without_free_joint_gets_one(tmp_path):
    path = without_free_joint(tmp_path)
    assert mujoco.MjModel.from_xml_path(str(path)).nq == 33  # 33 hinges, nothing else
    model, prep = prepare_target(path)
    assert prep.free_joint_added and prep.root_body == "pelvis"
    assert model.nq == 40 and model.jnt_type[0] == FREE and model.jnt_bodyid[0] == 1
    # qpos0 of the new joint is the body's pose in the file: pelvis at 0.97 m.
    np.testing.assert_allclose(model.qpos0[:7], [0, 0, 0.97, 1, 0, 0, 0], atol=1e-12)


def test_the_free_joint_model_retargets(tmp_path):
    # Issue 11: this failed with "unknown base body (index 16) 'left_foot'; valid: world".
    from retarget.pipeline import RunOptions, retarget_clip
    from retarget.resources import sample_path

    run = retarget_clip(sample_path(), RunOptions(target=str(without_free_joint(tmp_path))))
    assert run.summary.target.free_joint_added is True
    assert np.all(np.isfinite(run.result.qpos)) and run.result.qpos.shape[1] == 40
    from retarget.summary import format_summary

    assert "added a free joint on 'pelvis'" in format_summary(run.summary, [])


def y_up_copy(tmp_path):
    # The same humanoid built standing along +Y: its root turned -90 deg about X.
    path = tmp_path / "yup.xml"
    text = HUMANOID.read_text().replace(
        '<body name="pelvis" pos="0 0 0.97">', '<body name="pelvis" pos="0 0.97 0" quat="0.70710678 -0.70710678 0 0">'
    )
    path.write_text(text)
    return path


def test_y_up_rest_pose_is_detected_and_turned_upright(tmp_path):
    path = y_up_copy(tmp_path)
    raw = mujoco.MjModel.from_xml_path(str(path))
    assert detect_up_axis(raw) == "+Y"
    model, prep = prepare_target(path)
    assert prep.up_axis == "+Y" and prep.detected and prep.rotated
    upright = compile_mjcf(path)
    original = compile_mjcf(HUMANOID)
    # Upright, the rest pose is the Z-up humanoid's to rounding.
    got, _ = forward_kinematics(upright, upright.qpos0[None])
    want, _ = forward_kinematics(original, original.qpos0[None])
    np.testing.assert_allclose(got, want, atol=1e-6)


def test_up_axis_given(tmp_path):
    model, prep = prepare_target(HUMANOID, up="+Z")
    assert not prep.detected and not prep.rotated
    with pytest.raises(Exception, match="unknown target up axis"):
        prepare_target(HUMANOID, up="up")


def test_floor_added_only_when_missing(tmp_path):
    _, prep = prepare_target(HUMANOID, floor=True)
    assert not prep.floor_added  # humanoid.xml has its floor
    path = tmp_path / "nofloor.xml"
    line = '<geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="2"/>'
    assert line in HUMANOID.read_text()
    path.write_text(HUMANOID.read_text().replace(line, ""))
    model, prep = prepare_target(path, floor=True)
    assert prep.floor_added
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "retarget_floor")
    assert model.geom_type[floor] == mujoco.mjtGeom.mjGEOM_PLANE and model.geom_bodyid[floor] == 0


def binary_stl(path, size):
    """A box of the given half sizes [m] as binary STL (12 triangles)."""
    x, y, z = size
    v = np.array([[sx * x, sy * y, sz * z] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    faces = [
        (0, 1, 3),
        (0, 3, 2),
        (4, 6, 7),
        (4, 7, 5),
        (0, 4, 5),
        (0, 5, 1),
        (2, 3, 7),
        (2, 7, 6),
        (0, 2, 6),
        (0, 6, 4),
        (1, 5, 7),
        (1, 7, 3),
    ]
    data = bytearray(80) + struct.pack("<I", len(faces))
    for a, b, c in faces:
        normal = np.cross(v[b] - v[a], v[c] - v[a])
        data += struct.pack("<12fH", *normal, *v[a], *v[b], *v[c], 0)
    path.write_bytes(bytes(data))


def test_urdf_target_with_meshes_in_a_subfolder(tmp_path):
    (tmp_path / "robot" / "meshes").mkdir(parents=True)
    binary_stl(tmp_path / "robot" / "meshes" / "foot.stl", (0.1, 0.05, 0.02))

    def link(name, mass=1.0, mesh=False):
        shape = (
            '<mesh filename="package://robot/meshes/foot.stl"/>' if mesh else '<cylinder radius="0.04" length="0.3"/>'
        )
        return (
            f'<link name="{name}"><inertial><mass value="{mass}"/><inertia ixx="0.01" iyy="0.01" izz="0.01" '
            f'ixy="0" ixz="0" iyz="0"/></inertial><collision><geometry>{shape}</geometry></collision></link>'
        )

    def joint(name, parent, child, xyz):
        return (
            f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>'
        )

    parts = [link("base")]
    for side, y in (("left", 0.1), ("right", -0.1)):
        parts += [
            link(f"{side}_thigh"),
            link(f"{side}_shin"),
            link(f"{side}_foot", mesh=True),
            joint(f"{side}_hip", "base", f"{side}_thigh", f"0 {y} 0"),
            joint(f"{side}_knee", f"{side}_thigh", f"{side}_shin", "0 0 -0.4"),
            joint(f"{side}_ankle", f"{side}_shin", f"{side}_foot", "0 0 -0.4"),
        ]
    urdf = tmp_path / "robot" / "robot.urdf"
    urdf.write_text('<robot name="walker">' + "".join(parts) + "</robot>")
    model, prep = prepare_target(urdf)
    assert prep.file_format == "urdf" and prep.free_joint_added and prep.root_body == "base"
    feet = [g for g in range(model.ngeom) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
    assert len(feet) == 2 and model.nmesh == 1  # one STL, found in robot/meshes/, used by both feet
    tree = compile_mjcf(urdf)
    from retarget.jointmap import load_target_map

    roles = load_target_map(tree, model=model).roles
    assert roles["left_ankle"] == "left_foot" and roles["right_knee"] == "right_shin" and roles["pelvis"] == "base"


def test_unreadable_model_names_the_file(tmp_path):
    path = tmp_path / "broken.xml"
    path.write_text("<mujoco><worldbody><body></mujoco>")
    with pytest.raises(ModelError, match="broken.xml"):
        prepare_target(path)


def test_dm_control_walker_without_free_joint_lying_along_y():
    # dm_control's locomotion CMU humanoid: no free joint (added in Python), built along +Y.
    from robot_models import require

    path = require("humanoid_CMU_V2020")
    model, prep = prepare_target(path)
    assert prep.free_joint_added and prep.up_axis == "+Y" and prep.rotated
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    head = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "head")
    foot = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "lfoot")
    # Upright: the head is ~1.4 m above the ankle (CMU subject proportions), not beside it.
    assert data.xpos[head, 2] - data.xpos[foot, 2] > 1.2
