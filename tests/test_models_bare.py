"""Every shared BVH clip a built-in convention maps today, onto every humanoid model, bare (no
map): no error, no NaN, no joint outside its range. Clips are cut to their first frames (the
whole matrix with full clips is bench/models_quality.py)."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from retarget.errors import JointMapError
from retarget.io import load_clip
from retarget.jointmap import load_target_map, resolve_source_map
from retarget.mjcf import KinematicTree, joint_limit_excess, prepare_target
from retarget.pipeline import RunOptions, retarget_motion
from retarget.skeleton import Motion

from robot_models import BUNDLED, ROBOTS, require

FRAMES = 40


def first_frames(motion: Motion, frames: int) -> Motion:
    lt = None if motion.local_translations is None else motion.local_translations[:frames]
    return Motion(skeleton=motion.skeleton, fps=motion.fps, root_translation=motion.root_translation[:frames],
                  local_rotations=motion.local_rotations[:frames], local_translations=lt)


@pytest.mark.parametrize("name", [*BUNDLED, *ROBOTS])
def test_every_mapped_clip_onto_the_model(name, shared_dir):
    path = require(name)
    model, _ = prepare_target(path)
    tree = KinematicTree.from_model(model, str(path.resolve()), hashlib.sha256(path.read_bytes()).hexdigest())
    target_map = load_target_map(tree, None, model)
    ran = 0
    for clip_path in sorted((shared_dir / "mocap" / "bvh").glob("*.bvh")):
        clip = load_clip(clip_path)
        try:
            source_map = resolve_source_map(clip.skeleton.names)
        except JointMapError:
            continue  # no built-in convention maps it (yet)
        out = retarget_motion(first_frames(clip.motion, FRAMES), source_map, tree, target_map, model,
                              RunOptions(), str(clip_path))
        qpos = out.result.qpos
        assert np.all(np.isfinite(qpos)), clip_path.name
        excess = joint_limit_excess(tree, qpos)
        assert excess.max() <= 1e-9, (clip_path.name, tree.joint_names[int(np.argmax(excess.max(axis=0)))])
        ran += 1
    assert ran >= 5  # the CMU, Mixamo, Biovision, Bandai and LAFAN clips map today
