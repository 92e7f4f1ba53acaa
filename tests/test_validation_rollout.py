"""The stepping check end to end: feasible motions are tracked, impossible ones fail, with frames."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest
from validation_cases import FPS, load, planted, standing, standing_qpos

from retarget.validation import ValidationConfig, validate
from retarget.validation.kinematic import kinematic_pass
from retarget.validation.prepared import prepare

CONFIG = ValidationConfig()


def _joint(model, name: str) -> int:
    return int(model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)])


def slow_squat(frames: int = 240, depth_rad: float = 0.5) -> np.ndarray:
    """The bundled humanoid squatting down and up once in frames / FPS seconds, soles flat and
    fixed on the floor: hip flexion a, knee flexion 2a, ankle dorsiflexion a keep each foot level
    (the three pitch axes are parallel); the root is then moved so that the feet do not move."""
    model = load("humanoid")
    prep = prepare(model)
    q0 = standing_qpos(model)
    rest = kinematic_pass(prep, q0[None])
    feet = list(prep.feet)
    t = np.arange(frames) / frames
    angle = depth_rad * 0.5 * (1.0 - np.cos(2.0 * np.pi * t))
    qpos = np.tile(q0, (frames, 1))
    for side in ("left", "right"):
        qpos[:, _joint(model, f"{side}_hip_flexion")] = angle
        qpos[:, _joint(model, f"{side}_knee")] = 2.0 * angle
        qpos[:, _joint(model, f"{side}_ankle_flexion")] = angle
    moved = kinematic_pass(prep, qpos)
    qpos[:, :3] -= moved.xpos[:, feet].mean(axis=1) - rest.xpos[0, feet].mean(axis=0)
    return qpos


def test_slow_squat_is_tracked_all_the_way_with_small_errors():
    model = load("humanoid")
    qpos = slow_squat()
    report = validate(model, qpos, FPS, planted(len(qpos)), CONFIG)
    # the squat is well made: the soles stay put (skate well under 1 cm/s)
    assert report.kinematic.summary["skate_max_cm_s"] < 0.5
    roll = report.rollout.summary
    assert not roll["fell"] and roll["tracked_fraction"] == 1.0
    assert roll["joint_error_mean_rad"] < 0.02  # about 1 degree
    assert roll["root_error_max_m"] < 0.02  # m
    assert roll["effector_error_max_m"] < 0.03  # m
    assert roll["assist_force_peak"] == 0.0
    for name in ("rollout", "tracking", "actuator_saturation"):
        assert name not in report.failed


def test_slow_squat_controlled_every_second_step_is_tracked_as_closely():
    # the torques held for two 2 ms steps: the squat (1 Hz content) loses nothing
    model = load("humanoid")
    config = replace(CONFIG, rollout=replace(CONFIG.rollout, control_every=2))
    qpos = slow_squat()
    roll = validate(model, qpos, FPS, planted(len(qpos)), config).rollout.summary
    assert not roll["fell"] and roll["tracked_fraction"] == 1.0
    assert roll["joint_error_mean_rad"] < 0.02  # rad
    assert roll["root_error_max_m"] < 0.02  # m


def test_pelvis_raised_20cm_and_held_with_no_support_fails_from_that_frame():
    model = load("humanoid")
    qpos = standing(model, 180)
    jump = 60
    qpos[jump:, 2] += 0.20  # the whole body 20 cm up in one frame, then held in the air
    report = validate(model, qpos, FPS, planted(180), CONFIG)
    assert "rollout" in report.failed
    roll = report.rollout.summary
    # the simulated body stays on (or falls back to) the floor: every frame from the jump on is
    # 20 cm off (more than the 0.1 m allowed), the frames before are on track
    assert roll["off_track_frames"][0][0] == jump
    assert roll["off_track_frames"][-1][1] == 179 or roll["fell"]
    assert roll["tracked_fraction"] == pytest.approx(jump / 180, abs=2 / 180)
    reason = [c.reason for c in report.checks if c.name == "rollout"][0]
    assert f"frames {jump}-" in reason


def test_feet_slid_30cm_during_stance_fails_with_the_frames():
    model = load("humanoid")
    frames = 240
    qpos = standing(model, frames)
    start, end = 60, 120  # the whole body, feet planted, glides 30 cm forward in 1 s
    shift = np.clip((np.arange(frames) - start) / (end - start), 0.0, 1.0) * 0.30
    qpos[:, 0] += shift
    report = validate(model, qpos, FPS, planted(frames), CONFIG)
    assert "foot_skate" in report.failed
    assert "rollout" in report.failed
    roll = report.rollout.summary
    first = roll["off_track_frames"][0][0]
    # friction holds the simulated soles (they move < 1 cm by then): the feet are off track once
    # the reference feet are 0.15 m ahead, halfway through the slide (frame 90)
    assert 90 <= first <= 92
    assert roll["tracked_fraction"] < 0.5


def test_fixed_frames_of_fall_are_reported_with_the_check_that_saw_them():
    model = load("humanoid")
    qpos = standing(model, 120)
    qpos[:, 2] += np.clip(np.arange(120) / FPS - 0.2, 0.0, None) * 2.0  # rises 2 m/s from 0.2 s
    report = validate(model, qpos, FPS, None, CONFIG)
    roll = report.rollout.summary
    assert roll["fell"] and roll["fall_check"] in ("root_height", "head_height")
    # 0.25 m height deviation reached 0.125 s after the rise starts
    assert roll["fall_s"] == pytest.approx(0.2 + 0.125, abs=3 / FPS)
    assert f"fell at frame {roll['fall_frame']}" in [c.reason for c in report.checks if c.name == "rollout"][0]


def simulated_by_mujoco(seconds: float = 4.0, fps: float = 100.0) -> np.ndarray:
    """A motion MuJoCo itself produces with the bundled humanoid's own position servos: arms
    swinging, trunk twisting, legs bending; the servos cannot balance it, so it topples and lands
    on the floor. Physically possible by construction, contacts of any body included."""
    model = load("humanoid")
    data = mujoco.MjData(model)
    data.qpos[:] = standing_qpos(model)
    act = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a): a for a in range(model.nu)}
    per_frame = int(round(1.0 / fps / model.opt.timestep))
    frames = []
    for k in range(int(seconds * fps)):
        t = k / fps
        data.ctrl[:] = 0.0
        for side, sign in (("left", 1.0), ("right", -1.0)):
            data.ctrl[act[f"{side}_shoulder_abduction"]] = -0.8 + 0.3 * np.sin(np.pi * t)
            data.ctrl[act[f"{side}_elbow"]] = 0.8 + 0.5 * np.sin(np.pi * t + sign)
            bend = 0.1 * (1.0 - np.cos(np.pi * t / 2.0))
            data.ctrl[act[f"{side}_hip_flexion"]] = bend
            data.ctrl[act[f"{side}_knee"]] = 2.0 * bend
            data.ctrl[act[f"{side}_ankle_flexion"]] = bend
        data.ctrl[act["lumbar_rotation"]] = 0.15 * np.sin(np.pi * t)
        frames.append(data.qpos.copy())
        for _ in range(per_frame):
            mujoco.mj_step(model, data)
    return np.array(frames)


def test_a_motion_mujoco_simulated_on_the_model_is_tracked_to_the_end():
    model = load("humanoid")
    qpos = simulated_by_mujoco()
    assert qpos[:, 2].min() < 0.5  # m: it did topple (the root ends near the floor)
    report = validate(model, qpos, 100.0, None, CONFIG)
    roll = report.rollout.summary
    assert not roll["fell"] and roll["tracked_fraction"] == 1.0
    assert "rollout" not in report.failed and "tracking" not in report.failed
    # a fifth of the verdict's limits: 0.02 rad mean joint error, 0.02 m mean root error
    assert roll["joint_error_mean_rad"] < 0.02
    assert roll["root_error_mean_m"] < 0.02


def test_the_rollout_reports_its_progress_up_to_the_last_frame():
    from retarget import progress

    seen = []

    class Recorder:
        def update(self, label, done, total):
            seen.append((label, done, total))

    frames = 600  # more than two report intervals (kinematic.PROGRESS_EVERY = 256 frames)
    with progress.reporting(Recorder()):
        validate(load("humanoid"), slow_squat(frames), FPS, planted(frames), CONFIG)
    rollout = [(done, total) for label, done, total in seen if label == "validating: physics rollout"]
    assert rollout[0] == (0, frames) and rollout[-1] == (frames, frames)
    assert (256, frames) in rollout and (512, frames) in rollout


def _held(result, frame: int, frames: int) -> np.ndarray:
    """The result's pose at `frame` held for `frames` frames (a feasible reference when that pose
    stands balanced: its support fit needs no root residual)."""
    return np.tile(result.qpos[frame], (frames, 1))


def test_a_retargeted_standing_pose_of_the_bundled_sample_is_held(tmp_path):
    from batch_clips import CMU_SAMPLE, cut_bvh

    from retarget.pipeline import RunOptions, retarget_clip

    result = retarget_clip(cut_bvh(CMU_SAMPLE, tmp_path / "stand.bvh", 30), RunOptions()).result
    model = load("humanoid")
    qpos = _held(result, 0, 120)  # the actor stands on both feet at the start: 2 s of it
    report = validate(model, qpos, FPS, None, CONFIG)
    assert report.dynamic.summary["residual_force_p95"] < 0.01  # of m g: balanced on its feet
    roll = report.rollout.summary
    assert not roll["fell"] and roll["tracked_fraction"] == 1.0
    assert roll["joint_error_mean_rad"] < 0.02  # about 1 degree
    assert roll["root_error_max_m"] < 0.02  # m


def _walk_circle(shared_dir):
    from retarget.pipeline import RunOptions, retarget_clip

    return retarget_clip(shared_dir / "mocap" / "bvh" / "root_above_pelvis_walkcircle_sst.bvh", RunOptions()).result


def test_a_real_walk_standing_at_its_start_is_held(shared_dir):
    result = _walk_circle(shared_dir)
    report = validate(load("humanoid"), _held(result, 0, 240), 120.0, None, CONFIG)
    roll = report.rollout.summary
    assert not roll["fell"] and roll["tracked_fraction"] == 1.0
    assert roll["joint_error_mean_rad"] < 0.02 and roll["root_error_max_m"] < 0.02  # rad, m


@pytest.mark.xfail(
    strict=True,
    reason="the retargeted walk is not balanced on one foot (median root residual "
    "torque 0.07 m g h over its one-foot frames, bench/bench_tracker.py): the body following its "
    "joints tips forward in the first single stance (frames 18-72) and falls at frame 127 "
    "(head height); the tracker has no stepping strategy to catch it",
)
def test_a_real_walk_is_tracked_without_assistance(shared_dir):
    result = _walk_circle(shared_dir)
    report = validate(load("humanoid"), result.qpos, result.fps, np.asarray(result.contacts, bool), CONFIG)
    assert report.rollout.summary["tracked_fraction"] >= CONFIG.rollout.min_tracked_fraction


def test_assisted_rollout_names_the_frames_and_the_help_a_body_held_in_the_air_needs():
    model = load("humanoid")
    qpos = standing(model, 180)
    jump = 60
    qpos[jump:, 2] += 0.20  # 20 cm up in one frame, then held in the air with nothing below
    report = validate(model, qpos, FPS, planted(180), CONFIG.with_assist())
    roll = report.rollout
    s = roll.summary
    # help from the jump to the end, the largest there; holding the still body up with no
    # contact takes exactly its weight, 1 m g (the torque about the root stays small)
    assert s["assist_frames"][0][0] == jump and s["assist_frames"][-1][1] == 179
    first, last, force, _ = s["assist_worst"][0]
    assert first == jump and last == 179 and force > 1.0
    assert np.median(roll.assist_force[90:]) == pytest.approx(1.0, abs=0.02)  # m g
    reason = next(c.reason for c in report.checks if c.name == "assistance")
    assert f"most help at {jump}-179" in reason
