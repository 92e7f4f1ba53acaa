"""What the tracker follows besides the generalised coordinates: the reference's feet in the
world, how high each foot's lowest point is, where every body is (to tell a stance contact
of the simulation from one the reference lifts), and its centre of mass (the balance task).

Per-frame values come from the kinematic pass (body poses and support points of every reference
frame); the feet's velocities and accelerations are the same Savitzky-Golay derivatives as the
joints' (dynamic check); `at(i, w)` interpolates between frames i and i + 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from ..balance import mass_centre
from .dynamic import smooth_derivatives


def centre_of_mass(model: mujoco.MjModel, xpos: np.ndarray, xmat: np.ndarray) -> np.ndarray:
    """(F, 3) world [m]: the whole body's centre of mass from the body poses xpos (F, B, 3) [m]
    and xmat (F, B, 3, 3) of a model (each body's mass sits at body_ipos in its frame)."""
    return mass_centre(xpos, xmat, model.body_ipos, model.body_mass)


@dataclass(frozen=True, eq=False)
class TaskTargets:
    """The reference at one control instant (world frame, Z up).

    foot_pos / foot_vel / foot_acc: (2, 3) origins of the left and right foot bodies [m, m/s, m/s^2].
    foot_quat: (2, 4) their orientations (w, x, y, z); foot_angvel / foot_angacc: (2, 3) world
    [rad/s, rad/s^2]. foot_low: (2,) height of each foot's lowest support point above the floor [m].
    body_pos: (B, 3) every body's origin [m]; body_mat: (B, 3, 3) its orientation.
    com_pos / com_vel / com_acc: (3,) the whole body's centre of mass [m, m/s, m/s^2].
    """

    foot_pos: np.ndarray
    foot_vel: np.ndarray
    foot_acc: np.ndarray
    foot_quat: np.ndarray
    foot_angvel: np.ndarray
    foot_angacc: np.ndarray
    foot_low: np.ndarray
    body_pos: np.ndarray
    body_mat: np.ndarray
    com_pos: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray

    @staticmethod
    def still(
        model: mujoco.MjModel,
        qpos: np.ndarray,
        feet: tuple[int, int],
        foot_low: np.ndarray,
        data: mujoco.MjData | None = None,
    ) -> TaskTargets:
        """The targets of the pose `qpos` (nq,) held still (zero velocities and accelerations);
        foot_low (2,) [m] as measured on that pose."""
        data = data or mujoco.MjData(model)
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        foot_ids = list(feet)
        zero = np.zeros((2, 3))
        return TaskTargets(
            foot_pos=data.xpos[foot_ids].copy(),
            foot_vel=zero,
            foot_acc=zero,
            foot_quat=data.xquat[foot_ids].copy(),
            foot_angvel=zero,
            foot_angacc=zero,
            foot_low=np.asarray(foot_low, float),
            body_pos=data.xpos.copy(),
            body_mat=data.xmat.reshape(-1, 3, 3).copy(),
            com_pos=model.body_mass @ data.xipos / model.body_mass.sum(),
            com_vel=np.zeros(3),
            com_acc=np.zeros(3),
        )


@dataclass(frozen=True, eq=False)
class ReferenceTasks:
    """Per-frame task targets of a reference of F frames (fields as in TaskTargets, with a
    leading frame axis); turn: (F - 1, 2, 3) each foot's rotation to the next frame, in its own
    frame [rad]."""

    foot_pos: np.ndarray
    foot_vel: np.ndarray
    foot_acc: np.ndarray
    foot_quat: np.ndarray
    foot_angvel: np.ndarray
    foot_angacc: np.ndarray
    foot_low: np.ndarray
    body_pos: np.ndarray
    body_mat: np.ndarray
    com_pos: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray
    turn: np.ndarray

    @staticmethod
    def build(
        xpos: np.ndarray,
        xmat: np.ndarray,
        foot_low: np.ndarray,
        feet: tuple[int, int],
        fps: float,
        window_s: float,
        polyorder: int,
        com: np.ndarray,
    ) -> ReferenceTasks:
        """xpos (F, B, 3) [m] and xmat (F, B, 3, 3): body poses; foot_low (F, 2) [m]; com (F, 3)
        world [m]: the centre of mass of each frame (see centre_of_mass)."""
        f = xpos.shape[0]
        foot_ids = list(feet)
        foot_pos = xpos[:, foot_ids]
        rot = Rotation.from_matrix(xmat[:, foot_ids].reshape(-1, 3, 3))  # frame-major, 2 per frame
        if f > 1:
            world_turn = (rot[2:] * rot[:-2].inv()).as_rotvec().reshape(f - 1, 6)  # R_{i+1} R_i^T
            local_turn = (rot[:-2].inv() * rot[2:]).as_rotvec().reshape(f - 1, 2, 3)  # R_i^T R_{i+1}
        else:
            world_turn, local_turn = np.zeros((0, 6)), np.zeros((0, 2, 3))
        com = np.asarray(com, float)
        steps = np.concatenate([np.diff(foot_pos, axis=0).reshape(f - 1, 6), world_turn, np.diff(com, axis=0)], axis=1)
        vel, acc = smooth_derivatives(steps, fps, window_s, polyorder)
        quat = rot.as_quat(scalar_first=True).reshape(f, 2, 4)
        return ReferenceTasks(
            foot_pos=foot_pos,
            foot_vel=vel[:, :6].reshape(f, 2, 3),
            foot_acc=acc[:, :6].reshape(f, 2, 3),
            foot_quat=quat,
            foot_angvel=vel[:, 6:12].reshape(f, 2, 3),
            foot_angacc=acc[:, 6:12].reshape(f, 2, 3),
            foot_low=np.asarray(foot_low, float),
            body_pos=xpos,
            body_mat=xmat,
            com_pos=com,
            com_vel=vel[:, 12:],
            com_acc=acc[:, 12:],
            turn=local_turn,
        )

    def at(self, i: int, w: float) -> TaskTargets:
        """The targets a share w in [0, 1) of the way from frame i to frame i + 1."""
        j = min(i + 1, self.foot_pos.shape[0] - 1)
        lerp = lambda a: a[i] * (1.0 - w) + a[j] * w  # noqa: E731
        quat = self.foot_quat[i].copy()
        if j > i and w > 0:
            for side in (0, 1):
                mujoco.mju_quatIntegrate(quat[side], self.turn[i, side], w)
        return TaskTargets(
            foot_pos=lerp(self.foot_pos),
            foot_vel=lerp(self.foot_vel),
            foot_acc=lerp(self.foot_acc),
            foot_quat=quat,
            foot_angvel=lerp(self.foot_angvel),
            foot_angacc=lerp(self.foot_angacc),
            foot_low=lerp(self.foot_low),
            body_pos=lerp(self.body_pos),
            body_mat=self.body_mat[i if w < 0.5 else j],
            com_pos=lerp(self.com_pos),
            com_vel=lerp(self.com_vel),
            com_acc=lerp(self.com_acc),
        )
