"""Batched forward kinematics of a source `Motion` (all frames at once)."""

from __future__ import annotations

import numpy as np

from .conventions import matrix_to_quat, quat_to_matrix
from .skeleton import Motion


def forward_kinematics_matrices(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """World positions (F, J, 3) [m] and rotation matrices (F, J, 3, 3) of every joint."""
    skel = motion.skeleton
    local_r = quat_to_matrix(motion.local_rotations)
    offsets = motion.offsets_per_frame()
    f, j = local_r.shape[:2]
    world_r = np.empty_like(local_r)
    world_p = np.empty((f, j, 3))
    for k in range(j):
        parent = skel.parents[k]
        if parent < 0:
            world_r[:, k] = local_r[:, k]
            world_p[:, k] = motion.root_translation
        else:
            world_r[:, k] = world_r[:, parent] @ local_r[:, k]
            world_p[:, k] = world_p[:, parent] + np.einsum("fab,fb->fa", world_r[:, parent], offsets[:, k])
    return world_p, world_r


def forward_kinematics(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """World positions (F, J, 3) [m] and rotations (F, J, 4) (w,x,y,z) of every joint."""
    world_p, world_r = forward_kinematics_matrices(motion)
    return world_p, matrix_to_quat(world_r)
