"""The tracker's feet targets: interpolation between frames, derivatives with their units."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from validation_cases import load, standing_qpos

from retarget.validation.targets import ReferenceTasks, TaskTargets, centre_of_mass

FPS = 60.0
FEET = (1, 2)
TILT = Rotation.from_rotvec([0.4, 0.0, 0.0])


def _moving_feet(frames: int = 60, speed=(0.8, -0.3, 0.1), turn_rate: float = 1.5):
    """Two foot bodies (ids 1 and 2 of 3) moving at constant speed [m/s] and turning about the
    world z axis at turn_rate [rad/s] from a pose tilted 0.4 rad about x (so that the turn's
    axis in the foot's own frame is not z); body 0 stays at the origin."""
    t = np.arange(frames) / FPS
    xpos = np.zeros((frames, 3, 3))
    xmat = np.tile(np.eye(3), (frames, 3, 1, 1))
    for b, offset in ((1, 0.1), (2, -0.1)):
        xpos[:, b] = np.array([0.0, offset, 0.05]) + t[:, None] * np.array(speed)
        xmat[:, b] = (Rotation.from_rotvec(np.outer(turn_rate * t, [0.0, 0.0, 1.0])) * TILT).as_matrix()
    low = np.tile([0.0, 0.02], (frames, 1))
    return ReferenceTasks.build(xpos, xmat, low, FEET, FPS, 0.15, 3, xpos.mean(axis=1)), xpos, xmat


def test_constant_motion_has_exact_velocity_and_no_acceleration():
    # a cubic Savitzky-Golay filter reproduces a linear motion exactly, edges included
    tasks, _, _ = _moving_feet()
    assert np.allclose(tasks.foot_vel, [0.8, -0.3, 0.1], atol=1e-9)  # m/s
    assert np.allclose(tasks.foot_acc, 0.0, atol=1e-7)  # m/s^2
    assert np.allclose(tasks.foot_angvel, [0.0, 0.0, 1.5], atol=1e-9)  # rad/s, world frame
    assert np.allclose(tasks.foot_angacc, 0.0, atol=1e-7)


@pytest.mark.parametrize("w", [0.0, 0.25, 0.5, 0.9])
def test_between_frames_positions_and_orientations_are_interpolated(w):
    tasks, xpos, _ = _moving_feet()
    i = 20
    at = tasks.at(i, w)
    assert np.allclose(at.foot_pos, xpos[i, list(FEET)] + w / FPS * np.array([0.8, -0.3, 0.1]), atol=1e-12)
    # the orientation turns by the share w of the frame's turn (1.5 rad/s / 60 fps)
    for side in (0, 1):
        expected = (Rotation.from_rotvec([0.0, 0.0, 1.5 * (i + w) / FPS]) * TILT).as_quat(scalar_first=True)
        assert abs(np.dot(at.foot_quat[side], expected)) == pytest.approx(1.0, abs=1e-12)
    assert np.allclose(at.foot_low, [0.0, 0.02])  # m
    assert at.body_mat.shape == (3, 3, 3)


def test_still_targets_are_the_pose_itself():
    model = load("humanoid")
    q = standing_qpos(model)
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    feet = (
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "left_foot"),
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "right_foot"),
    )
    still = TaskTargets.still(model, q, feet, np.zeros(2))
    assert np.allclose(still.foot_pos, data.xpos[list(feet)])
    assert np.allclose(still.foot_quat, data.xquat[list(feet)])
    assert not still.foot_vel.any() and not still.foot_acc.any() and not still.foot_angvel.any()
    mujoco.mj_comPos(model, data)
    assert np.allclose(still.com_pos, data.subtree_com[0], atol=1e-12)  # m
    assert not still.com_vel.any() and not still.com_acc.any()


def test_centre_of_mass_is_mujocos_and_its_derivatives_come_with_the_feet():
    # the centre of mass from body poses equals MuJoCo's own (subtree_com of the world body) on
    # poses of the bundled humanoid, and a centre of mass moving at constant speed gets exactly
    # that speed and no acceleration (cubic Savitzky-Golay)
    model = load("humanoid")
    data = mujoco.MjData(model)
    rng = np.random.default_rng(5)
    poses = np.tile(standing_qpos(model), (4, 1))
    poses[:, 7:] += rng.normal(0.0, 0.3, (4, model.nq - 7))
    xpos, xmat, expected = [], [], []
    for q in poses:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        xpos.append(data.xpos.copy())
        xmat.append(data.xmat.reshape(-1, 3, 3).copy())
        expected.append(data.subtree_com[0].copy())
    assert np.allclose(centre_of_mass(model, np.array(xpos), np.array(xmat)), expected, atol=1e-12)  # m

    frames = 60
    t = np.arange(frames) / FPS
    com = np.array([0.1, 0.0, 0.9]) + t[:, None] * np.array([1.2, -0.4, 0.05])
    _, xpos2, xmat2 = _moving_feet(frames)
    tasks = ReferenceTasks.build(xpos2, xmat2, np.zeros((frames, 2)), FEET, FPS, 0.15, 3, com)
    assert np.allclose(tasks.com_vel, [1.2, -0.4, 0.05], atol=1e-9)  # m/s
    assert np.allclose(tasks.com_acc, 0.0, atol=1e-7)  # m/s^2
    assert np.allclose(tasks.at(10, 0.5).com_pos, com[10] + 0.5 / FPS * np.array([1.2, -0.4, 0.05]), atol=1e-12)
