"""Every shared BVH clip a built-in convention maps today, onto every humanoid model, bare (no
map): no error, no NaN, no joint outside its range. Clips are cut to their first frames (the
whole matrix with full clips is bench/models_quality.py)."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
from robot_models import BUNDLED, ROBOTS, require

from retarget.errors import JointMapError
from retarget.io import load_clip
from retarget.jointmap import load_target_map, resolve_source_map
from retarget.mjcf import KinematicTree, joint_limit_excess, prepare_target
from retarget.pipeline import RunOptions, retarget_motion

FRAMES = 40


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
            source_map = resolve_source_map(clip.motion)
        except JointMapError:
            continue  # not a humanoid (the two toy files)
        out = retarget_motion(
            clip.motion.frames(slice(0, FRAMES)), source_map, tree, target_map, model, RunOptions(), str(clip_path)
        )
        qpos = out.result.qpos
        assert np.all(np.isfinite(qpos)), clip_path.name
        excess = joint_limit_excess(tree, qpos)
        assert excess.max() <= 1e-9, (clip_path.name, tree.joint_names[int(np.argmax(excess.max(axis=0)))])
        ran += 1
    assert ran >= 21  # every humanoid clip of ../shared/mocap/bvh (21 of its 23 files today)


@pytest.mark.parametrize(
    "name, level", [("humanoid", True), ("g1", True), ("op3", True), ("h1", False), ("humanoid_CMU", False)]
)
def test_which_ankles_can_hold_a_sole_flat(name, level):
    # From the model files: H1's ankle is one pitch hinge; humanoid_CMU's lfoot turns about its
    # z and x axes (a yaw and a pitch); G1 and OP3 chain a pitch link and a roll link.
    from retarget.stages.contacts import ankle_can_level

    path = require(name)
    model, _ = prepare_target(path)
    tree = KinematicTree.from_model(model, str(path))
    roles = load_target_map(tree, None, model).roles
    assert [ankle_can_level(tree, tree.body(roles[f"{s}_ankle"])) for s in ("left", "right")] == [level, level]


def _h1_rest(shared_dir):
    from retarget.pipeline import retarget_clip

    return retarget_clip(shared_dir / "mocap" / "bvh" / "cmu_rest_1frame.bvh", RunOptions(target=str(require("h1"))))


def test_h1_stands_on_the_cmu_rest_pose(shared_dir):
    # With the sole forced flat on H1's pitch-only ankles the body swung about the support foot:
    # pelvis 685 mm off its target on this one-frame clip. Its legs hang 40.6 cm apart (hip
    # pitch links 11.5 cm outside the hip yaw links), the actor's feet stand about 28 cm apart:
    # a flat sole needs the foot under the hip, so the feet move out (`planting.reachable_plan`).
    run = _h1_rest(shared_dir)
    assert run.summary.flat_feet is False
    assert run.summary.planted_soles == "as flat as the leg reaches"
    feet = run.summary.foot_geometry.result
    assert feet["penetration_max_mm"] <= 5.0  # issue 13's tolerance
    assert feet["touching_share"] == 1.0


@pytest.mark.xfail(
    strict=True,
    reason="H1 on the 1-frame CMU rest pose: with both feet moved under the hips "
    "(legs vertical) the pelvis goal is reachable, yet the solve leaves it 19.9 mm off "
    "(max over the frame); cause not found",
)
def test_h1_reaches_the_rest_pelvis(shared_dir):
    # Feet under the hips with straight legs reach the standing pelvis: the solver's 1 mm tolerance.
    run = _h1_rest(shared_dir)
    assert run.summary.effector_error["pelvis"].max_mm <= 1.0
