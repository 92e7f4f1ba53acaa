"""Temporal coherence: reference-frame detection and the upper-body joint-step clamp."""

from __future__ import annotations

import numpy as np

from retarget.coherence import clamp_upper_body_steps, leading_reference_frame, without_first_frame
from retarget.io import load_clip
from retarget.mjcf import compile_mjcf
from retarget.resources import sample_path, skeleton_path


def test_cmu_t_pose_frame_is_detected_and_dropped(repo_dir):
    motion = load_clip(sample_path()).motion
    assert leading_reference_frame(motion)
    trimmed = without_first_frame(motion)
    assert trimmed.num_frames == motion.num_frames - 1 and not leading_reference_frame(trimmed)
    assert not leading_reference_frame(load_clip(repo_dir / "tests/data/mixamo_free_lf.bvh").motion)


def test_upper_body_steps_are_rate_limited_and_legs_left_alone():
    tree = compile_mjcf(skeleton_path())
    feet = [tree.body("left_foot"), tree.body("right_foot")]
    frames = 6
    qpos = np.tile(tree.qpos0, (frames, 1))
    elbow = tree.jnt_qposadr[tree.joint("left_elbow")]
    knee = tree.jnt_qposadr[tree.joint("left_knee")]
    qpos[3:, elbow] = 1.5  # the IK flipped the elbow in one frame
    qpos[3:, knee] = 1.0  # a leg joint jump must stay: it holds a planted foot
    transfer = np.tile(tree.qpos0, (frames, 1))
    out = clamp_upper_body_steps(tree, qpos, transfer, fps=30.0, foot_bodies=feet)
    np.testing.assert_allclose(np.diff(out[:, elbow]), [0.0, 0.0, 0.3, 0.3, 0.3], atol=1e-12)
    np.testing.assert_array_equal(out[:, knee], qpos[:, knee])
    # A source that moves fast itself is followed: the transfer's own step is allowed.
    transfer[3:, elbow] = 1.5
    fast = clamp_upper_body_steps(tree, qpos, transfer, fps=30.0, foot_bodies=feet)
    np.testing.assert_array_equal(fast[:, elbow], qpos[:, elbow])
