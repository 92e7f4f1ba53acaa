"""Known answers of `validate` on the bundled humanoid and MuJoCo's classic humanoid."""

from __future__ import annotations

import numpy as np
import pytest
from validation_cases import FPS, FRAMES, load, planted, standing

from retarget.pipeline import RunOptions, retarget_clip
from retarget.resources import sample_path
from retarget.validation import ValidationConfig, validate
from retarget.validation.inputs import validate_result

NAMES = ["humanoid", "mujoco_humanoid"]
NO_ROLLOUT = ValidationConfig().without_rollout()


@pytest.fixture(scope="module", params=NAMES)
def name(request):
    return request.param


def test_still_standing_pose_passes_everything(name):
    model = load(name)
    report = validate(model, standing(model), FPS, planted(), ValidationConfig())
    assert report.verdict == "pass", [c.reason for c in report.checks if not c.passed]
    dyn = report.dynamic.summary
    # the feet carry the whole weight: without them the root needs exactly 1 m g
    assert dyn["residual_force_raw_median"] == pytest.approx(1.0, abs=1e-6)
    # after contact support: below 1 % of body weight and of m g h (the goal is < 5 %)
    assert dyn["residual_force_p95"] < 0.01
    assert dyn["residual_torque_p95"] < 0.01
    kin = report.kinematic.summary
    assert kin["max_penetration_m"] < 1e-9
    assert kin["skate_max_cm_s"] < 1e-6
    roll = report.rollout.summary
    assert not roll["fell"] and roll["tracked_fraction"] == 1.0
    assert roll["joint_error_mean_rad"] < 0.01  # under 0.6 deg on average
    assert roll["root_error_max_m"] < 0.05


def test_pose_10cm_into_the_floor_fails_penetration(name):
    model = load(name)
    qpos = standing(model)
    qpos[:, 2] -= 0.10
    report = validate(model, qpos, FPS, planted(), NO_ROLLOUT)
    assert "floor_penetration" in report.failed
    assert report.kinematic.summary["max_penetration_m"] == pytest.approx(0.10, abs=1e-9)
    assert report.kinematic.summary["penetrating_frames"] == FRAMES


def test_pose_10cm_above_the_floor_fails_floating(name):
    model = load(name)
    qpos = standing(model)
    qpos[:, 2] += 0.10
    report = validate(model, qpos, FPS, planted(), NO_ROLLOUT)
    assert "floating" in report.failed
    assert report.kinematic.summary["floating_fraction"] == 1.0
    assert report.kinematic.summary["max_planted_foot_height_m"] == pytest.approx(0.10, abs=1e-9)
    # nothing can hold it up: the whole weight is residual
    assert report.dynamic.summary["residual_force_median"] == pytest.approx(1.0, abs=1e-6)
    assert "root_residual" in report.failed


def test_feet_dragged_along_the_floor_fail_skate(name):
    model = load(name)
    qpos = standing(model)
    speed = 0.3  # m/s, both feet planted
    qpos[:, 0] += speed * np.arange(FRAMES) / FPS
    report = validate(model, qpos, FPS, planted(), NO_ROLLOUT)
    assert "foot_skate" in report.failed
    assert report.kinematic.summary["skate_mean_cm_s"] == pytest.approx(100 * speed, rel=1e-6)
    assert "floor_penetration" not in report.failed


def test_one_foot_dragged_fails_skate_only_for_that_foot(name):
    model = load(name)
    qpos = standing(model)
    speed = 0.3
    qpos[:, 0] += speed * np.arange(FRAMES) / FPS
    contacts = planted()
    contacts[:, 0] = False  # only the right foot claims to be planted
    report = validate(model, qpos, FPS, contacts, NO_ROLLOUT)
    assert "foot_skate" in report.failed
    skate = report.kinematic.skate_cm_s
    assert np.all(skate[:, 0] == 0.0)
    assert np.median(skate[1:-1, 1]) == pytest.approx(100 * speed, rel=1e-6)


def test_pose_past_a_joint_limit_fails_limits(name):
    model = load(name)
    qpos = standing(model)
    hinges = [j for j in range(model.njnt) if model.jnt_limited[j] and model.jnt_type[j] == 3]
    j = hinges[-1]
    qpos[40:50, model.jnt_qposadr[j]] = model.jnt_range[j, 1] + 0.2
    report = validate(model, qpos, FPS, planted(), NO_ROLLOUT)
    assert "joint_limits" in report.failed
    assert report.kinematic.summary["max_limit_excess_rad"] == pytest.approx(0.2, abs=1e-9)
    assert report.kinematic.summary["limit_violation_frames"] == 10


def test_teleporting_frame_fails_speeds(name):
    model = load(name)
    qpos = standing(model)
    qpos[60, 0] += 1.0  # one frame 1 m away: 60 m/s there and back
    report = validate(model, qpos, FPS, planted(), NO_ROLLOUT)
    assert "speeds" in report.failed
    assert report.kinematic.summary["max_body_speed_m_s"] == pytest.approx(60.0, rel=1e-6)
    assert report.kinematic.summary["body_speed_frames_over"] == 2


def test_joint_spinning_fast_fails_speeds(name):
    model = load(name)
    qpos = standing(model)
    hinges = [j for j in range(model.njnt) if model.jnt_type[j] == 3]
    adr = model.jnt_qposadr[hinges[-1]]
    qpos[61:, adr] += 1.0  # a 1 rad jump in one frame at 60 fps: 60 rad/s
    report = validate(model, qpos, FPS, planted(), NO_ROLLOUT)
    assert report.kinematic.summary["max_joint_speed_rad_s"] == pytest.approx(60.0, rel=1e-6)
    assert "speeds" in report.failed


def test_weak_actuators_fail_torque_limits():
    model = load("mujoco_humanoid")
    qpos = standing(model)
    model.actuator_gear[:, 0] *= 0.01  # 100x weaker motors cannot hold the standing pose
    report = validate(model, qpos, FPS, planted(), NO_ROLLOUT)
    assert "torque_limits" in report.failed
    assert report.dynamic.summary["torque_over_fraction"] == 1.0
    assert report.dynamic.summary["worst_joint_ratio"] > 1.0


def test_reference_jumping_away_fails_rollout():
    model = load("humanoid")
    qpos = standing(model)
    qpos[:, 2] += np.clip(np.arange(FRAMES) / FPS - 0.2, 0.0, None) * 2.0  # rises 2 m/s from 0.2 s
    report = validate(model, qpos, FPS, None, ValidationConfig())
    assert "rollout" in report.failed
    roll = report.rollout.summary
    assert roll["fell"]
    # 0.25 m height deviation reached 0.125 s after the rise starts
    assert roll["fall_s"] == pytest.approx(0.2 + 0.125, abs=3 / FPS)


def test_contacts_detected_when_not_given():
    model = load("humanoid")
    report = validate(model, standing(model), FPS, None, NO_ROLLOUT)
    assert not report.kinematic.contacts_given
    assert report.kinematic.contacts.all()
    assert report.verdict == "pass"


@pytest.fixture(scope="module")
def bundled_sample_run():
    result = retarget_clip(sample_path(), RunOptions()).result
    report, facts = validate_result(result)
    return result, report, facts


@pytest.mark.xfail(
    strict=True,
    reason="root_residual p95 0.76 m g > 0.3 at the sample's jumps (frames 221-233, "
    "422-434, 590-603, 778-790): the take-off push-off happens after the source's contact ends; "
    "feet there used to brush the floor (geometric skid) and so carried the body",
)
def test_the_retargeted_bundled_sample_passes_the_root_residual(bundled_sample_run):
    _, report, _ = bundled_sample_run
    assert "root_residual" not in report.failed


def test_the_retargeted_bundled_sample_passes_the_pose_checks_and_is_tracked_until_its_first_take_off(
    bundled_sample_run,
):
    result, report, facts = bundled_sample_run
    pose_checks = {
        "floor_penetration",
        "self_penetration",
        "floating",
        "foot_skate",
        "joint_limits",
        "speeds",
        "torque_limits",
    }
    assert not pose_checks & set(report.failed), [c.reason for c in report.checks if not c.passed]
    assert facts["sha256_matches_result"]
    assert report.kinematic.joint_speed_rad_s.max() <= 36.0 + 1e-6  # rad/s: the run's own step limit
    assert report.kinematic.body_speed_m_s.max() < 15.0  # m/s
    assert report.dynamic.summary["residual_force_median"] < 0.01  # of m g
    # Without assistance the tracker cannot follow the jumps: their flights are not ballistic on
    # this model (the root needs a force no contact gives: in a ballistic flight the residual is
    # zero), so it falls at a jump. Before the first take-off the reference stands and walks on
    # the floor, consistent with its contacts, and every frame of it is tracked. Where the fall
    # comes is not asserted: it follows a saturated take-off or an impossible flight, and it
    # moves by whole jumps between environments (the same commit fell at frame 609, in the third
    # flight, in an earlier CI run, and at 273, in the first, here with MuJoCo 4.0.1 and 4.2.0).
    flight = ~result.contacts.any(axis=1)
    take_offs = np.flatnonzero(~flight[:-1] & flight[1:]) + 1
    landings = np.flatnonzero(flight[:-1] & ~flight[1:]) + 1
    first_flight = slice(int(take_offs[0]) + 1, int(landings[landings > take_offs[0]][0]) - 1)
    standing = slice(0, int(take_offs[0]))
    residual = report.dynamic.residual_force  # after contact support [m g]
    assert np.percentile(residual[standing], 95) < 0.1  # the floor carries the body before it
    assert np.median(residual[first_flight]) > 0.1  # ... and in the first flight nothing can
    roll = report.rollout
    assert "rollout" in report.failed and roll.fell
    assert roll.on_track[standing].all(), np.flatnonzero(~roll.on_track[standing])
    assert roll.summary["fall_frame"] >= take_offs[0]
