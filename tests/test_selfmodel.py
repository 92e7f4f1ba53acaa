"""A skeleton compiled as its own MuJoCo model reproduces its FK exactly."""

from __future__ import annotations

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from retarget.kinematics import forward_kinematics
from retarget.mjcf import BALL, FREE
from retarget.mjcf import forward_kinematics as tree_fk
from retarget.selfmodel import motion_to_qpos, qpos_to_motion, skeleton_tree
from retarget.skeleton import Motion, Skeleton


def random_motion(frames: int = 7, seed: int = 3) -> Motion:
    skel = Skeleton(
        names=("Hips", "Spine", "Head", "Head_end", "LeftUpLeg", "LeftLeg", "LeftLeg_end"),
        parents=[-1, 0, 1, 2, 0, 4, 5],
        offsets=[[0, 0, 0], [0, 0, 0.2], [0.02, 0, 0.3], [0, 0, 0.1], [0, 0.1, -0.05], [0, 0, -0.45], [0, 0, -0.4]],
        end_site=[False, False, False, True, False, False, True],
    )
    rng = np.random.default_rng(seed)
    rot = Rotation.random(frames * 7, random_state=seed).as_quat(scalar_first=True).reshape(frames, 7, 4)
    rot[:, [3, 6]] = [1, 0, 0, 0]
    return Motion(skeleton=skel, fps=30, root_translation=rng.normal(size=(frames, 3)), local_rotations=rot)


def test_self_model_fk_equals_skeleton_fk_and_mujoco():
    motion = random_motion()
    model, tree = skeleton_tree(motion.skeleton)
    assert [int(t) for t in tree.jnt_type] == [FREE, BALL, BALL, BALL, BALL]
    qpos = motion_to_qpos(motion, tree)
    expected, _ = forward_kinematics(motion)
    xpos, _ = tree_fk(tree, qpos)
    bodies = [tree.body(n) for n in motion.skeleton.names]
    np.testing.assert_allclose(xpos[:, bodies], expected, atol=1e-12)
    data = mujoco.MjData(model)
    data.qpos[:] = qpos[2]
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(data.xpos[bodies], expected[2], atol=1e-9)


def test_qpos_to_motion_round_trips():
    motion = random_motion(seed=11)
    _, tree = skeleton_tree(motion.skeleton)
    back = qpos_to_motion(motion_to_qpos(motion, tree), tree, motion)
    np.testing.assert_allclose(back.root_translation, motion.root_translation, atol=1e-12)
    dots = np.abs(np.sum(back.local_rotations * motion.local_rotations, axis=-1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-12)
