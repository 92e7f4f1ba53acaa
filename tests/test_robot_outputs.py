"""Robot-learning outputs: the LAFAN1-layout CSV, the tracking NPZ, and resampling (--fps)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget.errors import RetargetError
from retarget.io.resample import resample_qpos
from retarget.io.robot_csv import load_robot_csv, robot_rows, save_robot_csv
from retarget.io.tracking_npz import tracking_arrays
from retarget.mjcf import HINGE, compile_mjcf, forward_kinematics
from retarget.resources import skeleton_path


@pytest.fixture(scope="module")
def tree():
    return compile_mjcf(skeleton_path("humanoid.xml"))


def spinning(tree, frames=31, fps=30.0, rate=1.5):
    """qpos (F, nq): root turning about +Z at `rate` [rad/s], rising 0.1 m/s, every hinge ramping at 0.2 rad/s."""
    t = np.arange(frames) / fps
    qpos = np.tile(tree.qpos0, (frames, 1))
    qpos[:, 2] = 0.97 + 0.1 * t
    qpos[:, 3:7] = Rotation.from_rotvec(np.outer(rate * t, [0, 0, 1])).as_quat(scalar_first=True)
    hinges = tree.jnt_qposadr[tree.jnt_type == HINGE]
    qpos[:, hinges] = 0.2 * t[:, None]
    return qpos, t


def test_csv_rows_follow_the_lafan1_layout(tree, tmp_path):
    qpos, _ = spinning(tree)
    path = tmp_path / "walk.csv"
    save_robot_csv(path, tree, qpos)
    rows = load_robot_csv(path)
    hinges = int(np.sum(tree.jnt_type == HINGE))
    assert rows.shape == (31, 7 + hinges) and hinges == 33
    np.testing.assert_allclose(rows[:, :3], qpos[:, :3], atol=1e-8)
    np.testing.assert_allclose(rows[:, 3:7], qpos[:, [4, 5, 6, 3]], atol=1e-8)  # x y z w
    np.testing.assert_allclose(rows[:, 7:], qpos[:, 7:], atol=1e-8)  # hinges in qpos order
    assert not path.read_text().splitlines()[0][0].isalpha()  # no header


def test_csv_refuses_ball_joints(tmp_path):
    path = tmp_path / "ball.xml"
    path.write_text(
        '<mujoco><worldbody><body name="b" pos="0 0 1"><freejoint/><geom size="0.1"/>'
        '<body name="c"><joint name="neck" type="ball"/><geom size="0.05"/></body></body></worldbody></mujoco>'
    )
    ball = compile_mjcf(path)
    with pytest.raises(RetargetError, match="ball joints: neck"):
        robot_rows(ball, ball.qpos0[None])


def test_tracking_arrays(tree):
    qpos, t = spinning(tree)
    arrays = tracking_arrays(tree, qpos, 30.0)
    bodies = tree.num_bodies - 1
    assert arrays["fps"].tolist() == [30.0]
    assert arrays["joint_pos"].shape == (31, 33) and arrays["body_pos_w"].shape == (31, bodies, 3)
    assert arrays["body_quat_w"].shape == (31, bodies, 4) and list(arrays["body_names"]) == list(tree.body_names[1:])
    xpos, xquat = forward_kinematics(tree, qpos)
    np.testing.assert_allclose(arrays["body_pos_w"], xpos[:, 1:], atol=1e-12)
    np.testing.assert_allclose(arrays["joint_vel"], 0.2, atol=1e-9)  # [rad/s]
    pelvis = list(tree.body_names[1:]).index("pelvis")
    np.testing.assert_allclose(arrays["body_ang_vel_w"][:, pelvis], np.tile([0, 0, 1.5], (31, 1)), atol=1e-9)
    np.testing.assert_allclose(arrays["body_lin_vel_w"][:, pelvis], np.tile([0, 0, 0.1], (31, 1)), atol=1e-9)


def test_resample_slerps_rotations(tree):
    qpos, _ = spinning(tree, frames=31, fps=30.0, rate=1.5)
    out = resample_qpos(tree, qpos, 30.0, 50.0)
    assert out.shape == (51, tree.nq)  # 1 s of motion: frames at 0, 0.02, ..., 1.0 s
    t = np.arange(51) / 50.0
    np.testing.assert_allclose(out[:, 2], 0.97 + 0.1 * t, atol=1e-12)
    angle = Rotation.from_quat(out[:, 3:7], scalar_first=True).as_rotvec()[:, 2]
    np.testing.assert_allclose(angle, 1.5 * t, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(out[:, 3:7], axis=1), 1.0, atol=1e-12)
    with pytest.raises(RetargetError, match="positive frame rate"):
        resample_qpos(tree, qpos, 30.0, 0.0)


def test_outputs_by_name(tree, tmp_path):
    from retarget.export import check_output_paths, output_kind

    paths = check_output_paths([tmp_path / "a.csv", tmp_path / "a.tracking.npz", tmp_path / "a.npz"])
    assert [output_kind(p) for p in paths] == ["robot_csv", "tracking", "result"]


def test_run_writes_robot_outputs_resampled(tmp_path):
    from retarget.export import write_outputs
    from retarget.pipeline import RunOptions, retarget_clip
    from retarget.resources import sample_path

    run = retarget_clip(sample_path(), RunOptions())
    csv, track = tmp_path / "walk.csv", tmp_path / "walk.tracking.npz"
    write_outputs(run.result, run.tree, [csv, track], fps=30.0)
    rows = load_robot_csv(csv)
    duration = (run.result.num_frames - 1) / run.result.fps
    assert rows.shape[0] == int(np.floor(duration * 30.0 + 1e-9)) + 1
    with np.load(track) as data:
        assert float(data["fps"][0]) == 30.0 and data["joint_pos"].shape == (rows.shape[0], 33)
        np.testing.assert_allclose(data["joint_pos"], rows[:, 7:], atol=1e-8)
    # Frame k at 30 fps is frame 4k at 120 fps: no interpolation there.
    np.testing.assert_allclose(rows[1, :3], run.result.qpos[4, :3], atol=1e-8)
