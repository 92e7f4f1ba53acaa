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
    effectors = [Effector("left_foot", "a"), Effector("right_foot", "b"), Effector("pelvis", "c"),
                 Effector("left_foot_planted", "a"), Effector("right_foot_planted", "b")]
    error = np.array([[0.1, 0.2, 0.3, 0.0, 0.0], [0.0, 0.2, 0.3, 0.4, 0.0]])
    targets = np.arange(30, dtype=float).reshape(2, 5, 3)
    active = np.array([[True, True, True, False, False], [False, True, True, True, False]])
    names, merged, merged_targets = reported_effectors(effectors, error, targets, active)
    assert names == ["left_foot", "right_foot", "pelvis"]
    np.testing.assert_allclose(merged, [[0.1, 0.2, 0.3], [0.4, 0.2, 0.3]])
    np.testing.assert_allclose(merged_targets[1, 0], targets[1, 3])
