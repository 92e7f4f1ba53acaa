"""Roles mapped on both sides: which source joint and which target body play each role.

Joint maps (`retarget.jointmap`) name, per role, a source joint and a target body. Scaling and
rotation transfer only use the roles present in both maps; this module pairs them up and
measures the rest poses they are compared in.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from typing import Protocol

import numpy as np

from .errors import JointMapError
from .mjcf import KinematicTree
from .mjcf import forward_kinematics as tree_fk
from .skeleton import Motion, Skeleton

#: Trunk roles from the pelvis up: the preferred path when a bone leads to several mapped joints.
TRUNK_ROLES = ("pelvis", "spine", "chest", "neck", "head")


class HasRoles(Protocol):
    @property
    def roles(self) -> Mapping[str, str]: ...


@dataclass(frozen=True)
class RolePairs:
    """Roles mapped on both sides.

    joint: role -> source joint index; body: role -> target body index. Only roles whose
    source joint and target body both exist; always contains "pelvis".
    """

    joint: dict[str, int]
    body: dict[str, int]

    @property
    def roles(self) -> tuple[str, ...]:
        return tuple(self.joint)

    def role_of_joint(self) -> dict[int, str]:
        return {j: r for r, j in self.joint.items()}


def pair_roles(skeleton: Skeleton, source_map: HasRoles, tree: KinematicTree, target_map: HasRoles) -> RolePairs:
    """Pair the roles of `source_map` (role -> joint name) and `target_map` (role -> body name).

    Raises `JointMapError` when a named joint or body does not exist or "pelvis" is not mapped
    on both sides.
    """
    joints: dict[str, int] = {}
    bodies: dict[str, int] = {}
    for role, name in source_map.roles.items():
        if name not in skeleton.names:
            raise JointMapError(
                f"source map names joint {name!r} for role {role!r}, not in the clip", found=skeleton.names
            )
    for role, name in target_map.roles.items():
        if name not in tree.body_names[1:]:
            raise JointMapError(
                f"target map names body {name!r} for role {role!r}, not in the model", found=tree.body_names[1:]
            )
    for role, name in source_map.roles.items():
        if role in target_map.roles:
            joints[role] = skeleton.index(name)
            bodies[role] = tree.body(target_map.roles[role])
    if "pelvis" not in joints:
        raise JointMapError("role 'pelvis' must be mapped in both the source and the target map", found=sorted(joints))
    order = sorted(joints, key=lambda r: joints[r])
    return RolePairs({r: joints[r] for r in order}, {r: bodies[r] for r in order})


def rest_offsets(motion: Motion) -> np.ndarray:
    """(J, 3) bone offsets [m] of the rest pose: the skeleton's, or the clip's median per-frame
    offsets when its joints carry position channels."""
    if motion.local_translations is None:
        return np.array(motion.skeleton.offsets)
    return np.median(motion.local_translations, axis=0)


def rest_positions(skeleton: Skeleton, offsets: np.ndarray) -> np.ndarray:
    """(J, 3) world joint positions [m] with every local rotation identity, root at the origin."""
    pos = np.zeros((skeleton.num_joints, 3))
    for j in range(1, skeleton.num_joints):
        pos[j] = pos[skeleton.parents[j]] + offsets[j]
    return pos


@lru_cache(maxsize=16)
def target_rest(tree: KinematicTree) -> tuple[np.ndarray, np.ndarray]:
    """World body positions (B, 3) [m] and rotation matrices (B, 3, 3) at qpos0 (read-only).

    Cached per tree (trees compare by identity): every stage of a run asks for it.
    """
    from .conventions import quat_to_matrix

    pos, quat = tree_fk(tree, tree.qpos0[None])
    pos, rot = pos[0], quat_to_matrix(quat[0])
    pos.flags.writeable = False
    rot.flags.writeable = False
    return pos, rot
