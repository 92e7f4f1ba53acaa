"""Temporal coherence: reference-frame detection and the frame-to-frame joint-step limit."""

from __future__ import annotations

import numpy as np
import pytest

from retarget.coherence import (
    joint_step_allowance,
    largest_joint_turns,
    leading_reference_frame,
    leg_bodies,
    source_steps,
    without_first_frame,
)
from retarget.io import load_clip
from retarget.mjcf import HINGE, SLIDE, compile_mjcf
from retarget.resources import sample_path, skeleton_path


def test_cmu_t_pose_frame_is_detected_and_dropped(repo_dir):
    motion = load_clip(sample_path()).motion
    assert leading_reference_frame(motion)
    trimmed = without_first_frame(motion)
    assert trimmed.num_frames == motion.num_frames - 1 and not leading_reference_frame(trimmed)
    assert not leading_reference_frame(load_clip(repo_dir / "tests/data/mixamo_free_lf.bvh").motion)


def test_joint_step_allowance_follows_the_source_and_caps_the_rest():
    source = np.zeros((3, 2))
    source[1, 0] = 1.0  # the source itself turns joint 0 by 1 rad between frames 1 and 2
    upper = np.array([False, True])
    allowed = joint_step_allowance(source, 120.0, upper)
    np.testing.assert_allclose(allowed[:, 0], [0.3, 1.0, 0.3])  # rad: leg joint, 0.3 or the source's step
    np.testing.assert_allclose(allowed[:, 1], [0.1, 0.1, 0.1])  # 12 rad/s at 120 fps off the legs
    slow = joint_step_allowance(source, 30.0, np.array([False, False]))
    np.testing.assert_allclose(slow[[0, 2]], 0.3)  # 36 rad/s at 30 fps is 1.2 rad: 0.3 still caps


def test_a_transfer_flip_the_source_does_not_make_is_not_the_sources_step():
    tree = compile_mjcf(skeleton_path())
    motion = load_clip(sample_path()).motion
    motion = without_first_frame(motion)
    turns = largest_joint_turns(motion)
    transfer = np.tile(tree.qpos0, (motion.num_frames, 1))
    adr = tree.jnt_qposadr[tree.joint("left_ankle_inversion")]
    col = list(tree.jnt_qposadr[np.isin(tree.jnt_type, (HINGE, SLIDE))]).index(adr)
    transfer[100:, adr] = 1.5  # a decomposition flip at frame 100
    steps = source_steps(tree, transfer, motion)
    assert turns[99] < 0.1  # rad: the source barely moves there
    assert steps[99, col] == pytest.approx(2.0 * turns[99], abs=1e-12)
    assert np.count_nonzero(steps) == 1


def test_leg_bodies_are_the_paths_to_the_feet():
    tree = compile_mjcf(skeleton_path())
    legs = leg_bodies(tree, [tree.body("left_foot"), tree.body("right_foot")])
    names = {tree.body_names[b] for b in legs}
    assert {"pelvis", "left_thigh", "left_shin", "left_foot", "right_foot"} <= names
    assert not names & {"head", "left_upper_arm", "left_hand", "chest"}
