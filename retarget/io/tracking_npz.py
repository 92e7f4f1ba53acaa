"""Robot motion as an NPZ for motion-tracking training (the layout of BeyondMimic-style trainers).

Keys (F frames, H hinge/slide joints in qpos order, B bodies of the model without the world):
    fps            (1,) frame rate [1/s]
    joint_pos      (F, H) joint values [rad or m]
    joint_vel      (F, H) their time derivatives [rad/s or m/s] (central differences)
    body_pos_w     (F, B, 3) body frame origins, world [m], Z up
    body_quat_w    (F, B, 4) body orientations, world, (w, x, y, z)
    body_lin_vel_w (F, B, 3) origin velocities, world [m/s]
    body_ang_vel_w (F, B, 3) angular velocities, world [rad/s]
    joint_names    (H,) str, body_names (B,) str: what the columns and rows are.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from scipy.spatial.transform import Rotation

from ..atomic import atomic_write
from ..mjcf import HINGE, SLIDE, KinematicTree, forward_kinematics


def tracking_arrays(tree: KinematicTree, qpos: np.ndarray, fps: float) -> dict[str, np.ndarray]:
    """The arrays of the layout above for a joint trajectory qpos (F, nq) at `fps`."""
    qpos = np.asarray(qpos, float)
    joints = [j for j in range(len(tree.jnt_type)) if tree.jnt_type[j] in (HINGE, SLIDE)]
    joints.sort(key=lambda j: int(tree.jnt_qposadr[j]))
    joint_pos = qpos[:, [int(tree.jnt_qposadr[j]) for j in joints]]
    xpos, xquat = forward_kinematics(tree, qpos)
    xpos, xquat = xpos[:, 1:], xquat[:, 1:]
    frames = qpos.shape[0]
    dt = 1.0 / fps
    if frames > 1:
        joint_vel = np.gradient(joint_pos, dt, axis=0)
        lin_vel = np.gradient(xpos, dt, axis=0)
        ang_vel = _angular_velocity(xquat, dt)
    else:
        joint_vel, lin_vel, ang_vel = np.zeros_like(joint_pos), np.zeros_like(xpos), np.zeros_like(xpos)
    return {
        "fps": np.array([fps], float),
        "joint_pos": joint_pos,
        "joint_vel": joint_vel,
        "body_pos_w": xpos,
        "body_quat_w": xquat,
        "body_lin_vel_w": lin_vel,
        "body_ang_vel_w": ang_vel,
        "joint_names": np.array([tree.joint_names[j] for j in joints], dtype=str),
        "body_names": np.array(tree.body_names[1:], dtype=str),
    }


def _angular_velocity(quat: np.ndarray, dt: float) -> np.ndarray:
    """(F, B, 3) world angular velocity from world orientations (F, B, 4) (w, x, y, z):
    central differences inside, one-sided at the ends."""
    frames, bodies = quat.shape[:2]
    rot = Rotation.from_quat(quat.reshape(-1, 4), scalar_first=True)
    flat = np.arange(frames * bodies).reshape(frames, bodies)
    ahead = np.minimum(np.arange(frames) + 1, frames - 1)
    behind = np.maximum(np.arange(frames) - 1, 0)
    span = (ahead - behind) * dt
    delta = rot[flat[ahead].ravel()] * rot[flat[behind].ravel()].inv()
    return delta.as_rotvec().reshape(frames, bodies, 3) / span[:, None, None]


def save_tracking_npz(path: str | Path, tree: KinematicTree, qpos: np.ndarray, fps: float) -> None:
    """Write the tracking layout to `path` atomically."""
    arrays: dict[str, Any] = tracking_arrays(tree, qpos, fps)

    def write(stream: BinaryIO) -> None:
        np.savez(stream, **arrays)

    atomic_write(path, write)
