"""`retarget cleanup`: feet planted on the clip's own skeleton, layout kept."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from retarget.cleanup import cleanup_file, cleanup_motion
from retarget.io.bvh import load_bvh, save_bvh_clip
from retarget.kinematics import forward_kinematics
from retarget.resources import sample_path

FRAMES = 480  # 4 s of the CMU sample: keeps the ball-joint solve short


@pytest.fixture(scope="module")
def drifting_clip(tmp_path_factory):
    """The CMU sample's first seconds with a slow horizontal sway of the whole body added, so
    the feet slide through every contact phase."""
    clip = load_bvh(sample_path())
    motion = clip.motion
    keep = slice(1, FRAMES + 1)  # frame 0 is CMU's added T-pose
    t = np.arange(FRAMES) / motion.fps
    sway = np.stack([0.06 * np.sin(2 * np.pi * 0.5 * t), 0.04 * np.sin(2 * np.pi * 0.3 * t), 0 * t], axis=1)
    motion = replace(
        motion, root_translation=motion.root_translation[keep] + sway, local_rotations=motion.local_rotations[keep]
    )
    path = tmp_path_factory.mktemp("cleanup") / "drift.bvh"
    save_bvh_clip(path, replace(clip, motion=motion))
    return load_bvh(path)


def test_cleanup_lowers_skate_at_least_tenfold(drifting_clip, tmp_path):
    out = cleanup_file(drifting_clip.path, tmp_path / "clean.bvh")
    for side, skate in out.summary["cleanup"].items():
        assert skate["skate_before_cm_s"] > 2.0, side
        assert skate["skate_after_cm_s"] * 10 <= skate["skate_before_cm_s"], (side, skate)


def test_cleanup_keeps_layout_units_and_the_upper_body(drifting_clip, tmp_path):
    out_path = tmp_path / "clean.bvh"
    cleanup_file(drifting_clip.path, out_path)
    cleaned = load_bvh(out_path)
    assert cleaned.skeleton.names == drifting_clip.skeleton.names
    assert cleaned.channels == drifting_clip.channels
    assert cleaned.scale_m == pytest.approx(drifting_clip.scale_m) and cleaned.up_axis == drifting_clip.up_axis
    assert cleaned.motion.num_frames == drifting_clip.motion.num_frames
    names = drifting_clip.skeleton.names
    arm = [names.index(n) for n in ("LeftArm", "LeftForeArm", "RightArm", "Neck", "Head")]
    dots = np.abs(np.sum(cleaned.motion.local_rotations[:, arm] * drifting_clip.motion.local_rotations[:, arm], -1))
    assert np.degrees(2 * np.arccos(np.clip(dots, -1, 1))).max() < 1e-3  # upper body untouched


def test_cleanup_of_a_clean_clip_changes_little(tmp_path):
    clip = load_bvh(sample_path())
    clip = replace(
        clip,
        motion=replace(
            clip.motion,
            root_translation=clip.motion.root_translation[1:241],
            local_rotations=clip.motion.local_rotations[1:241],
        ),
    )
    out = cleanup_motion(clip)
    before, _ = forward_kinematics(clip.motion)
    after, _ = forward_kinematics(out.motion)
    hips = clip.skeleton.index("Hips")
    assert np.median(np.linalg.norm(after[:, hips] - before[:, hips], axis=1)) < 0.01  # [m]
