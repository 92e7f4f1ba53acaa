"""Temporal coherence: reference-frame detection and the frame-to-frame joint-step limit."""

from __future__ import annotations

import numpy as np

from retarget.coherence import joint_step_allowance, leading_reference_frame, leg_bodies, without_first_frame
from retarget.io import load_clip
from retarget.mjcf import compile_mjcf
from retarget.resources import sample_path, skeleton_path


def test_cmu_t_pose_frame_is_detected_and_dropped(repo_dir):
    motion = load_clip(sample_path()).motion
    assert leading_reference_frame(motion)
    trimmed = without_first_frame(motion)
    assert trimmed.num_frames == motion.num_frames - 1 and not leading_reference_frame(trimmed)
    assert not leading_reference_frame(load_clip(repo_dir / "tests/data/mixamo_free_lf.bvh").motion)


def test_joint_step_allowance_follows_the_source_and_caps_the_rest():
    transfer = np.zeros((4, 2))
    transfer[2:, 0] = 1.0  # the source itself turns joint 0 by 1 rad between frames 1 and 2
    upper = np.array([False, True])
    allowed = joint_step_allowance(transfer, 120.0, np.array([0, 1]), upper)
    np.testing.assert_allclose(allowed[:, 0], [0.3, 1.0, 0.3])  # rad: leg joint, 0.3 or the source's step
    np.testing.assert_allclose(allowed[:, 1], [0.1, 0.1, 0.1])  # 12 rad/s at 120 fps off the legs
    slow = joint_step_allowance(transfer, 30.0, np.array([0, 1]), np.array([False, False]))
    np.testing.assert_allclose(slow[[0, 2]], 0.3)  # 36 rad/s at 30 fps is 1.2 rad: 0.3 still caps


def test_leg_bodies_are_the_paths_to_the_feet():
    tree = compile_mjcf(skeleton_path())
    legs = leg_bodies(tree, [tree.body("left_foot"), tree.body("right_foot")])
    names = {tree.body_names[b] for b in legs}
    assert {"pelvis", "left_thigh", "left_shin", "left_foot", "right_foot"} <= names
    assert not names & {"head", "left_upper_arm", "left_hand", "chest"}

