"""Effector targets: reach clamping, floor lifting, link limits, planted/swing bookkeeping."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from retarget.effectors import clamp_reach, joints_between, lift_above_floor, limb_reach, reported_effectors
from retarget.ik import Effector
from retarget.jointmap import load_target_map
from retarget.mjcf import compile_mjcf
from retarget.resources import skeleton_path


def test_clamp_reach_pulls_far_goals_in_along_the_line():
    anchors = np.zeros((3, 3))
    targets = np.array([[0.5, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 0.0]])
    out = clamp_reach(targets, anchors, 1.0)
    np.testing.assert_allclose(out, [[0.5, 0, 0], [0, 1.0, 0], [0, 0, 0]], atol=1e-12)


def test_lift_above_floor_raises_only_dipping_feet():
    outline = np.array([[0.15, 0.0, -0.08], [-0.05, 0.0, -0.08]])  # toe and heel below the ankle
    pos = np.array([[0.0, 0.0, 0.08], [0.0, 0.0, 0.20], [0.0, 0.0, 0.08]])
    quat = Rotation.from_euler("y", [[0.0], [0.0], [0.5]]).as_quat(scalar_first=True)  # last: toe down
    lifted = lift_above_floor(pos, quat, outline)
    np.testing.assert_allclose(lifted[:2], pos[:2], atol=1e-12)
    toe = Rotation.from_euler("y", 0.5).apply(outline[0])
    np.testing.assert_allclose(lifted[2, 2], -toe[2], atol=1e-12)  # the toe now touches z = 0


def test_link_limits_and_reach_on_the_bundled_humanoid():
    tree = compile_mjcf(skeleton_path())
    target_map = load_target_map(tree)
    roles = target_map.roles
    # Hip 3 + knee 1 + ankle 2 hinges from the foot up to the thigh; arm 3 + 1 + 2.
    assert joints_between(tree, tree.body(roles["left_ankle"]), tree.body(roles["left_hip"])) == 6
    assert joints_between(tree, tree.body(roles["right_wrist"]), tree.body(roles["right_shoulder"])) == 6
    straight = limb_reach(tree, target_map, ("left_hip", "left_knee", "left_ankle"), {})
    bent = limb_reach(tree, target_map, ("left_hip", "left_knee", "left_ankle"), {"left_knee": (np.radians(5), 2.6)})
    assert 0.80 < straight < 0.90 and 0.0 < straight - bent < 0.002  # a 5 degree bend loses < 2 mm


def test_reported_effectors_merge_swing_and_planted_columns():
    effectors = [
        Effector("left_foot", "a"),
        Effector("right_foot", "b"),
        Effector("pelvis", "c"),
        Effector("left_foot_planted", "a"),
        Effector("right_foot_planted", "b"),
    ]
    error = np.array([[0.1, 0.2, 0.3, 0.0, 0.0], [0.0, 0.2, 0.3, 0.4, 0.0]])
    targets = np.arange(30, dtype=float).reshape(2, 5, 3)
    active = np.array([[True, True, True, False, False], [False, True, True, True, False]])
    names, merged, merged_targets = reported_effectors(effectors, error, targets, active)
    assert names == ["left_foot", "right_foot", "pelvis"]
    np.testing.assert_allclose(merged, [[0.1, 0.2, 0.3], [0.4, 0.2, 0.3]])
    np.testing.assert_allclose(merged_targets[1, 0], targets[1, 3])


OCTAHEDRON_FOOT = """
<mujoco>
  <asset><mesh name="sole" vertex="0.05 0 0  -0.05 0 0  0 0.05 0  0 -0.05 0  0 0 0.05  0 0 -0.05"/></asset>
  <worldbody>
    <body name="foot" pos="0 0 0.3">
      <freejoint/>
      <geom type="mesh" mesh="sole" euler="45 35 0"/>
    </body>
  </worldbody>
</mujoco>
"""


def test_a_mesh_sole_stands_on_its_lowest_vertex_not_its_bounding_box(tmp_path):
    # An octahedron turned about two axes: the corners of its bounding box reach well below its
    # lowest vertex (Apollo's foot meshes stood 38 mm above the floor that way).
    import mujoco

    from retarget.effectors import foot_soles, sole_heights

    path = tmp_path / "foot.xml"
    path.write_text(OCTAHEDRON_FOOT)
    tree = compile_mjcf(path)
    model = tree.model
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    start, count = model.mesh_vertadr[0], model.mesh_vertnum[0]
    world = data.geom_xpos[0] + model.mesh_vert[start : start + count] @ data.geom_xmat[0].reshape(3, 3).T
    lowest_below_body = data.xpos[1, 2] - world[:, 2].min()
    corners = (
        model.geom_aabb[0, :3]
        + model.geom_aabb[0, 3:] * np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    )
    aabb_below_body = data.xpos[1, 2] - (data.geom_xpos[0] + corners @ data.geom_xmat[0].reshape(3, 3).T)[:, 2].min()
    assert aabb_below_body - lowest_below_body > 0.01  # the box is a poor sole here
    soles = foot_soles(model, tree, [1])
    assert abs(sole_heights(soles, data.xquat[[1]])[0] - lowest_below_body) < 1e-9


def test_the_foot_is_the_body_that_carries_the_sole():
    from robot_models import robot_path

    from retarget.effectors import sole_body

    tree = compile_mjcf(skeleton_path())
    target_map = load_target_map(tree, None, tree.model)
    assert sole_body(tree, target_map, "left_ankle") == tree.body(target_map.roles["left_ankle"])
    # Apollo's ankle chain: l_ankle_ie_link (roll) -> l_foot_link (pitch, with the sole box).
    path = robot_path("apollo")
    if path is None:
        return
    tree = compile_mjcf(path)
    target_map = load_target_map(tree, None, tree.model)
    assert target_map.roles["left_ankle"] == "l_ankle_ie_link"
    assert tree.body_names[sole_body(tree, target_map, "left_ankle")] == "l_foot_link"
