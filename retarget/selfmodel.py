"""A source skeleton as its own MuJoCo target (used by `retarget cleanup`).

Every rotating joint becomes a body with a ball joint (the root gets a free joint), End Sites
become joint-less bodies, and each bone gets a thin capsule so the model has mass. A `Motion`
maps onto such a model's qpos exactly: free joint = root translation + rotation, each ball
joint = the local rotation quaternion (w, x, y, z).
"""

from __future__ import annotations

import mujoco
import numpy as np

from .errors import InvariantError
from .mjcf import KinematicTree
from .skeleton import Motion, Skeleton

BONE_RADIUS_M = 0.02


def skeleton_spec(skeleton: Skeleton, offsets: np.ndarray | None = None, model_name: str = "source") -> mujoco.MjSpec:
    """`skeleton` as a MuJoCo model spec: free root, ball joints, End Sites as fixed bodies.

    Bodies keep the source's joint names (MuJoCo names may hold any character but must be
    unique, as BVH names are). offsets: (J, 3) bone offsets [m] to use instead of
    `skeleton.offsets` (e.g. a clip's median per-frame offsets when its joints carry position
    channels).
    """
    offsets = skeleton.offsets if offsets is None else np.asarray(offsets, float)
    spec = mujoco.MjSpec()
    spec.modelname = model_name
    spec.option.timestep = 0.002
    spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[20, 20, 0.1], contype=1, conaffinity=1
    )
    bodies: list[mujoco.MjsBody] = []
    for j, name in enumerate(skeleton.names):
        parent = skeleton.parents[j]
        container = spec.worldbody if parent < 0 else bodies[parent]
        body = container.add_body(name=name, pos=offsets[j] if parent >= 0 else np.zeros(3))
        bodies.append(body)
        if parent < 0:
            body.add_freejoint(name=f"{name}_root")
        elif not skeleton.end_site[j]:
            body.add_joint(name=f"{name}_ball", type=mujoco.mjtJoint.mjJNT_BALL, damping=1.0)
    has_geom = np.zeros(skeleton.num_joints, dtype=bool)
    for j in range(skeleton.num_joints):
        parent = skeleton.parents[j]
        if parent >= 0 and np.linalg.norm(offsets[j]) > 1e-6:
            # The bone from the parent's origin to this joint, owned by the parent.
            bodies[parent].add_geom(
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                size=[BONE_RADIUS_M, 0, 0],
                fromto=np.concatenate([np.zeros(3), offsets[j]]),
                density=500,
                contype=0,
                conaffinity=0,
            )
            has_geom[parent] = True
    for bare in np.flatnonzero(~has_geom):
        bodies[bare].add_geom(
            type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[BONE_RADIUS_M, 0, 0], density=500, contype=0, conaffinity=0
        )
    return spec


def skeleton_tree(skeleton: Skeleton, offsets: np.ndarray | None = None) -> tuple[mujoco.MjModel, KinematicTree]:
    """Compile `skeleton_spec` and return the model and its kinematic tree."""
    model = skeleton_spec(skeleton, offsets).compile()
    return model, KinematicTree.from_model(model, model_path="", model_sha256="")


def motion_to_qpos(motion: Motion, tree: KinematicTree) -> np.ndarray:
    """(F, nq) qpos of the self model reproducing `motion` (fixed offsets assumed)."""
    skel = motion.skeleton
    qpos = np.tile(tree.qpos0, (motion.num_frames, 1))
    for j, name in enumerate(skel.names):
        if skel.end_site[j]:
            continue
        body = tree.body(name)
        joint = tree.body_jntadr[body]
        adr = tree.jnt_qposadr[joint]
        if skel.parents[j] < 0:
            qpos[:, adr : adr + 3] = motion.root_translation
            qpos[:, adr + 3 : adr + 7] = motion.local_rotations[:, j]
        else:
            qpos[:, adr : adr + 4] = motion.local_rotations[:, j]
    return qpos


def qpos_to_motion(qpos: np.ndarray, tree: KinematicTree, template: Motion) -> Motion:
    """Inverse of `motion_to_qpos`: a Motion on `template.skeleton` from self-model qpos (F, nq)."""
    qpos = np.asarray(qpos, float)
    if qpos.ndim != 2 or qpos.shape[1] != tree.nq:
        raise InvariantError("qpos", f"shape (F, {tree.nq})", f"shape {qpos.shape}")
    skel = template.skeleton
    rotations = np.tile([1.0, 0.0, 0.0, 0.0], (qpos.shape[0], skel.num_joints, 1))
    root = np.zeros((qpos.shape[0], 3))
    for j, name in enumerate(skel.names):
        if skel.end_site[j]:
            continue
        body = tree.body(name)
        adr = tree.jnt_qposadr[tree.body_jntadr[body]]
        if skel.parents[j] < 0:
            root = qpos[:, adr : adr + 3]
            quat = qpos[:, adr + 3 : adr + 7]
        else:
            quat = qpos[:, adr : adr + 4]
        rotations[:, j] = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
    return Motion(skeleton=skel, fps=template.fps, root_translation=root, local_rotations=rotations)
