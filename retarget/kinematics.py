"""Batched forward kinematics of a source `Motion` (all frames at once)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .conventions import matrix_to_quat, quat_to_matrix
from .skeleton import Motion


def forward_kinematics_matrices(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """World positions (F, J, 3) [m] and rotation matrices (F, J, 3, 3) of every joint."""
    return _world_pose(motion, range(motion.skeleton.num_joints))


def joint_positions(motion: Motion, joints: Sequence[int]) -> np.ndarray:
    """World positions (F, len(joints), 3) [m] of `joints`, from their chains to the root only
    (the same figures as `forward_kinematics_matrices` gives for them)."""
    needed: set[int] = set()
    for j in joints:
        needed.update(motion.skeleton.chain_to_root(int(j)))
    columns = sorted(needed)
    positions, _ = _world_pose(motion, columns)
    where = {j: i for i, j in enumerate(columns)}
    return positions[:, [where[int(j)] for j in joints]]


def _world_pose(motion: Motion, joints: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
    """World positions (F, K, 3) and rotations (F, K, 3, 3) of `joints` (ascending, each with
    its parent among them)."""
    skel = motion.skeleton
    joints = list(joints)
    every = len(joints) == skel.num_joints
    local_r = quat_to_matrix(motion.local_rotations if every else motion.local_rotations[:, joints])
    offsets = motion.offsets_per_frame()
    column = {j: i for i, j in enumerate(joints)}
    f, k_count = local_r.shape[:2]
    world_r = np.empty_like(local_r)
    world_p = np.empty((f, k_count, 3))
    for k, joint in enumerate(joints):
        parent = skel.parents[joint]
        if parent < 0:
            world_r[:, k] = local_r[:, k]
            world_p[:, k] = motion.root_translation
        else:
            p = column[parent]
            world_r[:, k] = world_r[:, p] @ local_r[:, k]
            world_p[:, k] = world_p[:, p] + np.einsum("fab,fb->fa", world_r[:, p], offsets[:, joint])
    return world_p, world_r


def forward_kinematics(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """World positions (F, J, 3) [m] and rotations (F, J, 4) (w,x,y,z) of every joint."""
    world_p, world_r = forward_kinematics_matrices(motion)
    return world_p, matrix_to_quat(world_r)
